# PCL's tracker (tpsc.filter.pcl_tracker, set up as PCL's tracking tutorial with pcl_baseline.yaml's
# settings) on the built-in synthetic scene: pipelines/tpsc.yaml's source, fuse, crop and voxel
# grid, with the filter swapped for tpsc.filter.pcl_tracker as pipelines/pcl_baseline.yaml does for
# pcd_sequence.yaml. It gets no normals, primitive detector or constraint solver, because it uses
# none of them (use_normal: false). `tpsc eval --corpus` runs it on the corpus's synthetic entries
# (docs/robustness.md):
#   tpsc run pipelines/pcl_synthetic.yaml --set source.object=box --out /tmp/pcl_synthetic
name: pcl_synthetic
description: "PCL KLDAdaptiveParticleFilterOMPTracker on the built-in synthetic scene"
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
    params: {margin: 0.14, start_margin: 0.02}  # as in tpsc.yaml: both trackers get the same points
  - name: voxel
    type: tpsc.preprocessor.voxel_grid
    params: {leaf: 0.005}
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
  - {from: fuse.cloud, to: crop.cloud}
  - {from: filter.estimate, to: crop.estimate, delay: 1}
  - {from: source.groundtruth, to: crop.groundtruth}
  - {from: source.model, to: crop.model}
  - {from: crop.cloud, to: voxel.cloud}
  - {from: voxel.cloud, to: filter.cloud}
  - {from: source.model, to: filter.model}
  - {from: source.groundtruth, to: filter.groundtruth}
  - {from: filter.estimate, to: evaluation.estimate}
  - {from: source.groundtruth, to: evaluation.groundtruth}
  - {from: source.model, to: evaluation.model}
