# TPSC on a recorded PCD/PLY sequence with the particle filter and the likelihood on the GPU:
# pipelines/pcd_sequence.yaml with `tpsc.filter.particle` -> `tpsc.cuda.filter.particle` and
# `tpsc.likelihood.fused` -> `tpsc.cuda.likelihood.fused`, every parameter the same. Same --set
# keys (docs/real-data.md); `tpsc eval --corpus --trackers cuda` runs it (docs/robustness.md):
#   tpsc run pipelines/pcd_sequence_cuda.yaml --set source.cameras=/tmp/seq/cameras.yaml \
#       --set source.groundtruth=/tmp/seq/groundtruth.txt --set model.file=/tmp/seq/model.yaml --out /tmp/run
# Without a GPU it fails at configuration ("no CUDA device: ...", exit 2); with
# `--set filter.fallback=cpu` it runs the CPU filter instead and says so (docs/cuda.md).
name: pcd_sequence_cuda
description: "TPSC (color+3D+PSC) on a recorded PCD/PLY sequence, filter and likelihood on the GPU"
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
    type: tpsc.cuda.filter.particle
    params:
      adapt_particles: true
      min_particles: 60   # K = 60 + 240 * free DoF / 6: 60 when the constraints fix the pose
      max_particles: 300
      init: auto          # the ground truth when the sequence has one, else the detector
      likelihood:
        type: tpsc.cuda.likelihood.fused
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
