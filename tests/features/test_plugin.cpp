// tpsc.pose_detector.features through the real plugin .so and the host.
#include <gtest/gtest.h>

#include <memory>

#include "common.h"
#include "tpsc/framework/host.h"
#include "tpsc/preprocess/preprocess.h"
#include "tpsc/sdk/pose_detector.h"
#include "tpsc/testing/plugins.h"

namespace {

namespace sdk = tpsc::sdk;
namespace fw = tpsc::fw;

using tpsc::test_plugins::registry;

TEST(FeaturesPlugin, DeclaresAPoseDetectorComponent) {
  const sdk::ComponentInfo* info = registry().find("tpsc.pose_detector.features");
  ASSERT_NE(info, nullptr);
  EXPECT_EQ(info->kind, sdk::ComponentKind::PoseDetector);
}

TEST(FeaturesPlugin, DetectorFromThePluginFindsTheSyntheticCan) {
  auto c = fw::create_component(registry(), "tpsc.pose_detector.features", "{leaf: 0.007}");
  auto d = std::dynamic_pointer_cast<sdk::PoseDetector>(c);
  ASSERT_TRUE(d);
  const auto k = feat_test::synthetic_case("soda_can", 110);
  EXPECT_THROW(d->detect(k.scene, nullptr, 3), std::runtime_error);
  d->set_model(k.model);
  const auto hyps = d->detect(k.scene, nullptr, 3);
  ASSERT_FALSE(hyps.empty());
  EXPECT_EQ(hyps[0].cue, "fpfh");
  const auto e = feat_test::pose_error(hyps[0].world_from_object, k.truth, k.model);
  EXPECT_LE(e.mm, 5.0);
  EXPECT_LE(e.deg, 5.0);
}

// The exact pose error: no geometric flip forgiven (the colours tell a box's faces apart).
feat_test::PoseError strict_error(const sdk::Pose& est, const sdk::Pose& truth) {
  const Eigen::Isometry3d E = feat_test::iso(est), T = feat_test::iso(truth);
  return {1000.0 * (E.translation() - T.translation()).norm(),
          Eigen::AngleAxisd(E.linear().transpose() * T.linear()).angle() * 180.0 / M_PI};
}

// The scene as a filter hands it to its detector: voxelized at 7 mm with 18 mm normals
// (pipelines/tpsc.yaml).
sdk::PointCloud as_filter_input(const sdk::PointCloud& fused) {
  sdk::PointCloud v;
  tpsc::pre::voxel_grid(fused, 0.007f, v);
  tpsc::pre::NormalOptions no;
  no.radius = 0.018f;
  tpsc::pre::normals_grid(v, no);
  return v;
}

// tpsc.pose_detector.cascade (plugin tpsc_detection) over the primitive matcher and this plugin's
// features: an object in the air is not resting on the support, so only the second one finds it.
TEST(CascadeDetector, FindsTheJuiceInTheAirThroughItsSecondDetectorTheRightWayUp) {
  auto c =
      fw::create_component(registry(), "tpsc.pose_detector.cascade",
                           "{then: {type: tpsc.pose_detector.features, params: {leaf: 0.007}}}");
  auto d = std::dynamic_pointer_cast<sdk::PoseDetector>(c);
  ASSERT_TRUE(d);
  const auto k = feat_test::synthetic_case("juice", 0);
  d->set_model(k.model);
  const auto hyps = d->detect(as_filter_input(k.scene), nullptr, 3);
  ASSERT_FALSE(hyps.empty());
  EXPECT_EQ(hyps[0].cue, "fpfh");
  const auto e = strict_error(hyps[0].world_from_object, k.truth);
  EXPECT_LE(e.mm, 5.0);
  EXPECT_LE(e.deg, 3.0);  // not turned over: its faces' colours differ
  sdk::Report r;
  c->finish(r);
  bool second = false;
  for (const auto& [key, value] : r.entries())
    second |= key == "cascade_second_wins" && value == "1";
  EXPECT_TRUE(second);
}

TEST(CascadeDetector, AnswersFromTheFirstDetectorAloneWhenItsBestIsConvincing) {
  auto c = fw::create_component(registry(), "tpsc.pose_detector.cascade", "{}");
  auto d = std::dynamic_pointer_cast<sdk::PoseDetector>(c);
  ASSERT_TRUE(d);
  const auto k = feat_test::synthetic_case("soda_can", 110);  // standing on the table
  d->set_model(k.model);
  const auto hyps = d->detect(as_filter_input(k.scene), nullptr, 3);
  ASSERT_FALSE(hyps.empty());
  EXPECT_NE(hyps[0].cue, "fpfh");
  const auto e = feat_test::pose_error(hyps[0].world_from_object, k.truth, k.model);
  EXPECT_LE(e.mm, 5.0);
  sdk::Report r;
  c->finish(r);
  bool asked = true;
  for (const auto& [key, value] : r.entries())
    asked &= !(key == "cascade_second_calls" && value == "0");
  EXPECT_FALSE(asked) << "the second detector was asked";
}

TEST(CascadeDetector, BadParametersAreConfigurationErrors) {
  for (const char* yaml : {"{accept_inlier_share: 1.5}", "{first: tpsc.no_such_detector}",
                           "{then: tpsc.filter.particle}"})
    EXPECT_THROW(fw::create_component(registry(), "tpsc.pose_detector.cascade", yaml),
                 fw::ConfigError)
        << yaml;
}

// PCL's PPF voting was dropped (docs/detection.md): its keys are unknown keys like any other.
TEST(FeaturesPlugin, UnknownKeysSuchAsTheDroppedPpfMethodAreConfigurationErrors) {
  for (const char* yaml : {"{method: ppf}", "{ppf_scene_step: 5}", "{sift: true}"})
    EXPECT_THROW(fw::create_component(registry(), "tpsc.pose_detector.features", yaml),
                 fw::ConfigError)
        << yaml;
}

}  // namespace
