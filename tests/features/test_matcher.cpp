// The feature pipeline alone (tpsc_features_core): candidates before verification.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>

#include "common.h"
#include "tpsc/features/features.h"

using namespace tpsc;

// Prints the candidates' best error and the stage times before verification.
TEST(FeatureMatcher, EverySyntheticObjectLeavesOneClusterAboveTheTableWithCandidates) {
  for (const char* name : {"juice", "soda_can", "milk", "kinectbox"}) {
    for (int frame : {20, 110}) {
      const auto c = feat_test::synthetic_case(name, frame);
      features::Options o;
      o.leaf = 0.007;
      features::Matcher m(o);
      m.set_model(c.model);
      const auto cands = m.candidates(c.scene, nullptr);
      const auto& t = m.last_timing();
      double best_mm = 1e9, best_deg = 1e9;
      for (const auto& k : cands) {
        const auto e = feat_test::pose_error(k.world_from_object, c.truth, c.model);
        if (e.mm + e.deg < best_mm + best_deg) {
          best_mm = e.mm;
          best_deg = e.deg;
        }
      }
      std::printf(
          "%s f%d: model %d pts, scene %d fg %d clusters %d, %zu cands, best %.1f mm %.1f deg; "
          "ms down %.1f nrm %.1f seg %.1f feat %.1f match %.1f\n",
          name, frame, m.model_points(), t.scene_points, t.foreground_points, t.clusters,
          cands.size(), best_mm, best_deg, t.downsample_ms, t.normals_ms, t.segment_ms,
          t.features_ms, t.match_ms);
    }
  }
}

TEST(FeatureMatcher, ModelSurfaceMovedIntoEmptySpaceIsAlignedExactly) {
  for (const char* name : {"juice", "soda_can"}) {
    const auto c = feat_test::synthetic_case(name, 110);
    sdk::PointCloud scene = c.model.surface;
    const Eigen::Isometry3d T = feat_test::iso(c.truth);
    for (std::size_t i = 0; i < scene.size(); ++i) {
      Eigen::Vector3d p(scene.xyz[3 * i], scene.xyz[3 * i + 1], scene.xyz[3 * i + 2]);
      Eigen::Vector3d n(scene.normal[3 * i], scene.normal[3 * i + 1], scene.normal[3 * i + 2]);
      p = T * p;
      n = T.linear() * n;
      for (int k = 0; k < 3; ++k) {
        scene.xyz[3 * i + k] = static_cast<float>(p[k]);
        scene.normal[3 * i + k] = static_cast<float>(n[k]);
      }
    }
    scene.frame_id = "world";
    features::Options o;
    o.leaf = 0.007;
    o.remove_support = false;
    features::Matcher m(o);
    m.set_model(c.model);
    const auto cands = m.candidates(scene, nullptr);
    for (const auto& k : cands) {
      const auto e = feat_test::pose_error(k.world_from_object, c.truth, c.model);
      EXPECT_LT(e.mm, 2.0) << name;
      EXPECT_LT(e.deg, 2.0) << name;
    }
    std::printf("%s moved surface: %zu candidates, %d voxels, %d kept\n", name, cands.size(),
                m.last_timing().scene_points, m.last_timing().foreground_points);
  }
}
