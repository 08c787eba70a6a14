// Constraint detection (method.md §4, "Association"): the model's primitives, moved by the
// previous estimate, are matched to the scene's primitives by direction, offset and overlap of
// extents; the model's declared environment constraints (bottom coincident support) become
// active only while the same test holds for them.
#pragma once

#include <string>
#include <vector>

#include "tpsc/constraints/solver.h"
#include "tpsc/sdk/types.h"

namespace tpsc::constraints {

struct AssociationOptions {
  double max_angle = 0.2618;       // 15°: direction agreement (normals, axes)
  double max_distance = 0.015;     // offset along the constrained direction [m]
  double extent_margin = 0.01;     // slack of the overlap test [m]
  double radius_tolerance = 0.01;  // cylinders, spheres: |r_scene − r_model| [m]
  bool match_planes = true;        // object faces ↔ scene planes
  bool match_cylinders = true;     // object cylinders ↔ scene cylinders (axes as lines)
  bool match_spheres = true;       // object spheres ↔ scene spheres (centre on centre)
  bool environment = true;         // the model's declared environment constraints
  double min_extent = 0.01;        // lever arm floor for σ_R = fit_rms / extent [m]
};

// One association decision, for logs and tests.
struct Match {
  int model_index = -1;  // into ObjectModel::primitives
  int scene_index = -1;  // into PrimitiveSet::items
  bool environment = false;
  double angle = 0.0;   // radians
  double offset = 0.0;  // metres
};

// Returns the active constraints (label "<model> <type> <scene>"), fixed primitives from
// `scene` (world frame), constrained ones from `model` (object frame).
std::vector<Constraint> associate(const sdk::ObjectModel& model, const sdk::PrimitiveSet& scene,
                                  const sdk::Pose& world_from_object,
                                  const AssociationOptions& options = {},
                                  std::vector<Match>* matches = nullptr);

// The overlap test of two bounded planar faces lying (nearly) in one plane: separating axis test
// on their in-plane rectangles (half size 0 = unbounded), with `margin` of slack.
bool faces_overlap(const Eigen::Vector3d& c1, const Eigen::Vector3d& u1, const Eigen::Vector3d& v1,
                   double hu1, double hv1, const Eigen::Vector3d& c2, const Eigen::Vector3d& u2,
                   const Eigen::Vector3d& v2, double hu2, double hv2, double margin);

}  // namespace tpsc::constraints
