// The `tpsc.pose_detector.features` component (sdk::PoseDetector): features.h's candidates,
// scored, refined and ranked by the shared tpsc::detection::Verifier, weak ones dropped.
#pragma once

#include <memory>
#include <vector>

#include "tpsc/detection/verify.h"
#include "tpsc/features/features.h"
#include "tpsc/sdk/component.h"
#include "tpsc/sdk/pose_detector.h"

namespace tpsc::features {

// The component's parameter schema (plugin.cpp registers it; `tpsc inspect` shows it).
std::vector<sdk::ParamSpec> detector_params();

class FeatureDetector final : public sdk::PoseDetector {
 public:
  // Reads the parameters (absent keys keep their defaults) and Config::seed; std::invalid_argument
  // for bad values.
  void configure(const sdk::Config& config) override;
  void set_model(const sdk::ObjectModel& model) override;
  // std::runtime_error before set_model(); an empty scene gives no hypotheses.
  std::vector<sdk::PoseHypothesis> detect(const sdk::PointCloud& scene,
                                          const sdk::PrimitiveSet* primitives, int top_k) override;
  void finish(sdk::Report& report) override;

  const Options& options() const { return options_; }
  double min_score() const { return min_score_; }
  const Timing& last_timing() const;
  double last_verify_ms() const { return verify_ms_; }
  std::size_t last_candidates() const { return candidates_; }

 private:
  void ensure();
  Options options_;
  double min_score_ = 0.6;
  detection::VerifyOptions verify_options_;
  std::unique_ptr<Matcher> matcher_;
  std::unique_ptr<detection::Verifier> verifier_;
  bool model_set_ = false;
  double verify_ms_ = 0;
  std::size_t candidates_ = 0;
  // Run totals for finish().
  int calls_ = 0, found_ = 0;
  double total_ms_ = 0;
};

}  // namespace tpsc::features
