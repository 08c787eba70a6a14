# Soda can: cylinder 0.066 m diameter x 0.122 m high. Object frame at the can centre, axis z.
# The label is a band in height only, so the appearance keeps the can's rotational symmetry about
# its axis (symmetry analysis: 1 axis, (0, 0, 1)).
name: soda_can
description: soda can, cylinder 0.066 m diameter x 0.122 m
cylinder:
  radius: 0.033
  height: 0.122
  faces:
    mantle: {color: [200, 20, 30], texture: {type: band, axis: v, from: -0.02, to: 0.025, color: [240, 240, 240]}}
    top: [190, 190, 195]
    bottom: [170, 170, 175]
environment:
  - {model: bottom, scene: support, type: coincident}
