# expect-line: 6
# expect: YAML syntax error
nodes:
  - name: source
    type: tpsc.source.test_cloud
    params: {frames: [1, 2}
