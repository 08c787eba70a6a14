# Runs the example plugin's sink on the basic plugin's synthetic cloud:
#   tpsc run examples/third_party_plugin/example.yaml --plugin-path <example build dir> --out /tmp/ex
name: example
seed: 3
frames: 5
nodes:
  - name: source
    type: tpsc.source.test_cloud
    params: {points: 500}
  - name: stats
    type: example.cloud_stats
    params: {min_points: 10}
connections:
  - {from: source.cloud, to: stats.cloud}
