# Ball: sphere 0.11 m diameter, one colour (symmetry analysis: all three axes).
# No environment constraint: a ball on a table touches it in a point and rolls, so no face of it
# can be declared coincident with the support plane (a point-plane distance constraint would be
# {model: sphere, scene: support, type: distance, distance: 0.055} if a solver supports it).
name: ball
description: ball, sphere 0.11 m diameter
sphere:
  radius: 0.055
  color: [30, 90, 220]
