# expect-line: 10
# expect: node 'box' (tpsc.passthrough): parameter 'min': min[2] (2) must be <= max[2] (1)
nodes:
  - name: source
    type: tpsc.test_cloud
  - name: box
    type: tpsc.passthrough
    params:
      max: [1, 1, 1]
      min: [0, 0, 2]
connections:
  - {from: source.cloud, to: box.cloud}
