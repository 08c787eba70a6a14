# Several objects at once (docs/multi-object.md): a box, a soda can and a juice carton on the
# built-in table, each on its own copy of the paper's path shifted along x (`offsets`, one x, y
# pair per object; the objects keep 35 cm apart, so they never touch, and hide one another from
# some cameras). Shared: the render, fuse, one crop covering every object's region
# (tpsc.preprocessor.crop_objects), the voxel grid and the normals; the mutual occlusion
# (tpsc.preprocessor.visible_models) for all objects at once. Per object, the chain of
# pipelines/tpsc.yaml: its crop, primitive detector, constraint solver, CPU particle filter and
# evaluation, whose files land in <out>/evaluation/<object>/. Object k of `objects` leaves the
# source on model/groundtruth (k = 0) and model<k>/groundtruth<k>.
#   tpsc run pipelines/multi_object.yaml --out /tmp/m
name: multi_object
description: "box + soda_can + juice on the built-in scene: shared preprocessing, a color+3D+PSC filter per object"
seed: 1
frames: 150
nodes:
  - name: source
    type: tpsc.source.synthetic
    params: {objects: "box, soda_can, juice", cameras: 3, offsets: [-0.35, 0, 0, 0, 0.35, 0]}
  - name: fuse
    type: tpsc.preprocessor.fuse
  - name: crop
    type: tpsc.preprocessor.crop_objects
    params: {margin: 0.14, start_margin: 0.02}
  - name: voxel
    type: tpsc.preprocessor.voxel_grid
    params: {leaf: 0.005}
  - name: normals
    type: tpsc.preprocessor.normals
    params: {radius: 0.015}
  # Mutual occlusion: each filter gets its model without the points its neighbours (at their
  # previous estimates) hide from every camera facing them.
  - name: visible
    type: tpsc.preprocessor.visible_models
  # ---- box
  - {name: crop_box, type: tpsc.preprocessor.crop, params: {margin: 0.14, start_margin: 0.02}}
  - name: detector_box
    type: tpsc.primitive_detector.ransac
    params: {margin: 0.09, distance_threshold: 0.004, min_inliers: 60, max_primitives: 5}
  - {name: solver_box, type: tpsc.constraint_solver.psc, params: {max_angle_deg: 15, max_distance: 0.015}}
  - name: filter_box
    type: tpsc.filter.particle
    params:
      {adapt_particles: true, min_particles: 150, max_particles: 500, init: groundtruth, velocity: 0.8,
       likelihood: {type: tpsc.likelihood.fused, params: {radius: 0.01, sigma: 0.01, alpha_c: 0.1}}}
  - {name: evaluation_box, type: tpsc.sink.evaluation, params: {folder: evaluation/box}}
  # ---- soda_can
  - {name: crop_soda_can, type: tpsc.preprocessor.crop, params: {margin: 0.14, start_margin: 0.02}}
  - name: detector_soda_can
    type: tpsc.primitive_detector.ransac
    params: {margin: 0.09, distance_threshold: 0.004, min_inliers: 60, max_primitives: 5}
  - {name: solver_soda_can, type: tpsc.constraint_solver.psc, params: {max_angle_deg: 15, max_distance: 0.015}}
  - name: filter_soda_can
    type: tpsc.filter.particle
    params:
      {adapt_particles: true, min_particles: 150, max_particles: 500, init: groundtruth, velocity: 0.8,
       likelihood: {type: tpsc.likelihood.fused, params: {radius: 0.01, sigma: 0.01, alpha_c: 0.1}}}
  - {name: evaluation_soda_can, type: tpsc.sink.evaluation, params: {folder: evaluation/soda_can}}
  # ---- juice
  - {name: crop_juice, type: tpsc.preprocessor.crop, params: {margin: 0.14, start_margin: 0.02}}
  - name: detector_juice
    type: tpsc.primitive_detector.ransac
    params: {margin: 0.09, distance_threshold: 0.004, min_inliers: 60, max_primitives: 5}
  - {name: solver_juice, type: tpsc.constraint_solver.psc, params: {max_angle_deg: 15, max_distance: 0.015}}
  - name: filter_juice
    type: tpsc.filter.particle
    params:
      {adapt_particles: true, min_particles: 150, max_particles: 500, init: groundtruth, velocity: 0.8,
       likelihood: {type: tpsc.likelihood.fused, params: {radius: 0.01, sigma: 0.01, alpha_c: 0.1}}}
  - {name: evaluation_juice, type: tpsc.sink.evaluation, params: {folder: evaluation/juice}}
connections:
  - {from: source.frame, to: fuse.frame}
  - {from: fuse.cloud, to: crop.cloud}
  - {from: source.model, to: crop.model}
  - {from: source.groundtruth, to: crop.groundtruth}
  - {from: filter_box.estimate, to: crop.estimate, delay: 1}
  - {from: source.model1, to: crop.model1}
  - {from: source.groundtruth1, to: crop.groundtruth1}
  - {from: filter_soda_can.estimate, to: crop.estimate1, delay: 1}
  - {from: source.model2, to: crop.model2}
  - {from: source.groundtruth2, to: crop.groundtruth2}
  - {from: filter_juice.estimate, to: crop.estimate2, delay: 1}
  - {from: crop.cloud, to: voxel.cloud}
  - {from: voxel.cloud, to: normals.cloud}
  - {from: normals.cloud, to: visible.cloud}
  # ---- box: object 0 of the source (its ports model, groundtruth)
  - {from: normals.cloud, to: crop_box.cloud}
  - {from: filter_box.estimate, to: crop_box.estimate, delay: 1}
  - {from: source.groundtruth, to: crop_box.groundtruth}
  - {from: source.model, to: crop_box.model}
  - {from: crop_box.cloud, to: detector_box.cloud}
  - {from: filter_box.estimate, to: detector_box.estimate, delay: 1}
  - {from: source.model, to: detector_box.model}
  - {from: detector_box.primitives, to: solver_box.primitives}
  - {from: source.model, to: solver_box.model}
  - {from: filter_box.estimate, to: solver_box.estimate, delay: 1}
  - {from: crop_box.cloud, to: filter_box.cloud}
  - {from: solver_box.constraints, to: filter_box.constraints}
  - {from: source.model, to: visible.model}
  - {from: filter_box.estimate, to: visible.estimate, delay: 1}
  - {from: visible.model, to: filter_box.model}
  - {from: source.groundtruth, to: filter_box.groundtruth}
  - {from: filter_box.estimate, to: evaluation_box.estimate}
  - {from: source.groundtruth, to: evaluation_box.groundtruth}
  - {from: source.model, to: evaluation_box.model}
  # ---- soda_can: object 1 of the source (its ports model1, groundtruth1)
  - {from: normals.cloud, to: crop_soda_can.cloud}
  - {from: filter_soda_can.estimate, to: crop_soda_can.estimate, delay: 1}
  - {from: source.groundtruth1, to: crop_soda_can.groundtruth}
  - {from: source.model1, to: crop_soda_can.model}
  - {from: crop_soda_can.cloud, to: detector_soda_can.cloud}
  - {from: filter_soda_can.estimate, to: detector_soda_can.estimate, delay: 1}
  - {from: source.model1, to: detector_soda_can.model}
  - {from: detector_soda_can.primitives, to: solver_soda_can.primitives}
  - {from: source.model1, to: solver_soda_can.model}
  - {from: filter_soda_can.estimate, to: solver_soda_can.estimate, delay: 1}
  - {from: crop_soda_can.cloud, to: filter_soda_can.cloud}
  - {from: solver_soda_can.constraints, to: filter_soda_can.constraints}
  - {from: source.model1, to: visible.model1}
  - {from: filter_soda_can.estimate, to: visible.estimate1, delay: 1}
  - {from: visible.model1, to: filter_soda_can.model}
  - {from: source.groundtruth1, to: filter_soda_can.groundtruth}
  - {from: filter_soda_can.estimate, to: evaluation_soda_can.estimate}
  - {from: source.groundtruth1, to: evaluation_soda_can.groundtruth}
  - {from: source.model1, to: evaluation_soda_can.model}
  # ---- juice: object 2 of the source (its ports model2, groundtruth2)
  - {from: normals.cloud, to: crop_juice.cloud}
  - {from: filter_juice.estimate, to: crop_juice.estimate, delay: 1}
  - {from: source.groundtruth2, to: crop_juice.groundtruth}
  - {from: source.model2, to: crop_juice.model}
  - {from: crop_juice.cloud, to: detector_juice.cloud}
  - {from: filter_juice.estimate, to: detector_juice.estimate, delay: 1}
  - {from: source.model2, to: detector_juice.model}
  - {from: detector_juice.primitives, to: solver_juice.primitives}
  - {from: source.model2, to: solver_juice.model}
  - {from: filter_juice.estimate, to: solver_juice.estimate, delay: 1}
  - {from: crop_juice.cloud, to: filter_juice.cloud}
  - {from: solver_juice.constraints, to: filter_juice.constraints}
  - {from: source.model2, to: visible.model2}
  - {from: filter_juice.estimate, to: visible.estimate2, delay: 1}
  - {from: visible.model2, to: filter_juice.model}
  - {from: source.groundtruth2, to: filter_juice.groundtruth}
  - {from: filter_juice.estimate, to: evaluation_juice.estimate}
  - {from: source.groundtruth2, to: evaluation_juice.groundtruth}
  - {from: source.model2, to: evaluation_juice.model}
