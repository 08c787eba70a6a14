# expect-line: 7
# expect: port type mismatch: output 'pose.estimate' of node 'pose' (fixture.pose) carries Estimate, but input 'rec.a' of node 'rec' (fixture.recorder) takes PointCloud
nodes:
  - {name: pose, type: fixture.pose}
  - {name: rec, type: fixture.recorder}
connections:
  - {from: pose.estimate, to: rec.a}
