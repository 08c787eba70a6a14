# The full TPSC tracker, "color+3D+PSC" (method.md §7; the README's default pipeline): fused
# likelihood D_f = (1-a) D_p + a D_c with primitive shape
# constraints: scene planes/cylinders are detected around the previous estimate, associated with
# the model's primitives (and its environment constraint, bottom on the support), solved exactly
# into a projection subspace; the filter projects every particle onto it, adapts the noise to the
# free/controlled directions and the particle count (150-500) to the free DoF. See docs/constraints.md.
#   tpsc run pipelines/tpsc.yaml --out /tmp/tpsc
name: tpsc
description: "color+3D+PSC (full TPSC): D_f (alpha_c 0.1) + primitive shape constraints, adaptive K 150-500"
seed: 1
frames: 150
nodes:
  - name: source
    type: tpsc.source.synthetic
    params: {object: juice, cameras: 3}
  - name: fuse
    type: tpsc.preprocessor.fuse
  - name: crop
    type: tpsc.preprocessor.crop
    # the model's bounding sphere (juice: 0.11 m) + 14 cm, the 0.25 m of before: the table
    # around the object for the support plane (+ 6 cm only: 20 % more RMS x on tpsc.yaml)
    params: {margin: 0.14, start_margin: 0.02}
  - name: voxel
    type: tpsc.preprocessor.voxel_grid
    params: {leaf: 0.005}
  - name: normals
    type: tpsc.preprocessor.normals
    params: {radius: 0.015}
  - name: detector
    type: tpsc.primitive_detector.ransac
    params: {margin: 0.09, distance_threshold: 0.004, min_inliers: 60, max_primitives: 5}
  - name: solver
    type: tpsc.constraint_solver.psc
    params: {max_angle_deg: 15, max_distance: 0.015}
  - name: filter
    type: tpsc.filter.particle
    params:
      adapt_particles: true
      min_particles: 150
      max_particles: 500
      init: groundtruth
      velocity: 0.8          # (beyond) constant-velocity drift before the projection (docs/filter.md)
      likelihood: {type: tpsc.likelihood.fused, params: {radius: 0.01, sigma: 0.01, alpha_c: 0.1}}
  - name: evaluation
    type: tpsc.sink.evaluation
connections:
  - {from: source.frame, to: fuse.frame}
  - {from: fuse.cloud, to: crop.cloud}
  - {from: filter.estimate, to: crop.estimate, delay: 1}
  - {from: source.groundtruth, to: crop.groundtruth}
  - {from: source.model, to: crop.model}
  - {from: crop.cloud, to: voxel.cloud}
  - {from: voxel.cloud, to: normals.cloud}
  - {from: normals.cloud, to: detector.cloud}
  - {from: filter.estimate, to: detector.estimate, delay: 1}
  - {from: source.model, to: detector.model}
  - {from: detector.primitives, to: solver.primitives}
  - {from: source.model, to: solver.model}
  - {from: filter.estimate, to: solver.estimate, delay: 1}
  - {from: normals.cloud, to: filter.cloud}
  - {from: solver.constraints, to: filter.constraints}
  - {from: source.model, to: filter.model}
  - {from: source.groundtruth, to: filter.groundtruth}
  - {from: filter.estimate, to: evaluation.estimate}
  - {from: source.groundtruth, to: evaluation.groundtruth}
  - {from: source.model, to: evaluation.model}
