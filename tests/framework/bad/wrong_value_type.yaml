# expect-line: 7
# expect: parameter 'points' expects int, got 'lots'
nodes:
  - name: source
    type: tpsc.test_cloud
    params:
      points: lots
