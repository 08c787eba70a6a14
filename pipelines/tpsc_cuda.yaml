# Full TPSC (color+3D+PSC, method.md §7) with the particle filter and the likelihood on the GPU:
# the chain of pipelines/tpsc.yaml with `tpsc.filter.particle` -> `tpsc.cuda.filter.particle`
# and `tpsc.likelihood.fused` -> `tpsc.cuda.likelihood.fused` (same parameters). Runs on the
# built-in synthetic scene:
#   tpsc run pipelines/tpsc_cuda.yaml --out /tmp/tpsc_cuda
# Without a GPU it fails at configuration ("no CUDA device: ...", exit 2); with
# `--set filter.fallback=cpu` it runs the CPU filter instead and says so. docs/cuda.md.
# The likelihood's scene structure is `field` (the default of tpsc.likelihood.* and
# tpsc.cuda.likelihood.*, built on the GPU each frame); `--set filter.likelihood.structure=dense`
# selects the exact grid.
name: tpsc_cuda
description: "full TPSC on the GPU: D_f (alpha_c 0.3) + primitive shape constraints, 500 particles"
seed: 1
frames: 150
nodes:
  - name: source
    type: tpsc.source.synthetic
    # The render runs ahead in the prefetch thread beside the frame loop's OpenMP stages: leaving
    # them 4 cores (threads: -4) gave 205-208 fps against 178-191 with all cores (16-core host).
    params: {object: juice, cameras: 3, threads: -4}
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
    params: {margin: 0.09}
  - name: solver
    type: tpsc.constraint_solver.psc
  - name: filter
    type: tpsc.cuda.filter.particle
    params:
      particles: 500
      adapt_particles: true
      min_particles: 150
      max_particles: 500
      init: groundtruth
      likelihood: {type: tpsc.cuda.likelihood.fused, params: {radius: 0.01, sigma: 0.01, alpha_c: 0.3}}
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
