# Generic cardboard box (the paper's "Box"). Object frame at the box centre, z up.
# Faces differ slightly in colour and the top carries a tape band, so colour carries some pose
# information, as on a real shipping box (the paper notes "similar textures on all faces").
name: box
description: generic cardboard box, 0.20 x 0.15 x 0.10 m
box:
  size: [0.20, 0.15, 0.10]
  color: [176, 128, 78]
  faces:
    top: {color: [186, 138, 86], texture: {type: band, axis: v, from: -0.025, to: 0.025, color: [225, 210, 170]}}
    bottom: [150, 108, 64]
    front: {color: [176, 128, 78], texture: {type: band, axis: u, from: -0.05, to: 0.0, color: [40, 40, 40]}}
    back: [170, 122, 74]
    left: [160, 116, 70]
    right: {color: [182, 132, 80], texture: {type: stripes, axis: v, period: 0.05, color: [150, 40, 35]}}
environment:
  - {model: bottom, scene: support, type: coincident}
