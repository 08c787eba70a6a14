// The detection tests' synthetic scene: test_scene's box on a table seen by three cameras, fused
// into the world frame, voxelized at 7 mm with 18 mm normals (as pipelines/pcd_sequence.yaml).
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cmath>

#include "tpsc/model/model.h"
#include "tpsc/preprocess/preprocess.h"
#include "tpsc/sdk/types.h"
#include "tpsc/testing/box_scene.h"

namespace dettest {

inline tpsc::sdk::PointCloud preprocess(const tpsc::sdk::PointCloud& fused, float leaf = 0.007f,
                                        float normal_radius = 0.018f) {
  tpsc::sdk::PointCloud v;
  tpsc::pre::voxel_grid(fused, leaf, v);
  tpsc::pre::NormalOptions no;
  no.radius = normal_radius;
  no.threads = 2;
  tpsc::pre::normals_grid(v, no);
  return v;
}

inline tpsc::sdk::PointCloud box_scene_cloud(const tpsc::test_scene::BoxScene& s) {
  tpsc::sdk::PointCloud fused;
  tpsc::pre::fuse(tpsc::test_scene::render(s), fused);
  return preprocess(fused);
}

// The test box's model: its surface sample, its six faces, resting on the support.
inline tpsc::sdk::ObjectModel box_object(const std::array<double, 3>& size) {
  tpsc::sdk::ObjectModel m = tpsc::test_scene::box_model(size, 0.005);
  m.primitives = tpsc::model::box_faces({size[0], size[1], size[2]});
  m.environment.push_back({"bottom", "support", "coincident", 0.0});
  return m;
}

inline tpsc::sdk::Pose yawed(double x, double y, double z, double yaw) {
  tpsc::sdk::Pose p;
  p.t = {x, y, z};
  p.q = {0.0, 0.0, std::sin(yaw / 2), std::cos(yaw / 2)};
  return p;
}

}  // namespace dettest
