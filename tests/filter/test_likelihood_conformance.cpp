// Any likelihood model works in the CPU particle filter: every component of kind Likelihood that
// the loaded plugins register (the CPU models, the GPU models where a GPU is) drives
// tpsc.filter.particle, through the framework and the real .so files, along a moving box. The
// bound is one every model that carries pose information meets, the colour-only D_c included
// (it pins the pose loosely: 19 mm here, against 2-9 mm with the point term).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "tpsc/framework/host.h"
#include "tpsc/sdk/component.h"
#include "tpsc/sdk/geometry.h"
#include "tpsc/testing/box_scene.h"
#include "tpsc/testing/plugins.h"

namespace {

namespace sdk = tpsc::sdk;
namespace fw = tpsc::fw;
namespace geom = tpsc::sdk::geom;

using tpsc::test_plugins::registry;

// The model's surface at `pose` (normals and colours kept), seen from one viewpoint above the
// table, plus a table plane of points that no pose of the box explains.
sdk::PointCloud observe(const sdk::ObjectModel& model, const sdk::Pose& pose) {
  double R[9];
  const double q[4] = {pose.q[0], pose.q[1], pose.q[2], pose.q[3]};
  geom::quat_to_matrix(q, R);
  sdk::PointCloud c;
  const sdk::PointCloud& s = model.surface;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double p[3] = {s.xyz[3 * i], s.xyz[3 * i + 1], s.xyz[3 * i + 2]};
    const double n[3] = {s.normal[3 * i], s.normal[3 * i + 1], s.normal[3 * i + 2]};
    double pr[3], nr[3];
    geom::rotate(R, p, pr);
    geom::rotate(R, n, nr);
    for (int k = 0; k < 3; ++k) {
      c.xyz.push_back(static_cast<float>(pr[k] + pose.t[k]));
      c.normal.push_back(static_cast<float>(nr[k]));
    }
    c.rgb.insert(c.rgb.end(), s.rgb.begin() + 3 * i, s.rgb.begin() + 3 * i + 3);
  }
  const auto table = tpsc::test_scene::table_color();
  for (int ix = -30; ix <= 30; ++ix)
    for (int iy = -30; iy <= 30; ++iy) {
      c.xyz.insert(c.xyz.end(), {0.01f * ix, 0.01f * iy, 0.0f});
      c.normal.insert(c.normal.end(), {0.0f, 0.0f, 1.0f});
      c.rgb.insert(c.rgb.end(), table.begin(), table.end());
    }
  c.viewpoints = {{0.6f, 0.0f, 0.8f}};
  return c;
}

// Worst translation error [m] of the filter node over 10 frames of a box (20 x 10 x 7 cm) moving
// 3 mm and 1 degree per frame (28 mm in all), started from the ground truth; a lost state
// counts as failure.
double track(sdk::Node& node) {
  auto model =
      std::make_shared<const sdk::ObjectModel>(tpsc::test_scene::box_model({0.2, 0.1, 0.07}, 0.01));
  double worst = 0.0;
  for (int f = 0; f < 10; ++f) {
    sdk::Pose pose;
    const double yaw = 0.3 + 0.0175 * f;
    pose.t = {0.003 * f, 0.001 * f, 0.035};
    pose.q = {0.0, 0.0, std::sin(yaw / 2), std::cos(yaw / 2)};
    sdk::GroundTruth gt;
    gt.valid = true;
    gt.world_from_object = pose;
    sdk::FrameIO io;
    io.index = f;
    io.stamp = 0.1 * f;
    io.inputs()["cloud"] = {sdk::PortType<sdk::PointCloud>::name,
                            std::make_shared<const sdk::PointCloud>(observe(*model, pose))};
    io.inputs()["model"] = {sdk::PortType<sdk::ObjectModel>::name, model};
    io.inputs()["groundtruth"] = {sdk::PortType<sdk::GroundTruth>::name,
                                  std::make_shared<const sdk::GroundTruth>(gt)};
    node.process(io);
    auto it = io.outputs().find("estimate");
    if (it == io.outputs().end()) throw std::logic_error("no estimate");
    const auto& e = *static_cast<const sdk::Estimate*>(it->second.data.get());
    if (e.state == sdk::TrackState::Lost) return 1.0;
    double d2 = 0.0;
    for (int k = 0; k < 3; ++k) d2 += std::pow(e.world_from_object.t[k] - pose.t[k], 2);
    worst = std::max(worst, std::sqrt(d2));
  }
  return worst;
}

TEST(LikelihoodConformance, EveryRegisteredLikelihoodTracksInTheCpuFilter) {
  std::vector<std::string> types, skipped;
  for (const auto& t : registry().types())
    if (registry().find(t)->kind == sdk::ComponentKind::Likelihood) types.push_back(t);
  ASSERT_GE(types.size(), 3u) << "tpsc_likelihood not found on the plugin path";
  for (const auto& type : types) {
    SCOPED_TRACE(type);
    auto node = std::dynamic_pointer_cast<sdk::Node>(fw::create_component(
        registry(), "tpsc.filter.particle", "{particles: 300, likelihood: " + type + "}", 2));
    ASSERT_TRUE(node);
    try {
      EXPECT_LT(track(*node), 0.025);
    } catch (const std::runtime_error& e) {
      // A GPU model on a machine without a GPU: its first frame says so.
      if (std::string(e.what()).find("no CUDA device") == std::string::npos) throw;
      skipped.push_back(type);
    }
  }
  for (const auto& t : skipped) std::printf("skipped %s: no CUDA device\n", t.c_str());
  EXPECT_LT(skipped.size(), types.size()) << "no likelihood ran";
}

}  // namespace
