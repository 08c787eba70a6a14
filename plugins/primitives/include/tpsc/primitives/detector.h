// Scene primitive detection (method.md §3): planes and cylinders by PCL sample consensus with
// normals (SACSegmentationFromNormals, SACMODEL_NORMAL_PLANE / SACMODEL_CYLINDER, iterative
// extraction), each with its inliers, RMS fitting error and bounded extent, limited to a region
// around the predicted object position; the support plane (the largest near-horizontal plane,
// named "support") is detected on the first frame and cached, refreshed every N frames.
// PCL stays inside the implementation: the interface is the SDK's PCL-free types.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tpsc/sdk/types.h"

namespace tpsc::primitives {

struct DetectorOptions {
  // Object primitives. method "fast": normal-aided RANSAC (one point + normal per plane
  // hypothesis, two per cylinder); "pcl": pcl::SACSegmentationFromNormals (SACMODEL_NORMAL_PLANE,
  // SACMODEL_CYLINDER). Both refine on the full region and share the acceptance rules.
  std::string method = "fast";
  bool planes = true;
  bool cylinders = true;
  double region_radius = 0.2;           // around the predicted position; 0 = the whole cloud [m]
  double distance_threshold = 0.005;    // inlier distance [m]
  double normal_distance_weight = 0.1;  // PCL's weight of the normal's angular distance
  double max_normal_angle = 0.35;       // inlier normals within this of the model's [rad] (20°)
  int max_iterations = 60;              // RANSAC iterations per attempt
  double probability = 0.99;            // RANSAC success probability (early termination)
  // Method "fast": stop a RANSAC run once the standard bound log(1-p)/log(1-w^s) for the best
  // inlier fraction w so far is reached (s = 1 for a plane, 2 for a cylinder; p = probability).
  bool early_stop = true;
  int refine_iterations = 1;    // least-squares refits of a plane (more: repeated while its inliers
                                // grow; 3 measured worse on the WoodBox: 1.45 vs 1.28 mm RMS x)
  int max_primitives = 6;       // per frame, excluding the support
  int min_inliers = 60;         // of the (full-resolution) region
  int max_points = 500;         // RANSAC runs on at most this many points of the region
  double sample_radius = 0.04;  // minimal samples drawn within this radius (0 = anywhere)
  double radius_min = 0.01, radius_max = 0.12;  // cylinder radius limits [m]
  double cylinder_preference = 1.5;  // a cylinder wins over the round's plane by this factor
  // The support plane.
  bool support = true;
  std::array<double, 3> up{0.0, 0.0, 1.0};  // world up; zero: the largest plane of any direction
  double support_max_tilt = 0.35;           // normal within this of `up` [rad] (20°)
  double support_distance_threshold = 0.008;
  int support_min_inliers = 1500;
  double support_min_half_extent = 0.1;  // smaller planes are object faces, not the support [m]
  double support_clearance = 0.01;       // the predicted centre lies at least this above it [m]
  int support_max_points = 1500;
  int support_iterations = 50;
  int support_refresh = 30;  // frames between refreshes (0: detect once)
  int support_retry = 5;     // frames between searches while none is cached
};

struct DetectorStats {
  double ms_total = 0.0;      // wall clock
  double cpu_ms_total = 0.0;  // CPU time of the calling thread
  double ms_support = 0.0;
  int region_points = 0;
  int sample_points = 0;
  int attempts = 0;    // RANSAC runs this frame
  int iterations = 0;  // RANSAC hypotheses scored this frame (method "fast")
  bool support_refreshed = false;
};

namespace detail {
struct Frame;  // what the detector's models read of one frame (detector.cpp)
}

class PrimitiveDetector {
 public:
  explicit PrimitiveDetector(DetectorOptions options = {});
  ~PrimitiveDetector();
  PrimitiveDetector(const PrimitiveDetector&) = delete;
  PrimitiveDetector& operator=(const PrimitiveDetector&) = delete;

  // Detects the primitives of `cloud` (normals needed for the normal-constrained models; without
  // normals only planes are fitted, by SACMODEL_PLANE). `centre`: predicted object position, or
  // null for the whole cloud. `frame`: frame number, drives the support refresh. The output's
  // inlier_indices index `cloud`. The cached support (if any) is always in the output, first.
  sdk::PrimitiveSet detect(const sdk::PointCloud& cloud, const std::array<double, 3>* centre,
                           int frame);

  // The tracked object's model (null: unknown). Only the primitive kinds it has are searched for
  // in the region, at most as many of each as it has (a box: no cylinder; a ball: neither planes
  // nor cylinders, only the support). The model is not kept, only its counts.
  void set_model(const sdk::ObjectModel* model);

  const std::optional<sdk::Primitive>& support() const { return support_; }
  void reset_support() { support_.reset(); }
  const DetectorStats& stats() const { return stats_; }
  const DetectorOptions& options() const { return options_; }
  // The region's radius from the next detect() on (the pipeline node's region follows the
  // model's sphere and the filter's search radius frame by frame).
  void set_region_radius(double radius) { options_.region_radius = radius; }

 private:
  struct Impl;
  // One step each: the cached support, the region searched, the object primitives in it.
  void refresh_support(const detail::Frame& f, const std::array<double, 3>* centre,
                       sdk::PrimitiveSet& out);
  void select_region(const detail::Frame& f, const std::array<double, 3>* centre);
  void extract(const detail::Frame& f, sdk::PrimitiveSet& out);
  int plane_cap() const;
  int cylinder_cap() const;

  DetectorOptions options_;
  std::unique_ptr<Impl> impl_;
  std::optional<sdk::Primitive> support_;
  int support_frame_ = -1;
  int support_attempt_ = -1;
  int model_planes_ = -1, model_cylinders_ = -1;  // -1: no model, no limit
  DetectorStats stats_;
};

// Least-squares plane through the given points of `xyz` (PCA), with its RMS distance.
// Returns false when fewer than 3 points or degenerate.
bool fit_plane(const std::vector<float>& xyz, const std::vector<std::uint32_t>& indices,
               std::array<double, 3>& normal, std::array<double, 3>& centroid, double& rms);

}  // namespace tpsc::primitives
