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

TEST(FeatureDetector, FindsSyntheticObjectsWithinFiveMillimetresAndFiveDegrees) {
  int found = 0, total = 0;
  for (const char* name : {"juice", "soda_can", "milk", "kinectbox"}) {
    for (int frame : {20, 110}) {
      const auto c = feat_test::synthetic_case(name, frame);
      features::FeatureDetector d;
      d.configure(config());
      d.set_model(c.model);
      const auto t0 = std::chrono::steady_clock::now();
      const auto hyps = d.detect(c.scene, nullptr, 3);
      const double ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      ++total;
      feat_test::PoseError e;
      if (!hyps.empty()) e = feat_test::pose_error(hyps[0].world_from_object, c.truth, c.model);
      const bool ok = e.mm <= 5.0 && e.deg <= 5.0;
      found += ok;
      std::printf(
          "%-9s frame %3d: %zu hyps (%zu candidates), best %.1f mm %.1f deg score %.2f, %.0f ms "
          "(verify %.0f)\n",
          name, frame, hyps.size(), d.last_candidates(), e.mm, e.deg,
          hyps.empty() ? 0.0 : hyps[0].score, ms, d.last_verify_ms());
    }
  }
  EXPECT_GE(found, total - 1);
}
