# expect-line: 7
# expect: parameter 'points' expects int, got 'lots'
nodes:
  - name: source
    type: tpsc.source.test_cloud
    params:
      points: lots
