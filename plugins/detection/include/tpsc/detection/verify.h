// Hypothesis verification shared by the pose detectors (docs/detection.md): how well a pose of the
// model explains the scene (the share of the model's visible surface points with a matching scene
// point, less the scene points seen through where the object would be), point-to-plane ICP
// refinement, and ranking with symmetry-aware duplicate removal.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "tpsc/sdk/pose_detector.h"
#include "tpsc/sdk/types.h"

namespace tpsc::detection {

struct VerifyOptions {
  double inlier_radius = 0.01;       // m: a model point matches a scene point this close
  double max_normal_angle_deg = 45;  // and whose normal agrees this well (when both have normals)
  int refine_iterations = 10;        // point-to-plane ICP iterations in refine()
  // Additions.
  int max_model_points = 600;        // the model's surface is thinned to this many points
  double min_visible_share = 0.25;   // score denominator: at least this share of the model points
  double free_space_weight = 0.5;    // per see-through violation, in matched points
  double color_weight = 0.2;         // score = (1-w) geometric + w colour-agreeing share
  double max_color_distance = 60;    // RGB Euclidean distance of an agreeing colour (0..441)
  int refine_candidates = 16;        // rank(): at most this many (or 3 top_k) are refined
  double duplicate_distance = 0.01;  // rank(): closer than this [m] ...
  double duplicate_angle_deg = 10;   // ... and this: a duplicate
  double refine_start_radius_factor = 2;  // ICP correspondences from this x inlier_radius down
  int coarse_model_points = 150;          // rank(): candidates are first scored on this many points
  int threads = 0;                        // rank(): OpenMP threads over the candidates (0: default)
};

// Symmetry-aware pose difference: translation [m] and rotation [rad]. With one symmetry axis a
// (object frame) the rotation error is the angle between R_a a and R_b a; with two or more, zero.
void pose_error(const sdk::Pose& a, const sdk::Pose& b, const std::vector<sdk::Vec3>& symmetry_axes,
                double* translation, double* rotation);

class Verifier {
 public:
  explicit Verifier(VerifyOptions o = {});
  ~Verifier();
  Verifier(const Verifier&);
  Verifier& operator=(const Verifier&);

  void set_model(const sdk::ObjectModel& model);  // uses model.surface (object frame, normals)
  void set_scene(const sdk::PointCloud& scene);   // builds the neighbour structure (voxel hash)

  // Share of the model's visible surface points (facing one of the scene's viewpoints; the origin
  // when none) that match; the visible point count in *visible.
  double inlier_share(const sdk::Pose& world_from_object, int* visible = nullptr) const;
  // The ranking score in [0, 1]: matched points, less free_space_weight per visible unmatched
  // model point behind which the scene shows a point (seen through the object), over
  // max(visible, min_visible_share * model points); blended with the colour-agreeing share.
  double score(const sdk::Pose& world_from_object) const;
  // Both at once (score and inlier share), for one pose.
  struct Evaluation {
    double score = 0.0;
    double inlier_share = 0.0;
    int visible = 0;
    int matched = 0;
    int violations = 0;
  };
  // `stride` > 1: every stride-th model point only (a coarse score).
  Evaluation evaluate(const sdk::Pose& world_from_object, int stride = 1) const;
  // Point-to-plane ICP of the visible model points onto the scene (correspondences within a
  // radius shrinking from refine_start_radius_factor x inlier_radius to inlier_radius).
  sdk::Pose refine(const sdk::Pose& world_from_object) const;
  // score + refine + sort + drop near-duplicates (symmetry-aware), keep top_k.
  std::vector<sdk::PoseHypothesis> rank(std::vector<sdk::PoseHypothesis> candidates,
                                        int top_k) const;

  const VerifyOptions& options() const { return options_; }
  const sdk::ObjectModel& model() const;
  bool has_model() const;
  std::size_t scene_points() const;

 private:
  struct Impl;
  VerifyOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tpsc::detection
