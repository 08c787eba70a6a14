# PCL's tracker (tpsc.filter.pcl_tracker: KLDAdaptiveParticleFilterOMPTracker, set up as PCL's tracking
# tutorial) on the same source and the same preprocessing nodes as pipelines/pcd_sequence.yaml
# (sequence source -> fuse -> crop around the previous estimate, on frame 0 around the ground
# truth -> voxel grid); it gets no normals, primitive detector or constraint solver, because it
# uses none of them (use_normal: false, as in the tutorial). Same --set keys as pcd_sequence.yaml
# (docs/real-data.md):
#   tpsc make-sequence tests/data/real/mosd/test0.pcd --label 20 --out /tmp/seq   # or your own
#   tpsc run pipelines/pcl_baseline.yaml --set source.cameras=/tmp/seq/cameras.yaml \
#       --set source.groundtruth=/tmp/seq/groundtruth.txt --set model.file=/tmp/seq/model.yaml --out /tmp/run
# A plain directory of frames: --set source.path=DIR (and source.camera_pose=[x,y,z,qx,qy,qz,qw]
# when the camera is not at the world origin). The filter starts from the ground truth's first
# pose (init: groundtruth); without ground truth use --set filter.init=pose
# --set filter.initial_pose=[x,y,z,roll,pitch,yaw]. `tpsc compare` runs both side by side.
name: pcl_baseline
description: "PCL KLDAdaptiveParticleFilterOMPTracker on a recorded PCD/PLY sequence"
seed: 1
nodes:
  - name: source
    type: tpsc.source.sequence
    # the same region as pcd_sequence.yaml: the model's bounding sphere + margin around the
    # previous estimate; frame 0 around the pose the filter starts from (roi_initial); frame
    # i+1 read in the background while the pipeline works on frame i (read_ahead)
    params: {path: "", groundtruth: "", realtime: false, on_error: skip, margin: 0.03,
             start_margin: 0.02, roi_initial: groundtruth, read_ahead: 0.005}
  - name: model
    type: tpsc.source.model
    params: {file: ""}
  - name: fuse
    type: tpsc.preprocessor.fuse
  - name: crop
    type: tpsc.preprocessor.crop
    params: {margin: 0.03, start_margin: 0.02}
  - name: voxel
    type: tpsc.preprocessor.voxel_grid
    params: {leaf: 0.007}  # as in pcd_sequence.yaml
  - name: filter
    type: tpsc.filter.pcl_tracker
    params:
      particles: 300
      max_particles: 300
      init: groundtruth
      coherence_distance: 0.01
      hsv_weight: 0.0
      threads: 2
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
  - {from: voxel.cloud, to: filter.cloud}
  - {from: model.model, to: filter.model}
  - {from: source.groundtruth, to: filter.groundtruth}
  - {from: filter.estimate, to: evaluation.estimate}
  - {from: source.groundtruth, to: evaluation.groundtruth}
  - {from: model.model, to: evaluation.model}
