# Logistics crate (the paper's "WoodBox"): 0.40 x 0.30 x 0.25 m, planks as stripes, a dark
# stencil band on the front and a shipping label on the top. Object frame at the centre, z up.
name: woodbox
description: wooden logistics crate, 0.40 x 0.30 x 0.25 m
box:
  size: [0.40, 0.30, 0.25]
  color: [196, 154, 98]
  texture: {type: stripes, axis: v, period: 0.0833, color: [168, 126, 76]}
  faces:
    top: {color: [196, 154, 98], texture: {type: band, axis: u, from: 0.05, to: 0.15, color: [240, 240, 240]}}
    bottom: [150, 115, 70]
    front: {color: [196, 154, 98], texture: {type: band, axis: v, from: -0.03, to: 0.03, color: [40, 35, 30]}}
environment:
  - {model: bottom, scene: support, type: coincident}
