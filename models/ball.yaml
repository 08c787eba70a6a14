# Ball: sphere 0.11 m diameter, one colour (symmetry analysis: all three axes).
# A ball touches the table in a single point, so no face of it can be coincident with the support
# plane; what holds while it lies (or rolls) on the table is that its centre stays one radius
# above the support: a point-plane distance constraint. Its rotation stays free (and symmetric).
name: ball
description: ball, sphere 0.11 m diameter
sphere:
  radius: 0.055
  color: [30, 90, 220]
environment:
  - {model: sphere, scene: support, type: distance, distance: 0.055}
