# TPSC live on ROS 2-compatible DDS streams (docs/live.md): the graph of pcd_sequence.yaml with
# the sequence source swapped for tpsc.dds.source.pointcloud and the evaluation for tpsc.dds.sink.pose.
#   tpsc publish --sequence /tmp/seq/cameras.yaml --camera 0 &     # or a ROS 2 camera driver
#   tpsc run pipelines/live.yaml --set source.topics=[/tpsc/cam0/points] \
#       --set model.file=/tmp/seq/model.yaml --out /tmp/live      # Ctrl-C ends it cleanly
# Several cameras: --set source.cameras=cameras.yaml ([{name, topic, pose}]). The filter starts
# from the detector on the first frame (docs/detection.md), or give a pose:
# --set filter.init=pose --set filter.initial_pose=[x,y,z,roll,pitch,yaw].
name: live
description: "TPSC (color+3D+PSC) live on ROS 2 PointCloud2 topics over Cyclone DDS"
seed: 1
# no end of its own: SIGINT/SIGTERM finish it (metrics, trajectory); no prefetch (the newest
# frame, never a queued one); the sink prints the status line
live: true
nodes:
  - name: source
    type: tpsc.dds.source.pointcloud
    # the cameras' PointCloud2 topics, in camera order, with their extrinsics: either
    # `cameras: FILE` ([{name, topic, pose: [x y z qx qy qz qw]}]) or `topics` + `poses`, or
    # `extrinsics: tf`: world_frame -> each cloud's header frame_id from /tf_static
    params: {topics: [/tpsc/cam0/points], cameras: "", poses: [], extrinsics: yaml,
             world_frame: world, domain: -1, sync_window: 0.010, sync_wait: 0.015}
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
      init: auto          # no ground truth live: the detector (or init: pose + initial_pose)
      likelihood:
        type: tpsc.likelihood.fused
        # field cells of 7.5 mm (default r/2 = 5 mm): the per-frame field build is 2.4x smaller,
        # same accuracy on the real sequences (docs/real-data.md)
        params: {radius: 0.01, sigma: 0.01, alpha_c: 0.3, field_cell: 0.0075}
  - name: sink
    type: tpsc.dds.sink.pose
    # /tpsc/pose (PoseStamped), /tpsc/pose_with_covariance (PoseWithCovarianceStamped: the
    # filter's 6x6 covariance), /tpsc/status (TrackStatus), /tf; <out>/trajectory.txt (TUM,
    # the frames' own stamps); the live status line; latency p50/p99 in metrics.json
    params: {topic: /tpsc/pose, covariance_topic: /tpsc/pose_with_covariance,
             status_topic: /tpsc/status, tf_topic: /tf, frame_id: world,
             child_frame_id: tpsc_object, domain: -1}
connections:
  - {from: source.frame, to: fuse.frame}
  - {from: fuse.cloud, to: crop.cloud}
  - {from: filter.estimate, to: crop.estimate, delay: 1}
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
  - {from: filter.estimate, to: sink.estimate}
