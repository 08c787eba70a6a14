# Milk carton (1 l gable-top, the gable approximated by a flat top): 0.07 x 0.07 x 0.205 m.
# Object frame at the carton centre, z up.
name: milk
description: milk carton (1 l), 0.07 x 0.07 x 0.205 m
box:
  size: [0.07, 0.07, 0.205]
  color: [245, 245, 245]
  faces:
    top: [230, 230, 230]
    bottom: [210, 210, 215]
    front: {color: [245, 245, 245], texture: {type: band, axis: v, from: -0.04, to: 0.03, color: [30, 80, 190]}}
    back: {color: [245, 245, 245], texture: {type: stripes, axis: v, period: 0.05, color: [120, 170, 230]}}
    left: [40, 100, 200]
    right: {color: [245, 245, 245], texture: {type: checker, period: 0.035, color: [200, 40, 40]}}
environment:
  - {model: bottom, scene: support, type: coincident}
