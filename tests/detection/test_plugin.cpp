// tpsc.pose_detector.primitives through the host and the real tpsc_detection.so.
#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "scene.h"
#include "tpsc/detection/verify.h"
#include "tpsc/framework/host.h"
#include "tpsc/sdk/pose_detector.h"
#include "tpsc/testing/plugins.h"

namespace {

namespace sdk = tpsc::sdk;
namespace fw = tpsc::fw;
constexpr double kDeg = 3.14159265358979323846 / 180.0;

using tpsc::test_plugins::registry;

TEST(DetectionPlugin, DeclaresThePrimitivesPoseDetector) {
  const sdk::ComponentInfo* info = registry().find("tpsc.pose_detector.primitives");
  ASSERT_NE(info, nullptr);
  EXPECT_EQ(info->kind, sdk::ComponentKind::PoseDetector);
}

TEST(DetectionPlugin, FindsTheBoxThroughThePluginAndThrowsWithoutAModel) {
  auto c = fw::create_component(registry(), "tpsc.pose_detector.primitives",
                                "{yaw_steps: 12, min_score: 0.5}");
  auto d = std::dynamic_pointer_cast<sdk::PoseDetector>(c);
  ASSERT_TRUE(d);
  tpsc::test_scene::BoxScene s;
  s.world_from_box = dettest::yawed(-0.03, 0.05, 0.035, 50 * kDeg);
  const auto scene = dettest::box_scene_cloud(s);
  EXPECT_THROW(d->detect(scene, nullptr, 1), std::runtime_error);
  d->set_model(dettest::box_object(s.box_size));
  const auto hyp = d->detect(scene, nullptr, 2);
  ASSERT_FALSE(hyp.empty());
  double dt = 0, dr = 0;
  tpsc::detection::pose_error(hyp[0].world_from_object, s.world_from_box, {}, &dt, &dr);
  EXPECT_LT(dt, 0.005);
  EXPECT_LT(dr, 5 * kDeg);
  EXPECT_FALSE(hyp[0].cue.empty());
}

TEST(DetectionPlugin, BadParametersAreConfigurationErrors) {
  // The component's std::invalid_argument, reported by the host as a configuration error.
  try {
    fw::create_component(registry(), "tpsc.pose_detector.primitives", "{up: [0, 0, 0]}");
    ADD_FAILURE() << "no error";
  } catch (const fw::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("up must be a non-zero direction"), std::string::npos);
  }
  EXPECT_THROW(fw::create_component(registry(), "tpsc.pose_detector.primitives", "{yaw_steps: 0}"),
               fw::ConfigError);
}

}  // namespace
