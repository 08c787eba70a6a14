# expect-line: 6
# expect: parameter 'clutter' 1.5 is out of range [0, 1]
nodes:
  - name: source
    type: tpsc.source.test_cloud
    params: {clutter: 1.5}
