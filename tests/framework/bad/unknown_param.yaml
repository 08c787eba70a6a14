# expect-line: 6
# expect: node 'source' (tpsc.source.test_cloud): unknown parameter 'pionts' (did you mean 'points'?)
nodes:
  - name: source
    type: tpsc.source.test_cloud
    params: {frames: 3, pionts: 100}
