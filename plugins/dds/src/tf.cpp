// TfTree (tpsc/dds/dds.h): the static transforms of /tf_static, chained from a frame up to the
// world frame.
#include <Eigen/Geometry>
#include <cmath>

#include "tpsc/dds/dds.h"

namespace tpsc::dds {

namespace {
// tf2 names frames without a leading slash ("/base" and "base" are one frame).
std::string frame_name(const std::string& f) {
  return !f.empty() && f.front() == '/' ? f.substr(1) : f;
}
Eigen::Isometry3d to_iso(const sdk::Pose& p) {
  Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
  m.linear() = Eigen::Quaterniond(p.q[3], p.q[0], p.q[1], p.q[2]).normalized().toRotationMatrix();
  m.translation() = Eigen::Vector3d(p.t[0], p.t[1], p.t[2]);
  return m;
}
sdk::Pose to_pose(const Eigen::Isometry3d& m) {
  const Eigen::Quaterniond q(m.linear());
  sdk::Pose p;
  p.t = {m.translation()[0], m.translation()[1], m.translation()[2]};
  p.q = {q.x(), q.y(), q.z(), q.w()};
  return p;
}
}  // namespace

bool TfTree::set(const std::string& parent, const std::string& child,
                 const sdk::Pose& parent_from_child) {
  const std::string p = frame_name(parent), c = frame_name(child);
  if (p.empty() || c.empty() || p == c || !sdk::is_finite(parent_from_child)) return false;
  const auto& q = parent_from_child.q;
  if (!(std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]) > 1e-9)) return false;
  edges_[c] = {p, parent_from_child};
  return true;
}

std::optional<sdk::Pose> TfTree::lookup(const std::string& world, const std::string& frame) const {
  const std::string target = frame_name(world);
  std::string at = frame_name(frame);
  Eigen::Isometry3d target_from_frame = Eigen::Isometry3d::Identity();
  // Up the tree from `frame`: each step prepends parent_from_child. A cycle (two publishers
  // disagreeing) ends at the step limit.
  for (std::size_t steps = 0; at != target; ++steps) {
    const auto it = edges_.find(at);
    if (it == edges_.end() || steps > edges_.size()) return std::nullopt;
    target_from_frame = to_iso(it->second.parent_from_child) * target_from_frame;
    at = it->second.parent;
  }
  return to_pose(target_from_frame);
}

}  // namespace tpsc::dds
