# A/B in one run: one source feeds two filter branches that differ ONLY in their likelihood
# model (a: D_p, b: D_f with colour), each with its own crop (fed back from its own estimate),
# voxel grid, normals, filter and evaluation sink, so both models see the very same frames and
# the same random draws (same seed) and report side by side in metrics.json:
#   tpsc run pipelines/ab_likelihood.yaml --out /tmp/ab
#   -> nodes.eval_a.*, nodes.eval_b.*, /tmp/ab/eval_a/, /tmp/ab/eval_b/
name: ab_likelihood
description: "A/B: D_p vs D_f on the same frames"
seed: 1
frames: 150
nodes:
  - name: source
    type: tpsc.source.synthetic
    params: {object: juice, cameras: 3}
  - name: fuse
    type: tpsc.preprocessor.fuse
  # --- branch a: point likelihood
  - name: crop_a
    type: tpsc.preprocessor.crop
    # the model's bounding sphere (juice: 0.11 m) + 14 cm, the 0.25 m of before
    params: {margin: 0.14, start_margin: 0.02}
  - name: voxel_a
    type: tpsc.preprocessor.voxel_grid
    params: {leaf: 0.005}
  - name: normals_a
    type: tpsc.preprocessor.normals
    params: {radius: 0.015}
  - name: filter_a
    type: tpsc.filter.particle
    params:
      particles: 500
      adapt_color: false     # baseline tracker: fixed K, noise and alpha_c (method.md §7); adaptation is TPSC's
      motion: fixed          # baseline tracker: the paper's w_def for every particle (docs/filter.md "Motion")
      degraded_rise: 0       # baseline tracker: the paper's state, from the best likelihood alone
      lost_rise: 0
      redetect_after: 0      # baseline tracker: no global re-detection (docs/detection.md)
      init: groundtruth
      velocity: 0.8          # (beyond) constant-velocity drift; 0 = pure Brownian (docs/filter.md)
      likelihood: {type: tpsc.likelihood.point, params: {radius: 0.01, sigma: 0.01}}
  - name: eval_a
    type: tpsc.sink.evaluation
  # --- branch b: fused likelihood (the only difference)
  - name: crop_b
    type: tpsc.preprocessor.crop
    params: {margin: 0.14, start_margin: 0.02}
  - name: voxel_b
    type: tpsc.preprocessor.voxel_grid
    params: {leaf: 0.005}
  - name: normals_b
    type: tpsc.preprocessor.normals
    params: {radius: 0.015}
  - name: filter_b
    type: tpsc.filter.particle
    params:
      particles: 500
      adapt_color: false     # baseline tracker: fixed K, noise and alpha_c (method.md §7); adaptation is TPSC's
      motion: fixed          # baseline tracker: the paper's w_def for every particle (docs/filter.md "Motion")
      degraded_rise: 0       # baseline tracker: the paper's state, from the best likelihood alone
      lost_rise: 0
      redetect_after: 0      # baseline tracker: no global re-detection (docs/detection.md)
      init: groundtruth
      velocity: 0.8          # (beyond) constant-velocity drift; 0 = pure Brownian (docs/filter.md)
      likelihood: {type: tpsc.likelihood.fused, params: {radius: 0.01, sigma: 0.01, alpha_c: 0.1}}
  - name: eval_b
    type: tpsc.sink.evaluation
connections:
  - {from: source.frame, to: fuse.frame}
  - {from: fuse.cloud, to: crop_a.cloud}
  - {from: filter_a.estimate, to: crop_a.estimate, delay: 1}
  - {from: source.groundtruth, to: crop_a.groundtruth}
  - {from: source.model, to: crop_a.model}
  - {from: crop_a.cloud, to: voxel_a.cloud}
  - {from: voxel_a.cloud, to: normals_a.cloud}
  - {from: normals_a.cloud, to: filter_a.cloud}
  - {from: source.model, to: filter_a.model}
  - {from: source.groundtruth, to: filter_a.groundtruth}
  - {from: filter_a.estimate, to: eval_a.estimate}
  - {from: source.groundtruth, to: eval_a.groundtruth}
  - {from: source.model, to: eval_a.model}
  - {from: fuse.cloud, to: crop_b.cloud}
  - {from: filter_b.estimate, to: crop_b.estimate, delay: 1}
  - {from: source.groundtruth, to: crop_b.groundtruth}
  - {from: source.model, to: crop_b.model}
  - {from: crop_b.cloud, to: voxel_b.cloud}
  - {from: voxel_b.cloud, to: normals_b.cloud}
  - {from: normals_b.cloud, to: filter_b.cloud}
  - {from: source.model, to: filter_b.model}
  - {from: source.groundtruth, to: filter_b.groundtruth}
  - {from: filter_b.estimate, to: eval_b.estimate}
  - {from: source.groundtruth, to: eval_b.groundtruth}
  - {from: source.model, to: eval_b.model}
