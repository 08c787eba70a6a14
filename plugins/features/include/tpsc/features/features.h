// Local-feature global pose detection (docs/detection.md, "Local features"): candidate poses of a
// model in a whole scene from local surface descriptors, for objects without large primitives.
// The core of the `tpsc.pose_detector.features` component (plugin tpsc_features); the final
// scoring, refinement and ranking is the shared tpsc::detection::Verifier's, not this library's.
//
// Pipeline of one call: voxel grid (leaf) of the scene; normals (the scene's own when present,
// else PCA over normal_radius, oriented to the sensors); the support plane (the "support"
// primitive when given, else the dominant RANSAC plane) and what lies behind it removed;
// Euclidean clusters of the rest, those of a size the model could have kept; per cluster FPFH
// (pcl::FPFHEstimationOMP) matched to the model's by pcl::SampleConsensusPrerejective (cluster
// points sampled, model features as the target), `restarts` runs with seeds derived from `seed`.
// (PCL's PPF voting is not offered: pcl::PPFRegistration writes one past its accumulator row for
// pair angles near pi, and took ~20 s a call; docs/detection.md.)
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tpsc/sdk/types.h"

namespace tpsc::features {

struct Options {
  double leaf = 0.01;               // voxel size of scene and model [m]
  double normal_radius = 0.0;       // PCA radius for missing normals [m]; 0: 2 leaf
  double feature_radius = 0.0;      // FPFH radius [m]; 0: 5 leaf
  int max_iterations = 4000;        // SampleConsensusPrerejective, per run
  int correspondences = 3;          // nearest model features one is drawn from
  double similarity = 0.9;          // edge-length similarity of the sampled triangle (0..1)
  double inlier_fraction = 0.3;     // share of cluster points within max_correspondence
  double max_correspondence = 0;    // inlier distance [m]; 0: 1.5 leaf
  double distinct_share = 0.5;      // the most distinctive share of points sampled / matched
  int restarts = 3;                 // runs per cluster (seeds seed, seed + 1, ...)
  bool remove_support = true;       // drop the support plane and what lies behind it
  double support_distance = 0.0;    // plane band removed [m]; 0: 1.5 leaf
  double cluster_tolerance = 0.0;   // Euclidean cluster gap [m]; 0: 2 leaf
  double max_cluster_extent = 2.5;  // clusters wider than this x model diameter are skipped
  int max_clusters = 12;            // the largest ones
  int threads = 0;                  // OpenMP threads for normals and FPFH (0: all)
  std::uint64_t seed = 1;
};

// Throws std::invalid_argument naming the parameter.
void validate(const Options& o);

// A candidate before verification: the pose and what the matcher thought of it.
struct Candidate {
  sdk::Pose world_from_object;
  double inlier_fraction = 0.0;  // of the cluster's points
  double mse = 0.0;              // of the inliers [m^2]
  int cluster = -1;
  std::string cue;
};

struct Timing {
  double downsample_ms = 0, normals_ms = 0, segment_ms = 0, features_ms = 0, match_ms = 0;
  int scene_points = 0, foreground_points = 0, clusters = 0;
  double total() const { return downsample_ms + normals_ms + segment_ms + features_ms + match_ms; }
};

class Matcher {
 public:
  explicit Matcher(Options o);
  ~Matcher();
  Matcher(const Matcher&) = delete;
  Matcher& operator=(const Matcher&) = delete;

  const Options& options() const { return opt_; }
  // Downsamples the model's surface (normals: its own, else PCA oriented away from the centroid)
  // and computes its descriptors. std::invalid_argument for a model without surface points.
  void set_model(const sdk::ObjectModel& model);
  bool has_model() const;
  int model_points() const;
  double model_diameter() const;

  // Candidates in `scene` (world frame). Throws std::runtime_error before set_model(). `prepared`
  // receives the downsampled scene with normals (what the verifier should look at), if not null.
  std::vector<Candidate> candidates(const sdk::PointCloud& scene,
                                    const sdk::PrimitiveSet* primitives,
                                    sdk::PointCloud* prepared = nullptr);
  const Timing& last_timing() const { return timing_; }

 private:
  struct Impl;
  Options opt_;
  std::unique_ptr<Impl> impl_;
  Timing timing_;
};

}  // namespace tpsc::features
