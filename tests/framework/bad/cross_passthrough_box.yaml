# expect-line: 10
# expect: node 'box' (tpsc.preprocessor.passthrough): parameter 'min': min[2] (2) must be <= max[2] (1)
nodes:
  - name: source
    type: tpsc.source.test_cloud
  - name: box
    type: tpsc.preprocessor.passthrough
    params:
      max: [1, 1, 1]
      min: [0, 0, 2]
connections:
  - {from: source.cloud, to: box.cloud}
