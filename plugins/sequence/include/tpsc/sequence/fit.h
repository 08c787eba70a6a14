// Primitive decomposition of an object's points (the paper's Fig. 2): planes and cylinders fitted
// with PCL sample consensus, one after the other on the points not yet explained. The logic of
// `tpsc model fit`, and of the real-data fitting tests.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "tpsc/sdk/types.h"

namespace tpsc::seq {

// Normals by PCA over the k nearest neighbours. Oriented towards `viewpoint` when given, else
// outward from the cloud's centroid (a closed model scan). Overwrites cloud.normal.
void compute_normals(sdk::PointCloud& cloud, int k = 20,
                     const std::optional<std::array<float, 3>>& viewpoint = std::nullopt);

struct FitOptions {
  bool planes = true;
  bool cylinders = true;
  double distance = 0.006;      // inlier threshold [m]
  double normal_weight = 0.03;  // weight of the normals' angle in the SAC distance
  double min_radius = 0.01;     // cylinder radius limits [m]
  double max_radius = 0.15;
  int min_inliers = 0;  // 0: max(40, 4 % of the points)
  int max_primitives = 8;
  int max_iterations = 500;
  double leaf = 0.003;  // voxel downsampling before fitting [m]; 0: none
  // Normals are oriented towards this point (a scan's sensor); else outward from the centroid.
  std::optional<std::array<float, 3>> viewpoint;
  // A cylinder is taken only if it explains this many times more points than the best plane.
  double cylinder_preference = 1.2;
};

struct FitResult {
  std::vector<sdk::Primitive> primitives;  // named plane0.., cylinder0.., in the cloud's frame
  sdk::PointCloud cloud;                   // the (downsampled) points fitted, with normals
  std::vector<int> assignment;             // per point of `cloud`: primitive index or -1
};

// Returns false with `error` when the cloud has too few points.
bool fit_primitives(const sdk::PointCloud& in, const FitOptions& options, FitResult& out,
                    std::string& error);

}  // namespace tpsc::seq
