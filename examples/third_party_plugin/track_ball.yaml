# Tracks the built-in scene's ball with a third-party stage in the chain: the core
# tpsc.primitive_detector.ransac finds the support plane (the table), the example plugin's
# example.sphere_detector appends the ball's sphere, and tpsc.constraint_solver.psc turns the ball's
# environment constraint (centre one radius above the support, models/ball.yaml) into the
# filter's projection subspace. Needs the example built (examples/third_party_plugin):
#   tpsc run examples/third_party_plugin/track_ball.yaml --plugin-path <example build dir> --out /tmp/ball
name: ball_sphere
description: "ball tracked with the third-party sphere detector chained after the core detector"
seed: 1
frames: 150
nodes:
  - name: source
    type: tpsc.source.synthetic
    params: {object: ball, cameras: 3}
  - name: fuse
    type: tpsc.preprocessor.fuse
  - name: crop
    type: tpsc.preprocessor.crop
    params: {margin: 0.195, start_margin: 0.02}  # the ball's sphere (0.055 m) + 0.195: 0.25 m
  - name: voxel
    type: tpsc.preprocessor.voxel_grid
    params: {leaf: 0.005}
  - name: normals
    type: tpsc.preprocessor.normals
    params: {radius: 0.015}
  - name: detector          # core: the support plane only (the ball has no faces or cylinders)
    type: tpsc.primitive_detector.ransac
    params: {margin: 0.145, planes: false, cylinders: false}  # 0.2 m around the ball
  - name: sphere            # third party: appends the ball's sphere to the detector's set
    type: example.sphere_detector
    params: {radius: 0.12, radius_min: 0.03, radius_max: 0.09}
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
      velocity: 0.8
      likelihood: {type: tpsc.likelihood.fused, params: {radius: 0.01, sigma: 0.01, alpha_c: 0.1}}
  - name: evaluation
    type: tpsc.sink.evaluation
connections:
  - {from: source.frame, to: fuse.frame}
  - {from: fuse.cloud, to: crop.cloud}
  - {from: filter.estimate, to: crop.estimate, delay: 1}
  - {from: source.groundtruth, to: crop.groundtruth}  # frame 0: around the starting pose
  - {from: source.model, to: crop.model}
  - {from: crop.cloud, to: voxel.cloud}
  - {from: voxel.cloud, to: normals.cloud}
  - {from: normals.cloud, to: detector.cloud}
  - {from: filter.estimate, to: detector.estimate, delay: 1}
  - {from: source.model, to: detector.model}
  - {from: normals.cloud, to: sphere.cloud}
  - {from: filter.estimate, to: sphere.estimate, delay: 1}
  - {from: detector.primitives, to: sphere.primitives}
  - {from: sphere.primitives, to: solver.primitives}
  - {from: source.model, to: solver.model}
  - {from: filter.estimate, to: solver.estimate, delay: 1}
  - {from: normals.cloud, to: filter.cloud}
  - {from: solver.constraints, to: filter.constraints}
  - {from: source.model, to: filter.model}
  - {from: source.groundtruth, to: filter.groundtruth}
  - {from: filter.estimate, to: evaluation.estimate}
  - {from: source.groundtruth, to: evaluation.groundtruth}
  - {from: source.model, to: evaluation.model}
