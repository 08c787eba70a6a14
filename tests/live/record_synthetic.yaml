# The synthetic scene written as a recording (<out>/source/cloud_%04d_cam%d.pcd, groundtruth.txt,
# cameras.yaml): the frames the live test publishes and the file-based run reads.
name: record_synthetic
nodes:
  - name: source
    type: tpsc.source.synthetic
    params: {object: juice, cameras: 3, frames: 150, write: true}
