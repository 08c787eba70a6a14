// The exact constraint solver (method.md §4, Tables I and II, "beyond"): a list of active
// constraints between fixed primitives (world frame) and constrained primitives of the object
// (object frame) becomes one sdk::Subspace — translation rows n·(R m + u) = c with their
// pseudo-inverse, a rotation projection (free, one direction pair, or fixed by Kabsch), and the
// free/controlled noise bases with the fitting-error noise σ_t, σ_R. Runs once per frame.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "tpsc/sdk/types.h"

namespace tpsc::constraints {

enum class ConstraintType {
  PlaneDistance,    // plane (p1, n1) – plane (m, n2): R n2 ∥ n1, n1·(R m + u) = n1·p1 + d
  PlaneCoincident,  // as PlaneDistance with d = 0
  LineCoincident,   // line (p1, a1) – line (m, a2): R a2 ∥ a1, R m + u on the fixed line
  LineParallel,     // line – line: R a2 ∥ a1, translation free
  PointCoincident,  // point p1 – point m: R m + u = p1, rotation free
  PointOnPlane,     // point m on plane (p1, n1) at distance d (a sphere resting on a plane)
};

const char* to_string(ConstraintType t);

// One constraint. Directions need not be unit (they are normalized; a near-zero one makes the
// constraint invalid, and it is dropped). σ's are the fixed primitive's fitting errors.
struct Constraint {
  ConstraintType type = ConstraintType::PlaneCoincident;
  Eigen::Vector3d fixed_point = Eigen::Vector3d::Zero();  // p1, world
  Eigen::Vector3d fixed_dir = Eigen::Vector3d::UnitZ();   // n1 or a1, world
  Eigen::Vector3d model_point = Eigen::Vector3d::Zero();  // m, object frame
  Eigen::Vector3d model_dir = Eigen::Vector3d::UnitZ();   // n2 or a2, object frame
  double distance = 0.0;  // PlaneDistance / PointOnPlane: signed offset along n1
  double sigma_t = 0.0;   // metres
  double sigma_r = 0.0;   // radians
  std::string label;      // e.g. "bottom coincident support"
};

struct SolverOptions {
  double rank_tolerance = 1e-3;       // singular values of A below this (rows are unit) are zero
  double parallel_angle = 0.0873;     // 5°: rows / direction pairs closer than this are duplicates
  double max_pair_residual = 0.1745;  // 10°: a direction pair that Kabsch cannot meet is dropped
  double symmetry_angle = 0.0873;     // a free direction within this of a symmetry axis is removed
  double sigma_t_min = 0.0005;        // floor of σ_t when something is controlled [m]
  double sigma_r_min = 0.0035;        // floor of σ_R when something is controlled [rad] (0.2°)
  double sigma_scale = 1.0;           // multiplies σ_t and σ_R
};

// What the solver did, for logs, tests and metrics.
struct SolveInfo {
  int input = 0;                    // constraints given
  int invalid = 0;                  // dropped: non-finite or near-zero direction
  int dropped_pairs = 0;            // direction pairs inconsistent with the others
  int duplicate_rows = 0;           // translation rows dropped as near-parallel to a better one
  int rank_t = 0;                   // rank of A
  double rotation_residual = 0.0;   // RMS angle of the pairs after the rotation solve [rad]
  std::vector<std::string> active;  // labels of the constraints that contributed
};

// Solves the combination. `previous` (world_from_object) chooses the sign of each direction pair
// for the fixed rotation and places the symmetry axes; identity when null. `symmetry_rotation_axes`
// and `symmetry_translation_axes` are object-frame directions (ObjectModel's): a free direction
// that is one of them is moved to the controlled block, so that no particles are spent on it.
// The output never holds NaN.
sdk::Subspace solve(const std::vector<Constraint>& constraints, const sdk::Pose* previous,
                    const std::vector<sdk::Vec3>& symmetry_rotation_axes,
                    const std::vector<sdk::Vec3>& symmetry_translation_axes,
                    const SolverOptions& options = {}, SolveInfo* info = nullptr);

// Small helpers shared with the association and the tests.
Eigen::Quaterniond to_eigen(const sdk::Pose& p, Eigen::Vector3d* t = nullptr);
sdk::Pose to_pose(const Eigen::Quaterniond& q, const Eigen::Vector3d& t);
// Two unit vectors spanning the plane orthogonal to unit n (deterministic).
void orthonormal_complement(const Eigen::Vector3d& n, Eigen::Vector3d& a, Eigen::Vector3d& b);

}  // namespace tpsc::constraints
