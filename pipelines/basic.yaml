# The framework's smoke pipeline: a synthetic cloud, a box crop, and a PCD writer.
#   tpsc run pipelines/basic.yaml --out /tmp/basic
name: basic
seed: 7
nodes:
  - name: source
    type: tpsc.source.test_cloud
    params: {frames: 20, points: 2000}
  - name: crop
    type: tpsc.preprocessor.passthrough
    params: {min: [-1.0, -1.0, 0.5], max: [1.0, 1.0, 1.5]}
  - name: writer
    type: tpsc.sink.cloud_writer
connections:
  - {from: source.cloud, to: crop.cloud}
  - {from: crop.cloud, to: writer.cloud}
