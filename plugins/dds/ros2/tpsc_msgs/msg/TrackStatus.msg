# tpsc's tracking status, published by tpsc.dds.sink.pose (docs/live.md). Must stay field for field
# equal to tpsc_msgs::msg::dds_::TrackStatus_ in plugins/dds/idl/ros2_msgs.idl.
std_msgs/Header header
string state                  # tracking | degraded | lost
int32 free_dof                # degrees of freedom the constraints left free (0-6)
int32 particles
float64 likelihood            # exp(-D_f^2/sigma) of the best particle, [0, 1]
float64 effective_sample_size
uint32 frames_dropped         # by the source since the start: the tracker was behind
string[] missing_cameras      # cameras not in this frame (late or gone)
float64 position_std          # m: sqrt of the largest eigenvalue of the pose covariance's xyz block
float64 rotation_std          # rad: the same of its rotation block (0, 0: not computed)
