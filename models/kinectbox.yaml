# Retail box of a Kinect sensor (the Choi & Christensen "Kinect box"): 0.115 deep (x) x 0.305 wide
# (y) x 0.175 high (z). Object frame at the box centre, z up, front = +x.
name: kinectbox
description: Kinect retail box, 0.115 x 0.305 x 0.175 m
box:
  size: [0.115, 0.305, 0.175]
  color: [20, 20, 20]
  faces:
    top: {color: [235, 235, 235], texture: {type: band, axis: u, from: -0.02, to: 0.02, color: [90, 170, 30]}}
    bottom: [60, 60, 60]
    front: {color: [90, 175, 35], texture: {type: band, axis: v, from: -0.087, to: -0.03, color: [25, 25, 25]}}
    back: {color: [25, 25, 25], texture: {type: stripes, axis: u, period: 0.08, color: [90, 175, 35]}}
    left: [235, 235, 235]
    right: {color: [90, 175, 35], texture: {type: band, axis: v, from: 0.02, to: 0.087, color: [235, 235, 235]}}
environment:
  - {model: bottom, scene: support, type: coincident}
