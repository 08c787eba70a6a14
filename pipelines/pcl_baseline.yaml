# PCL's tracker (tpsc.pcl_tracker: KLDAdaptiveParticleFilterOMPTracker, the tutorial's set-up) on
# the same source and preprocessing as pipelines/pcd_sequence.yaml: only the `filter` node differs
# (its constraints input is ignored; the detector/solver stay so that both graphs do equal work
# upstream). Same --set keys as pcd_sequence.yaml (docs/real-data.md):
#   tpsc make-sequence ../shared/data/real/mosd/test0.pcd --label 20 --out /tmp/seq   # or your own
#   tpsc run pipelines/pcl_baseline.yaml --set source.cameras=/tmp/seq/cameras.yaml \
#       --set source.groundtruth=/tmp/seq/groundtruth.txt --set model.file=/tmp/seq/model.yaml --out /tmp/run
# A plain directory of frames: --set source.path=DIR (and source.camera_pose=[x,y,z,qx,qy,qz,qw]
# when the camera is not at the world origin). The filter starts from the ground truth's first
# pose (init: groundtruth); without ground truth use --set filter.init=pose
# --set filter.initial_pose=[x,y,z,roll,pitch,yaw].
name: pcl_baseline
description: "PCL KLDAdaptiveParticleFilterOMPTracker on a recorded PCD/PLY sequence"
seed: 1
nodes:
  - name: source
    type: tpsc.sequence
    params: {path: "", groundtruth: "", realtime: false, on_error: skip}
  - name: model
    type: tpsc.model
    params: {file: ""}
  - name: fuse
    type: tpsc.fuse
  - name: crop
    type: tpsc.crop
    params: {radius: 0.2}
  - name: voxel
    type: tpsc.voxel_grid
    params: {leaf: 0.004}
  - name: normals
    type: tpsc.normals
    params: {radius: 0.015}
  - name: detector
    type: tpsc.primitive_detector
    params: {radius: 0.2, distance_threshold: 0.004, min_inliers: 60, max_primitives: 5}
  - name: solver
    type: tpsc.constraint_solver
    params: {max_angle_deg: 15, max_distance: 0.006}  # 6 mm: contact only once it touches
  - name: filter
    type: tpsc.pcl_tracker
    params:
      particles: 300
      max_particles: 300
      init: groundtruth
      coherence_distance: 0.01
      hsv_weight: 0.0
      threads: 2
  - name: evaluation
    type: tpsc.evaluation
connections:
  - {from: source.frame, to: fuse.frame}
  - {from: fuse.cloud, to: crop.cloud}
  - {from: filter.estimate, to: crop.estimate, delay: 1}
  - {from: crop.cloud, to: voxel.cloud}
  - {from: voxel.cloud, to: normals.cloud}
  - {from: normals.cloud, to: detector.cloud}
  - {from: filter.estimate, to: detector.estimate, delay: 1}
  - {from: detector.primitives, to: solver.primitives}
  - {from: model.model, to: solver.model}
  - {from: filter.estimate, to: solver.estimate, delay: 1}
  - {from: normals.cloud, to: filter.cloud}
  - {from: solver.constraints, to: filter.constraints}
  - {from: model.model, to: filter.model}
  - {from: source.groundtruth, to: filter.groundtruth}
  - {from: filter.estimate, to: evaluation.estimate}
  - {from: source.groundtruth, to: evaluation.groundtruth}
  - {from: model.model, to: evaluation.model}
