# TPSC (color+3D+PSC) on a recorded PCD/PLY sequence (docs/real-data.md):
#   tpsc make-sequence tests/data/real/mosd/test0.pcd --label 20 --out /tmp/seq   # or your own
#   tpsc run pipelines/pcd_sequence.yaml --set source.cameras=/tmp/seq/cameras.yaml \
#       --set source.groundtruth=/tmp/seq/groundtruth.txt --set model.file=/tmp/seq/model.yaml --out /tmp/run
# A plain directory of frames: --set source.path=DIR (and source.camera_pose=[x,y,z,qx,qy,qz,qw]
# when the camera is not at the world origin). The filter starts from the ground truth's first
# pose (init: auto); without source.groundtruth the detector finds the object in the first frame
# (docs/detection.md), or give a pose: --set filter.init=pose --set
# filter.initial_pose=[x,y,z,roll,pitch,yaw]. pipelines/pcl_baseline.yaml is this graph with the
# filter node swapped for PCL's tracker.
name: pcd_sequence
description: "TPSC (color+3D+PSC) on a recorded PCD/PLY sequence"
seed: 1
nodes:
  - name: source
    type: tpsc.source.sequence
    # read only the model's bounding sphere (model connected) + margin around the previous
    # estimate; frame 0 around the pose the filter starts from (roi_initial, + start_margin);
    # frame i+1 read in the background while the pipeline works on frame i (read_ahead: the
    # same points as without)
    params: {path: "", groundtruth: "", realtime: false, on_error: skip, margin: 0.03,
             start_margin: 0.02, roi_initial: groundtruth, read_ahead: 0.005}
  - name: model
    type: tpsc.source.model
    params: {file: ""}
  - name: fuse
    type: tpsc.preprocessor.fuse
  - name: crop
    type: tpsc.preprocessor.crop
    params: {margin: 0.03, start_margin: 0.02}  # the model's sphere + 3 cm, as the source reads
  - name: voxel
    type: tpsc.preprocessor.voxel_grid
    params: {leaf: 0.007}  # 7 mm with 18 mm normals: lower RMS than 5 / 12 mm, 1/2 the points
  - name: normals
    type: tpsc.preprocessor.normals
    params: {radius: 0.018}
  - name: detector
    type: tpsc.primitive_detector.ransac
    params: {margin: 0.03, distance_threshold: 0.004, min_inliers: 60, max_primitives: 5,
             refine_iterations: 3}  # 3 plane refits: the box of test0 needs them (1: 2.8 mm RMS x)
  - name: solver
    type: tpsc.constraint_solver.psc
    params: {max_angle_deg: 15, max_distance: 0.006}  # 6 mm: contact only once it touches
  - name: filter
    type: tpsc.filter.particle
    params:
      adapt_particles: true
      min_particles: 60   # K = 60 + 240 * free DoF / 6: 60 when the constraints fix the pose
      max_particles: 300
      init: auto          # the ground truth when the sequence has one, else the detector
      likelihood:
        type: tpsc.likelihood.fused
        # field cells of 7.5 mm (default r/2 = 5 mm): the per-frame field build is 2.4x smaller,
        # same accuracy on the real sequences (docs/real-data.md)
        params: {radius: 0.01, sigma: 0.01, alpha_c: 0.3, field_cell: 0.0075}
  - name: evaluation
    type: tpsc.sink.evaluation
connections:
  - {from: source.frame, to: fuse.frame}
  - {from: filter.estimate, to: source.estimate, delay: 1}
  - {from: model.model, to: source.model}
  - {from: fuse.cloud, to: crop.cloud}
  - {from: filter.estimate, to: crop.estimate, delay: 1}
  - {from: source.groundtruth, to: crop.groundtruth}
  - {from: model.model, to: crop.model}
  - {from: crop.cloud, to: voxel.cloud}
  - {from: voxel.cloud, to: normals.cloud}
  - {from: normals.cloud, to: detector.cloud}
  - {from: filter.estimate, to: detector.estimate, delay: 1}
  - {from: detector.primitives, to: solver.primitives}
  - {from: model.model, to: solver.model}
  - {from: model.model, to: detector.model}
  - {from: filter.estimate, to: solver.estimate, delay: 1}
  - {from: normals.cloud, to: filter.cloud}
  - {from: solver.constraints, to: filter.constraints}
  - {from: detector.primitives, to: filter.primitives}
  - {from: model.model, to: filter.model}
  - {from: source.groundtruth, to: filter.groundtruth}
  - {from: filter.estimate, to: evaluation.estimate}
  - {from: source.groundtruth, to: evaluation.groundtruth}
  - {from: model.model, to: evaluation.model}
