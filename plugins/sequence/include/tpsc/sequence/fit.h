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

namespace tpsc::seq {

// The rotational symmetry of a fitted object, when it has one: the axis of its largest cylinder,
// when that cylinder, the cylinders parallel to it and the planes normal to it (its caps) hold at
// least half of all primitives' inliers (a can's mantle; a flat tin's lid and rim). The model
// library's own analysis (docs/models.md) needs every primitive exactly coaxial, which fitted
// primitives never are (a rim fitted as a second cylinder, a top face as a rectangle). Returns
// false when the object is not cylinder-dominated.
bool fitted_symmetry_axis(const FitResult& fit, sdk::Vec3& axis, sdk::Vec3& point);

// Writes a model file in the format of docs/models.md: the fitted primitives (`primitives:` list,
// each with the mean colour of its inliers) and the surface sample `surface` (saved as a PCD next
// to the YAML, `<stem>.surface.pcd`, referenced as surface.file). The object frame is the frame of
// the cloud. A commented `environment:` block shows where to declare constraints by hand. A
// cylinder-dominated object (fitted_symmetry_axis) gets `symmetry: [axis]`, so that rotation about
// its own axis is reported apart, not counted as tracking error.
bool write_model_yaml(const std::string& path, const std::string& name, const std::string& source,
                      const FitResult& fit, const sdk::PointCloud& surface, std::string& error,
                      const std::vector<sdk::EnvironmentConstraint>& environment = {});

// A cloud or a mesh by extension: .pcd (cloud), .obj/.stl (mesh), .ply (a mesh when it has faces).
// Meshes are sampled by tpsc::model::sample_mesh (plugins/model, the one implementation).
bool load_cloud_or_mesh(const std::string& path, double mesh_spacing, sdk::PointCloud& out,
                        std::string& error);

// Voxel-grid downsampling (averages position, colour and normal; normals renormalized).
sdk::PointCloud downsample(const sdk::PointCloud& in, double leaf);

}  // namespace tpsc::seq
