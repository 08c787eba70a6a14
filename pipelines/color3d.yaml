# The paper's "color+3D" tracker (method.md §7): fused D_f = (1-a) D_p + a D_c with a > 0, no
# constraints, fixed K. Runs on the built-in synthetic scene with no data on disk:
#   tpsc run pipelines/color3d.yaml --out /tmp/color3d
# The filter starts from the ground truth of frame 0 (init: groundtruth); see docs/filter.md.
name: color3d
description: "color+3D: D_f (alpha_c 0.1), no constraints, 500 particles"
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
  - name: filter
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
  - {from: normals.cloud, to: filter.cloud}
  - {from: source.model, to: filter.model}
  - {from: source.groundtruth, to: filter.groundtruth}
  - {from: filter.estimate, to: evaluation.estimate}
  - {from: source.groundtruth, to: evaluation.groundtruth}
  - {from: source.model, to: evaluation.model}
