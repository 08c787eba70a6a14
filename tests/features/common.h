// Helpers of the feature detector tests: the built-in synthetic scene fused into one world cloud,
// and pose errors that know the model's symmetries.
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "tpsc/model/model.h"
#include "tpsc/preprocess/preprocess.h"
#include "tpsc/sdk/types.h"
#include "tpsc/synthetic/synthetic.h"

namespace feat_test {

inline Eigen::Isometry3d iso(const tpsc::sdk::Pose& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(p.q[3], p.q[0], p.q[1], p.q[2]).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.t[0], p.t[1], p.t[2]);
  return T;
}

struct SyntheticCase {
  tpsc::sdk::ObjectModel model;
  tpsc::sdk::PointCloud scene;  // world frame, fused, no normals
  tpsc::sdk::Pose truth;
};

// Frame `frame` of the built-in scene with object `name` (noise on), `cameras` cameras; with
// `visible` false the object is left out of the picture (the same table, floor and distractors).
inline SyntheticCase synthetic_case(const std::string& name, int frame, int cameras = 3,
                                    bool distractors = false, bool visible = true,
                                    std::uint64_t seed = 3) {
  tpsc::synthetic::SceneOptions o;
  o.cameras = cameras;
  o.distractors = distractors;
  const tpsc::synthetic::Scene scene(tpsc::model::load_model(name), o);
  auto bodies = scene.bodies(frame);
  bodies[0].visible = visible;
  tpsc::sdk::RgbdFrame fr;
  fr.index = frame;
  fr.cameras = scene.cameras();
  const tpsc::synthetic::RenderOptions ro;
  tpsc::synthetic::render(bodies, fr.cameras, ro, seed, static_cast<std::uint32_t>(frame),
                          fr.views);
  SyntheticCase c;
  c.model = scene.object().object;
  tpsc::pre::fuse(fr, c.scene);
  c.truth = scene.object_pose(frame);
  return c;
}

struct PoseError {
  double mm = 1e9, deg = 1e9;
};

// Translation and rotation error, the smallest over the model's symmetries: rotations about its
// continuous axes, and the half turns about its frame's axes that map its surface onto itself
// (a box's 180-degree flips), checked on the surface sample.
inline PoseError pose_error(const tpsc::sdk::Pose& est, const tpsc::sdk::Pose& truth,
                            const tpsc::sdk::ObjectModel& m) {
  const Eigen::Isometry3d E = iso(est), T = iso(truth);
  std::vector<Eigen::Matrix3d> flips{Eigen::Matrix3d::Identity()};
  const auto& s = m.surface.xyz;
  for (int axis = 0; axis < 3; ++axis) {
    const Eigen::Matrix3d F =
        Eigen::AngleAxisd(M_PI, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
    double worst = 0;
    for (std::size_t i = 0; i < s.size() && worst < 0.003; i += 3 * 7) {
      const Eigen::Vector3d p = F * Eigen::Vector3d(s[i], s[i + 1], s[i + 2]);
      double best = 1e9;
      for (std::size_t j = 0; j < s.size(); j += 3)
        best = std::min(best, (Eigen::Vector3d(s[j], s[j + 1], s[j + 2]) - p).squaredNorm());
      worst = std::max(worst, std::sqrt(best));
    }
    if (worst < 0.003) flips.push_back(F);
  }
  if (flips.size() == 3) flips.push_back(flips[1] * flips[2]);
  PoseError out;
  out.mm = 1e3 * (E.translation() - T.translation()).norm();
  for (const auto& F : flips) {
    const Eigen::Matrix3d D = T.linear().transpose() * E.linear() * F;  // object-frame residual
    double deg = Eigen::AngleAxisd(D).angle() * 180.0 / M_PI;
    if (m.symmetry_rotation_axes.size() >= 2) {
      deg = 0.0;  // a sphere
    } else if (m.symmetry_rotation_axes.size() == 1) {
      // Free about the axis: only where the axis goes counts.
      const auto& a = m.symmetry_rotation_axes[0];
      const Eigen::Vector3d ax = Eigen::Vector3d(a[0], a[1], a[2]).normalized();
      deg = std::acos(std::clamp((D * ax).dot(ax), -1.0, 1.0)) * 180.0 / M_PI;
    }
    out.deg = std::min(out.deg, deg);
  }
  return out;
}

}  // namespace feat_test
