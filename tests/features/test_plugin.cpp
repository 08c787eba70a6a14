// tpsc.pose_detector.features through the real plugin .so and the host.
#include <gtest/gtest.h>

#include <memory>

#include "common.h"
#include "tpsc/framework/host.h"
#include "tpsc/sdk/pose_detector.h"

namespace {

namespace sdk = tpsc::sdk;
namespace fw = tpsc::fw;

const fw::PluginRegistry& registry() {
  static fw::PluginRegistry* reg = [] {
    auto* r = new fw::PluginRegistry;
    r->load_directories(fw::PluginRegistry::default_search_path({}));
    return r;
  }();
  return *reg;
}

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

// PCL's PPF voting was dropped (docs/detection.md): its keys are unknown keys like any other.
TEST(FeaturesPlugin, UnknownKeysSuchAsTheDroppedPpfMethodAreConfigurationErrors) {
  for (const char* yaml : {"{method: ppf}", "{ppf_scene_step: 5}", "{sift: true}"})
    EXPECT_THROW(fw::create_component(registry(), "tpsc.pose_detector.features", yaml),
                 fw::ConfigError)
        << yaml;
}

}  // namespace
