# expect-line: 6
# expect: duplicate node name 'source' (first defined at line 4)
nodes:
  - name: source
    type: fixture.counter
  - name: source
    type: tpsc.source.test_cloud
