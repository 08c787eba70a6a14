// The likelihood and preprocessing components through the real plugin .so files and the host.
#include <gtest/gtest.h>

#include <memory>

#include "tpsc/framework/host.h"
#include "tpsc/sdk/component.h"
#include "tpsc/testing/box_scene.h"
#include "tpsc/testing/plugins.h"

namespace {

namespace sdk = tpsc::sdk;
namespace fw = tpsc::fw;

using tpsc::test_plugins::registry;

TEST(LikelihoodPlugin, DeclaresThreeLikelihoodComponents) {
  for (const char* t :
       {"tpsc.likelihood.point", "tpsc.likelihood.color", "tpsc.likelihood.fused"}) {
    const sdk::ComponentInfo* info = registry().find(t);
    ASSERT_NE(info, nullptr) << t;
    EXPECT_EQ(info->kind, sdk::ComponentKind::Likelihood);
  }
  for (const char* t :
       {"tpsc.preprocessor.fuse", "tpsc.preprocessor.crop", "tpsc.preprocessor.voxel_grid",
        "tpsc.preprocessor.normals", "tpsc.preprocessor.mls"})
    ASSERT_NE(registry().find(t), nullptr) << t;
}

TEST(LikelihoodPlugin, FusedModelFromThePluginHonoursAlphaAndSetColorWeight) {
  auto c = fw::create_component(registry(), "tpsc.likelihood.fused",
                                "{alpha_c: 0.4, structure: hash, threads: 2}");
  auto L = std::dynamic_pointer_cast<sdk::LikelihoodModel>(c);
  ASSERT_TRUE(L);
  EXPECT_DOUBLE_EQ(L->color_weight(), 0.4);
  L->set_color_weight(0.7);
  EXPECT_DOUBLE_EQ(L->color_weight(), 0.7);
  const auto model = tpsc::test_scene::box_model({0.2, 0.1, 0.07}, 0.01);
  L->set_model(model);
  sdk::PointCloud scene = model.surface;
  scene.viewpoints = {{0.f, 0.f, 1.f}};
  L->prepare(scene);
  sdk::ParticleSet ps;
  ps.resize(2);
  ps.q = {0, 0, 0, 1, 0, 0, 0, 1};
  ps.t = {0, 0, 0, 0.5f, 0, 0};
  sdk::LikelihoodModel::Result r;
  L->evaluate(ps, r);
  ASSERT_EQ(r.distance.size(), 2u);
  EXPECT_NEAR(r.distance[0], 0.0f, 1e-5);
  EXPECT_FLOAT_EQ(r.distance[1], 1.0f);
  EXPECT_GT(r.log_likelihood[0], r.log_likelihood[1]);
  auto p = std::dynamic_pointer_cast<sdk::LikelihoodModel>(
      fw::create_component(registry(), "tpsc.likelihood.point", "{}"));
  ASSERT_TRUE(p);
  p->set_color_weight(0.5);
  EXPECT_DOUBLE_EQ(p->color_weight(), 0.0);
}

TEST(LikelihoodPlugin, UnknownStructureIsAConfigurationError) {
  EXPECT_THROW(fw::create_component(registry(), "tpsc.likelihood.point", "{structure: octree}"),
               fw::ConfigError);
}

}  // namespace
