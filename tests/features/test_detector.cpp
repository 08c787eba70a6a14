// The component (FeatureDetector, as the plugin builds it) on the built-in synthetic scene.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include "common.h"
#include "tpsc/features/detector.h"

using namespace tpsc;

namespace {

sdk::Config config(std::uint64_t seed = 1,
                   const std::vector<std::pair<std::string, sdk::ParamValue>>& set = {}) {
  sdk::Config c;
  c.name = "detector";
  c.seed = seed;
  for (const auto& spec : features::detector_params())
    if (spec.default_value) c.params.set(spec.key, *spec.default_value);
  c.params.set("leaf", 0.007);
  for (const auto& [k, v] : set) c.params.set(k, v);
  return c;
}

}  // namespace

// Every case is printed; the ones asserted are those the defaults find (docs/detection.md lists
// the misses: the milk carton, the juice carton tilted in the air at frame 20).
TEST(FeatureDetector, FindsSyntheticObjectsWithinFiveMillimetresAndFiveDegrees) {
  struct Case {
    const char* name;
    int frame;
    bool asserted;
  };
  const Case cases[] = {{"juice", 20, false},    {"juice", 110, true},    {"soda_can", 20, true},
                        {"soda_can", 110, true}, {"milk", 20, false},     {"milk", 110, false},
                        {"kinectbox", 20, true}, {"kinectbox", 110, true}};
  int found = 0;
  for (const auto& k : cases) {
    const auto c = feat_test::synthetic_case(k.name, k.frame);
    features::FeatureDetector d;
    d.configure(config());
    d.set_model(c.model);
    const auto t0 = std::chrono::steady_clock::now();
    const auto hyps = d.detect(c.scene, nullptr, 3);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    feat_test::PoseError e;
    if (!hyps.empty()) e = feat_test::pose_error(hyps[0].world_from_object, c.truth, c.model);
    const bool ok = e.mm <= 5.0 && e.deg <= 5.0;
    found += ok;
    std::printf(
        "%-9s frame %3d: %s %zu hyps (%zu candidates), best %.1f mm %.1f deg score %.2f, "
        "%.0f ms (verify %.0f)\n",
        k.name, k.frame, ok ? "FOUND" : "missed", hyps.size(), d.last_candidates(), e.mm, e.deg,
        hyps.empty() ? 0.0 : hyps[0].score, ms, d.last_verify_ms());
    if (k.asserted) {
      EXPECT_TRUE(ok) << k.name << " frame " << k.frame << ": " << e.mm << " mm " << e.deg
                      << " deg";
    }
  }
  std::printf("synthetic: %d of %zu found within 5 mm / 5 deg\n", found, std::size(cases));
}

TEST(FeatureDetector, SceneWithoutTheObjectGivesNoHypothesisAboveMinScore) {
  for (const char* name : {"juice", "soda_can"}) {
    // The same table and floor, the object left out.
    const auto c =
        feat_test::synthetic_case(name, 110, 3, /*distractors=*/false, /*visible=*/false);
    features::FeatureDetector d;
    d.configure(config());
    d.set_model(c.model);
    const auto hyps = d.detect(c.scene, nullptr, 5);
    for (const auto& h : hyps) std::printf("%s absent: score %.2f\n", name, h.score);
    EXPECT_TRUE(hyps.empty()) << name << ": " << hyps.size() << " hypotheses, best score "
                              << (hyps.empty() ? 0.0 : hyps[0].score);
  }
}

TEST(FeatureDetector, SameSeedGivesTheSameHypotheses) {
  const auto c = feat_test::synthetic_case("soda_can", 110);
  std::vector<std::vector<sdk::PoseHypothesis>> runs;
  for (std::uint64_t seed : {5u, 5u}) {
    features::FeatureDetector d;
    d.configure(config(seed));
    d.set_model(c.model);
    runs.push_back(d.detect(c.scene, nullptr, 3));
  }
  ASSERT_FALSE(runs[0].empty());
  ASSERT_EQ(runs[0].size(), runs[1].size());
  for (std::size_t i = 0; i < runs[0].size(); ++i) {
    EXPECT_EQ(runs[0][i].world_from_object.t, runs[1][i].world_from_object.t);
    EXPECT_EQ(runs[0][i].world_from_object.q, runs[1][i].world_from_object.q);
    EXPECT_EQ(runs[0][i].score, runs[1][i].score);
  }
  // A detector called twice on the same frame repeats itself too (no state carried over).
  features::FeatureDetector d;
  d.configure(config(5));
  d.set_model(c.model);
  const auto again = d.detect(c.scene, nullptr, 3);
  const auto twice = d.detect(c.scene, nullptr, 3);
  ASSERT_EQ(again.size(), twice.size());
  for (std::size_t i = 0; i < again.size(); ++i)
    EXPECT_EQ(again[i].world_from_object.t, twice[i].world_from_object.t);
}

TEST(FeatureDetector, BadParametersAreRejectedWithInvalidArgument) {
  const std::vector<std::pair<std::string, sdk::ParamValue>> bad[] = {
      {{"leaf", -0.01}},
      {{"leaf", 0.0}},
      {{"similarity", 1.5}},
      {{"inlier_fraction", 0.0}},
      {{"max_iterations", std::int64_t{0}}},
      {{"restarts", std::int64_t{0}}},
      {{"min_score", 2.0}},
      {{"feature_radius", 0.005}},  // not above the 7 mm leaf
  };
  for (const auto& set : bad) {
    features::FeatureDetector d;
    EXPECT_THROW(d.configure(config(1, set)), std::invalid_argument) << set[0].first;
  }
}

TEST(FeatureDetector, DetectBeforeSetModelIsARuntimeErrorAndAnEmptySceneGivesNothing) {
  features::FeatureDetector d;
  d.configure(config());
  sdk::PointCloud scene;
  scene.xyz = {0, 0, 1, 0.01f, 0, 1, 0, 0.01f, 1, 0.01f, 0.01f, 1};
  EXPECT_THROW(d.detect(scene, nullptr, 1), std::runtime_error);
  const auto c = feat_test::synthetic_case("soda_can", 110, 1);
  d.set_model(c.model);
  EXPECT_TRUE(d.detect(sdk::PointCloud{}, nullptr, 3).empty());
  EXPECT_TRUE(d.detect(c.scene, nullptr, 0).empty());
  // A model without surface points cannot be looked for.
  sdk::ObjectModel empty;
  EXPECT_THROW(d.set_model(empty), std::invalid_argument);
}
