# expect-line: 7
# expect: node key 'type' is given twice (first at line 5)
nodes:
  - name: source
    type: fixture.counter
    params: {frames: 2}
    type: tpsc.source.test_cloud
