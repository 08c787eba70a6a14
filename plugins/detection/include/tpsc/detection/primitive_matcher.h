// The primitive-matching pose detector (docs/detection.md): the constraint solver's association
// turned around. The object rests on the support plane (its environment constraint says which
// model face lies on it), so only x, y and yaw remain; those are seeded per cluster of points
// above the support from scene primitives matched to model primitives (vertical planes to side
// faces, a horizontal plane at the top face's height to the top face, a cylinder of matching
// radius to a model cylinder) and a coarse yaw sweep, then verified, refined and ranked by the
// shared Verifier.
#pragma once

#include <array>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "tpsc/detection/verify.h"
#include "tpsc/sdk/pose_detector.h"
#include "tpsc/sdk/types.h"

namespace tpsc::detection {

struct MatcherOptions {
  std::array<double, 3> up{0.0, 0.0, 1.0};  // world up: the support's normal
  double inlier_radius = 0.01;              // verifier's match radius [m]
  double max_normal_angle_deg = 45;         // verifier's normal agreement
  int refine_iterations = 10;               // ICP iterations per refined candidate
  int refine_candidates = 24;               // at most this many seeds are refined
  double cluster_tolerance = 0.012;         // grid cell of the flood fill [m]
  double min_height = 0.006;                // points at least this above the support [m]
  double height_margin = 0.02;              // and at most the model's height + this [m]
  int min_cluster_points = 25;              // smaller clusters are noise
  int max_clusters = 12;                    // the largest clusters plausible for the model
  int yaw_steps = 16;                       // coarse yaw sweep per position
  double min_score = 0.4;                   // weaker hypotheses are dropped
  bool primitive_seeds = true;              // seed from in-cluster planes and cylinders
  double radius_tolerance = 0.25;           // a scene cylinder matches within this share
  double vertical_tolerance_deg = 15;       // a plane/axis is vertical/horizontal within this
};

struct MatcherStats {
  double ms_total = 0, ms_support = 0, ms_clusters = 0, ms_seeds = 0, ms_rank = 0;
  int clusters = 0, candidates = 0, primitive_candidates = 0;
  bool support_found = false;
};

class PrimitiveMatcher {
 public:
  explicit PrimitiveMatcher(MatcherOptions o = {});
  ~PrimitiveMatcher();
  // Throws std::invalid_argument for a model without a surface sample.
  void set_model(const sdk::ObjectModel& model);
  bool has_model() const;
  // Throws std::runtime_error before set_model().
  std::vector<sdk::PoseHypothesis> detect(const sdk::PointCloud& scene,
                                          const sdk::PrimitiveSet* primitives, int top_k);
  const MatcherStats& stats() const { return stats_; }
  const MatcherOptions& options() const { return options_; }
  // Notes about the model (fallbacks taken in set_model), for the host's log.
  const std::vector<std::string>& notes() const { return notes_; }

 private:
  struct Impl;
  MatcherOptions options_;
  std::unique_ptr<Impl> impl_;
  MatcherStats stats_;
  std::vector<std::string> notes_;
};

}  // namespace tpsc::detection
