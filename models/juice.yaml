# Orange juice carton (1 l brick, as the Choi & Christensen "orange juice" object): 0.064 deep (x)
# x 0.095 wide (y) x 0.195 high (z). Object frame at the carton centre, z up, front = +x.
name: juice
description: orange juice carton (1 l brick), 0.064 x 0.095 x 0.195 m
box:
  size: [0.064, 0.095, 0.195]
  color: [240, 140, 20]
  faces:
    top: [235, 235, 225]
    bottom: [200, 200, 190]
    front: {color: [245, 150, 20], texture: {type: band, axis: v, from: -0.03, to: 0.02, color: [40, 150, 50]}}
    back: {color: [245, 150, 20], texture: {type: stripes, axis: v, period: 0.04, color: [250, 220, 60]}}
    left: [250, 200, 40]
    right: {color: [230, 120, 20], texture: {type: band, axis: v, from: 0.04, to: 0.08, color: [240, 240, 235]}}
environment:
  - {model: bottom, scene: support, type: coincident}
