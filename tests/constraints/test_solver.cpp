// The exact constraint solver: Tables I and II of method.md §4, their combination, degenerate
// input, symmetries and the fitting-error noise.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "tpsc/constraints/solver.h"
#include "tpsc/sdk/geometry.h"

using namespace tpsc;
using namespace tpsc::constraints;
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

namespace {

constexpr double kTol = 1e-9;
const double kDeg = M_PI / 180.0;

struct P {
  Quaterniond q;
  Vector3d t;
  Matrix3d R() const { return q.toRotationMatrix(); }
};

P random_pose(std::mt19937& g) {
  std::normal_distribution<double> n(0.0, 1.0);
  Quaterniond q(n(g), n(g), n(g), n(g));
  q.normalize();
  return P{q, Vector3d(n(g), n(g), n(g)) * 0.3};
}

P project(const sdk::Subspace& s, const P& p) {
  double t[3] = {p.t.x(), p.t.y(), p.t.z()};
  double q[4] = {p.q.x(), p.q.y(), p.q.z(), p.q.w()};
  sdk::geom::project_pose(s, t, q);
  return P{Quaterniond(q[3], q[0], q[1], q[2]), Vector3d(t[0], t[1], t[2])};
}

double rot_angle(const Quaterniond& a, const Quaterniond& b) { return a.angularDistance(b); }

Matrix3d basis_t(const sdk::Subspace& s) {
  Matrix3d B;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) B(r, c) = s.basis_t[r][c];
  return B;
}
Matrix3d basis_r(const sdk::Subspace& s) {
  Matrix3d B;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) B(r, c) = s.basis_r[r][c];
  return B;
}

// Residual of one constraint at a pose: zero iff it holds exactly.
double residual(const Constraint& c, const P& p) {
  const Vector3d f = c.fixed_dir.normalized(), m = c.model_dir.normalized();
  const Vector3d x = p.R() * c.model_point + p.t;
  const double dir = (p.R() * m).cross(f).norm();
  switch (c.type) {
    case ConstraintType::PlaneDistance:
    case ConstraintType::PlaneCoincident: {
      const double d = c.type == ConstraintType::PlaneDistance ? c.distance : 0.0;
      return dir + std::fabs(f.dot(x) - f.dot(c.fixed_point) - d);
    }
    case ConstraintType::LineCoincident:
      return dir + (x - c.fixed_point).cross(f).norm();
    case ConstraintType::LineParallel:
      return dir;
    case ConstraintType::PointCoincident:
      return (x - c.fixed_point).norm();
    case ConstraintType::PointOnPlane:
      return std::fabs(f.dot(x) - f.dot(c.fixed_point) - c.distance);
  }
  return 1e9;
}

bool finite(const sdk::Subspace& s) {
  const double* begin = reinterpret_cast<const double*>(&s.row_n[0][0]);
  for (const double* v = begin; v != begin + sizeof(s.row_n) / sizeof(double); ++v)
    if (!std::isfinite(*v)) return false;
  for (int i = 0; i < sdk::Subspace::kMaxRows; ++i) {
    if (!std::isfinite(s.row_c[i])) return false;
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(s.row_m[i][k]) || !std::isfinite(s.pinv[k][i])) return false;
  }
  for (int k = 0; k < 4; ++k)
    if (!std::isfinite(s.fixed_q[k])) return false;
  return basis_t(s).allFinite() && basis_r(s).allFinite() && std::isfinite(s.sigma_t) &&
         std::isfinite(s.sigma_r);
}

Constraint plane(const Vector3d& p1, const Vector3d& n1, const Vector3d& m, const Vector3d& n2,
                 double d = 0.0, double rms = 0.001) {
  Constraint c;
  c.type = d != 0.0 ? ConstraintType::PlaneDistance : ConstraintType::PlaneCoincident;
  c.fixed_point = p1;
  c.fixed_dir = n1;
  c.model_point = m;
  c.model_dir = n2;
  c.distance = d;
  c.sigma_t = rms;
  c.sigma_r = rms / 0.05;
  c.label = "plane";
  return c;
}
Constraint line(ConstraintType type, const Vector3d& p1, const Vector3d& a1, const Vector3d& m,
                const Vector3d& a2, double rms = 0.001) {
  Constraint c;
  c.type = type;
  c.fixed_point = p1;
  c.fixed_dir = a1;
  c.model_point = m;
  c.model_dir = a2;
  c.sigma_t = rms;
  c.sigma_r = rms / 0.05;
  c.label = "line";
  return c;
}
Constraint point(const Vector3d& p1, const Vector3d& m, double rms = 0.001) {
  Constraint c;
  c.type = ConstraintType::PointCoincident;
  c.fixed_point = p1;
  c.model_point = m;
  c.sigma_t = rms;
  c.label = "point";
  return c;
}

sdk::Subspace solve1(const std::vector<Constraint>& cs, const P* prev = nullptr,
                     SolveInfo* info = nullptr, std::vector<sdk::Vec3> sym_r = {}) {
  sdk::Pose pose;
  if (prev) pose = to_pose(prev->q, prev->t);
  return solve(cs, prev ? &pose : nullptr, sym_r, {}, SolverOptions{}, info);
}

// Columns [first, first+count) of B span the same space as the columns of S (both orthonormal).
void expect_span(const Matrix3d& B, int first, int count, const std::vector<Vector3d>& S) {
  ASSERT_EQ(count, static_cast<int>(S.size()));
  for (const Vector3d& v : S) {
    const Vector3d vn = v.normalized();
    double in = 0;
    for (int i = first; i < first + count; ++i) in += std::pow(B.col(i).dot(vn), 2);
    EXPECT_NEAR(in, 1.0, 1e-9) << "direction " << vn.transpose() << " not in the span";
  }
}

// Checks the Table II properties of the projection of many random poses: the projected pose
// satisfies every constraint exactly, projecting again changes nothing, and the translation
// moves only along controlled directions (the minimal move onto the affine set).
// With `same_side_only`, the residuals are checked only for projections that keep every model
// direction on the side of its fixed direction (where redundant constraints agree).
void check_projection(const sdk::Subspace& s, const std::vector<Constraint>& cs, int n = 200,
                      bool same_side_only = false) {
  std::mt19937 g(7);
  const Matrix3d Bt = basis_t(s);
  for (int k = 0; k < n; ++k) {
    const P p0 = random_pose(g);
    const P p1 = project(s, p0);
    bool same_side = true;
    for (const Constraint& c : cs)
      if (c.type != ConstraintType::PointCoincident && c.type != ConstraintType::PointOnPlane &&
          (p1.R() * c.model_dir).dot(c.fixed_dir) < 0)
        same_side = false;
    if (!same_side_only || same_side) {
      for (const Constraint& c : cs) ASSERT_LT(residual(c, p1), 1e-8) << c.label;
    }
    const P p2 = project(s, p1);
    EXPECT_LT((p2.t - p1.t).norm(), kTol);
    EXPECT_LT(rot_angle(p2.q, p1.q), 1e-7);
    if (s.num_direction_pairs == 0) {
      EXPECT_LT(rot_angle(p0.q, p1.q), 1e-12);
    }
    // Minimal translation: the move, for the projected rotation, has no free component.
    P pr{p1.q, p0.t};
    const Vector3d delta = p1.t - pr.t;
    for (int i = 0; i < s.free_translation; ++i) EXPECT_NEAR(Bt.col(i).dot(delta), 0.0, 1e-9);
  }
}

}  // namespace

// ---- Table I: controlled and free directions per constraint type -------------------------------

TEST(TableI, PlaneDistanceControlsNormalTranslationAndTiltLeavesInPlaneTranslationAndSpinFree) {
  const Vector3d n1 = Vector3d(0.2, -0.3, 1.0).normalized();
  const auto s =
      solve1({plane(Vector3d(0.1, 0.2, 0.3), n1, Vector3d(0, 0, -0.05), Vector3d(0, 0, -1), 0.02)});
  EXPECT_EQ(s.free_translation, 2);
  EXPECT_EQ(s.free_rotation, 1);
  EXPECT_EQ(s.num_rows, 1);
  EXPECT_EQ(s.num_direction_pairs, 1);
  Vector3d a, b;
  orthonormal_complement(n1, a, b);
  expect_span(basis_t(s), 0, 2, {a, b});  // N_t = [n⊥1, n⊥2]
  expect_span(basis_t(s), 2, 1, {n1});    // S_t = [n1]
  expect_span(basis_r(s), 0, 1, {n1});    // N_R = [n1]
  expect_span(basis_r(s), 1, 2, {a, b});  // S_R = [n⊥1, n⊥2]
}

TEST(TableI, PlaneCoincidentIsDistanceWithZeroOffset) {
  const Vector3d n1(0, 0, 1), p1(0, 0, 0.7);
  const auto sc = solve1({plane(p1, n1, Vector3d::Zero(), -n1)});
  const auto sd = solve1({plane(p1, n1, Vector3d::Zero(), -n1, 1e-300)});
  EXPECT_EQ(sc.free_translation, 2);
  EXPECT_EQ(sc.free_rotation, 1);
  EXPECT_DOUBLE_EQ(sc.row_c[0], 0.7);
  EXPECT_NEAR(sd.row_c[0], sc.row_c[0], 1e-12);
}

TEST(TableI, LineCoincidentControlsBothPerpendicularsInTranslationAndRotation) {
  const Vector3d a1 = Vector3d(1, 1, 0).normalized();
  const auto s = solve1({line(ConstraintType::LineCoincident, Vector3d(0.3, 0, 0.1), a1,
                              Vector3d(0, 0, 0.02), Vector3d(0, 0, 1))});
  EXPECT_EQ(s.free_translation, 1);
  EXPECT_EQ(s.free_rotation, 1);
  EXPECT_EQ(s.num_rows, 2);
  Vector3d a, b;
  orthonormal_complement(a1, a, b);
  expect_span(basis_t(s), 0, 1, {a1});
  expect_span(basis_t(s), 1, 2, {a, b});
  expect_span(basis_r(s), 0, 1, {a1});
  expect_span(basis_r(s), 1, 2, {a, b});
}

TEST(TableI, PointCoincidentControlsAllTranslationAndNoRotation) {
  const auto s = solve1({point(Vector3d(0.1, 0.2, 0.3), Vector3d(0.05, 0, 0))});
  EXPECT_EQ(s.free_translation, 0);
  EXPECT_EQ(s.free_rotation, 3);
  EXPECT_EQ(s.num_rows, 3);
  EXPECT_EQ(s.num_direction_pairs, 0);
  EXPECT_GT(s.sigma_t, 0.0);
}

TEST(TableI, LineParallelControlsTiltOnlyAndLeavesTranslationFree) {
  const Vector3d a1(0, 1, 0);
  const auto s = solve1({line(ConstraintType::LineParallel, Vector3d(1, 2, 3), a1, Vector3d::Zero(),
                              Vector3d(1, 0, 0))});
  EXPECT_EQ(s.free_translation, 3);
  EXPECT_EQ(s.free_rotation, 1);
  EXPECT_EQ(s.num_rows, 0);
  expect_span(basis_r(s), 0, 1, {a1});
}

// ---- Table II: projection functions ------------------------------------------------------------

TEST(TableII, PlaneProjectionSatisfiesConstraintIsIdempotentAndMinimal) {
  const std::vector<Constraint> cs{plane(Vector3d(0.1, 0.2, 0.3), Vector3d(0.2, -0.3, 1.0),
                                         Vector3d(0.03, 0.01, -0.05), Vector3d(0, 0, -1), 0.02)};
  check_projection(solve1(cs), cs);
}

TEST(TableII, PlaneProjectionEqualsThePaperFormulaForAModelPlaneThroughTheOrigin) {
  // u' = u + ((p1 − u)·n1) n1 + d n1, for m = 0 and a rotation that already satisfies R n2 ∥ n1.
  const Vector3d n1 = Vector3d(0.1, 0.2, 1).normalized(), p1(0.2, -0.1, 0.4);
  const double d = 0.03;
  const auto s = solve1({plane(p1, n1, Vector3d::Zero(), Vector3d(0, 0, 1), d)});
  const Quaterniond q = Quaterniond::FromTwoVectors(Vector3d(0, 0, 1), n1);
  const Vector3d u(0.5, 0.6, -0.7);
  const P out = project(s, P{q, u});
  const Vector3d paper = u + (p1 - u).dot(n1) * n1 + d * n1;
  EXPECT_LT((out.t - paper).norm(), 1e-12);
  EXPECT_LT(rot_angle(out.q, q), 1e-7);
}

TEST(TableII, RotationProjectionIsTheSmallestTurnToTheNearerSign) {
  const Vector3d n1(0, 0, 1), n2(0, 0, -1);
  const auto s = solve1({plane(Vector3d::Zero(), n1, Vector3d::Zero(), n2)});
  std::mt19937 g(3);
  for (int k = 0; k < 100; ++k) {
    const P p0 = random_pose(g);
    const Vector3d a = p0.R() * n2;
    const double want = std::acos(std::min(1.0, std::fabs(a.dot(n1))));  // nearer of ±n1
    const P p1 = project(s, p0);
    EXPECT_NEAR(rot_angle(p0.q, p1.q), want, 1e-7);
  }
}

TEST(TableII, LineProjectionPutsTheModelLineOntoTheFixedLine) {
  const std::vector<Constraint> cs{line(ConstraintType::LineCoincident, Vector3d(0.3, 0, 0.1),
                                        Vector3d(1, 1, 0), Vector3d(0, 0.01, 0.02),
                                        Vector3d(0, 0, 1))};
  check_projection(solve1(cs), cs);
}

TEST(TableII, PointProjectionMovesTheModelPointOntoTheFixedPoint) {
  const std::vector<Constraint> cs{point(Vector3d(0.1, 0.2, 0.3), Vector3d(0.05, 0, 0))};
  const auto s = solve1(cs);
  check_projection(s, cs);
}

TEST(TableII, ParallelProjectionLeavesTranslationUnchanged) {
  const std::vector<Constraint> cs{line(ConstraintType::LineParallel, Vector3d(1, 2, 3),
                                        Vector3d(0, 1, 0), Vector3d::Zero(), Vector3d(1, 0, 0))};
  const auto s = solve1(cs);
  check_projection(s, cs);
  std::mt19937 g(5);
  const P p0 = random_pose(g);
  EXPECT_LT((project(s, p0).t - p0.t).norm(), 1e-15);
}

// ---- Combinations ------------------------------------------------------------------------------

// A box of half sizes (a, b, c): a face per axis, centre m, outward normal.
struct Face {
  Vector3d m, n;
};
const double A = 0.05, B = 0.03, C = 0.08;
Face face(int axis, int sign) {
  Vector3d n = Vector3d::Zero();
  n[axis] = sign;
  const double h[3] = {A, B, C};
  return Face{n * h[axis], n};
}

// The scene planes a box at pose `gt` shows for the given faces.
std::vector<Constraint> box_planes(const P& gt, std::vector<std::pair<int, int>> faces) {
  std::vector<Constraint> cs;
  for (auto [axis, sign] : faces) {
    const Face f = face(axis, sign);
    cs.push_back(plane(gt.R() * f.m + gt.t, gt.R() * f.n, f.m, f.n));
  }
  return cs;
}

TEST(Combination, OnePlaneLeavesTwoTranslationsAndOneRotationFree) {
  std::mt19937 g(11);
  const P gt = random_pose(g);
  const auto cs = box_planes(gt, {{2, -1}});
  const auto s = solve1(cs, &gt);
  EXPECT_EQ(s.free_translation, 2);
  EXPECT_EQ(s.free_rotation, 1);
  EXPECT_EQ(s.free_dof(), 3);
  check_projection(s, cs);
}

TEST(Combination, TwoNonParallelPlanesFixRotationAndLeaveOneTranslationFree) {
  std::mt19937 g(12);
  const P gt = random_pose(g);
  const auto cs = box_planes(gt, {{2, -1}, {0, 1}});
  SolveInfo info;
  const auto s = solve1(cs, &gt, &info);
  EXPECT_EQ(s.num_direction_pairs, 2);
  EXPECT_EQ(s.free_rotation, 0);
  EXPECT_EQ(s.free_translation, 1);
  // The free translation is along the planes' intersection line (the box's y axis).
  expect_span(basis_t(s), 0, 1, {gt.R() * Vector3d::UnitY()});
  const Quaterniond fq(s.fixed_q[3], s.fixed_q[0], s.fixed_q[1], s.fixed_q[2]);
  EXPECT_LT(rot_angle(fq, gt.q), 1e-9);
  EXPECT_LT(info.rotation_residual, 1e-9);
  check_projection(s, cs);
}

TEST(Combination, ThreeIndependentPlanesFixThePoseCompletely) {
  std::mt19937 g(13);
  const P gt = random_pose(g);
  const auto cs = box_planes(gt, {{2, -1}, {0, 1}, {1, -1}});
  const auto s = solve1(cs, &gt);
  EXPECT_EQ(s.free_dof(), 0);
  std::mt19937 g2(99);
  for (int k = 0; k < 20; ++k) {
    const P out = project(s, random_pose(g2));
    EXPECT_LT((out.t - gt.t).norm(), 1e-9);
    EXPECT_LT(rot_angle(out.q, gt.q), 1e-9);
  }
}

TEST(Combination, FixedRotationTakesTheSignNearestThePreviousEstimate) {
  // Fixed directions given with flipped signs: Kabsch must still return the pose near `prev`.
  std::mt19937 g(14);
  const P gt = random_pose(g);
  auto cs = box_planes(gt, {{2, -1}, {0, 1}});
  cs[0].fixed_dir = -cs[0].fixed_dir;
  cs[1].fixed_dir = -cs[1].fixed_dir;
  const Quaterniond near = gt.q * Quaterniond(Eigen::AngleAxisd(5 * kDeg, Vector3d::UnitX()));
  const P prev{near, gt.t};
  const auto s = solve1(cs, &prev);
  const Quaterniond fq(s.fixed_q[3], s.fixed_q[0], s.fixed_q[1], s.fixed_q[2]);
  EXPECT_LT(rot_angle(fq, gt.q), 1e-9);
}

TEST(Combination, PlanePlusVerticalCylinderFixesAllButTheSpinAboutTheAxis) {
  // A can standing on the table: bottom coincident with the table, mantle axis coincident with
  // the detected cylinder's axis.
  const Vector3d up(0, 0, 1);
  const std::vector<Constraint> cs{
      plane(Vector3d(0, 0, 0.7), up, Vector3d(0, 0, -0.06), -up),
      line(ConstraintType::LineCoincident, Vector3d(0.2, 0.1, 0.76), up, Vector3d::Zero(), up)};
  const auto s = solve1(cs);
  EXPECT_EQ(s.free_translation, 0);
  EXPECT_EQ(s.free_rotation, 1);
  EXPECT_EQ(s.num_direction_pairs, 1);
  check_projection(s, cs);
}

TEST(Combination, PlanePlusLyingCylinderFixesRotationAndLeavesTranslationAlongTheAxis) {
  const Vector3d up(0, 0, 1), axis(1, 0, 0);
  const double r = 0.033;
  // Object frame: cylinder axis along x through the origin, a flat "bottom" face at z = -r.
  const std::vector<Constraint> cs{plane(Vector3d(0, 0, 0.7), up, Vector3d(0, 0, -r), -up),
                                   line(ConstraintType::LineCoincident, Vector3d(0.2, 0.1, 0.7 + r),
                                        axis, Vector3d::Zero(), Vector3d(1, 0, 0))};
  const auto s = solve1(cs);
  EXPECT_EQ(s.num_direction_pairs, 2);
  EXPECT_EQ(s.free_rotation, 0);
  EXPECT_EQ(s.free_translation, 1);
  expect_span(basis_t(s), 0, 1, {axis});
  check_projection(s, cs);
}

// ---- Degenerate input --------------------------------------------------------------------------

TEST(Degenerate, ParallelPlanesActAsOneDirection) {
  // Top and bottom of a box against two parallel scene planes: one rotation pair, one row.
  std::mt19937 g(21);
  const P gt = random_pose(g);
  const auto cs = box_planes(gt, {{2, -1}, {2, 1}});
  SolveInfo info;
  const auto s = solve1(cs, &gt, &info);
  EXPECT_TRUE(finite(s));
  EXPECT_EQ(s.num_direction_pairs, 1);
  EXPECT_EQ(s.free_translation, 2);
  EXPECT_EQ(s.free_rotation, 1);
  EXPECT_EQ(info.duplicate_rows, 1);
  check_projection(s, cs, 200, true);
}

TEST(Degenerate, DuplicatePlanesAreDeduplicated) {
  std::mt19937 g(22);
  const P gt = random_pose(g);
  auto cs = box_planes(gt, {{0, 1}, {0, 1}, {0, 1}});
  cs[1].sigma_t = 0.0001;  // the best of them is kept
  SolveInfo info;
  const auto s = solve1(cs, &gt, &info);
  EXPECT_EQ(s.num_rows, 1);
  EXPECT_EQ(info.duplicate_rows, 2);
  EXPECT_EQ(s.free_dof(), 3);
  EXPECT_TRUE(finite(s));
}

TEST(Degenerate, NearlyParallelPlanesStayWellConditioned) {
  const Vector3d up(0, 0, 1), tilted = Vector3d(0, std::sin(1e-4), 1).normalized();
  const std::vector<Constraint> cs{plane(Vector3d(0, 0, 0.7), up, Vector3d(0, 0, -0.06), -up),
                                   plane(Vector3d(0, 0, 0.82), tilted, Vector3d(0, 0, 0.06), up)};
  const auto s = solve1(cs);
  EXPECT_TRUE(finite(s));
  EXPECT_EQ(s.num_rows, 1);
  for (int k = 0; k < 3; ++k) EXPECT_LT(std::fabs(s.pinv[k][0]), 1.0 + 1e-9);
}

TEST(Degenerate, NearZeroNormalIsDroppedAndTheOutputIsUnconstrained) {
  SolveInfo info;
  const auto s = solve1(
      {plane(Vector3d(0, 0, 0.7), Vector3d(0, 0, 1e-12), Vector3d::Zero(), Vector3d(0, 0, -1))},
      nullptr, &info);
  EXPECT_EQ(info.invalid, 1);
  EXPECT_TRUE(s.unconstrained());
  EXPECT_EQ(s.free_dof(), 6);
  EXPECT_TRUE(finite(s));
}

TEST(Degenerate, NaNInputIsDropped) {
  const double nan = std::nan("");
  SolveInfo info;
  const auto s =
      solve1({plane(Vector3d(nan, 0, 0), Vector3d(0, 0, 1), Vector3d::Zero(), Vector3d(0, 0, -1)),
              point(Vector3d(0, 0, 0), Vector3d(0, nan, 0))},
             nullptr, &info);
  EXPECT_EQ(info.invalid, 2);
  EXPECT_TRUE(s.unconstrained());
  EXPECT_TRUE(finite(s));
}

TEST(Degenerate, InconsistentDirectionPairIsDropped) {
  // Both fixed normals are vertical but the model normals are perpendicular: cannot both hold.
  const Vector3d up(0, 0, 1);
  SolveInfo info;
  const auto s =
      solve1({plane(Vector3d(0, 0, 0.7), up, Vector3d::Zero(), -up, 0.0, 0.001),
              plane(Vector3d(0, 0, 0.8), up, Vector3d::Zero(), Vector3d(1, 0, 0), 0.0, 0.002)},
             nullptr, &info);
  EXPECT_EQ(info.dropped_pairs, 1);
  EXPECT_EQ(s.num_direction_pairs, 1);
  EXPECT_EQ(s.num_rows, 1);
  EXPECT_TRUE(finite(s));
}

TEST(Degenerate, RandomAndDegenerateInputNeverProducesNaN) {
  std::mt19937 g(31);
  std::uniform_int_distribution<int> type(0, 5), count(0, 12);
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> tiny(-1e-7, 1e-7);
  for (int trial = 0; trial < 2000; ++trial) {
    std::vector<Constraint> cs;
    const int k = count(g);
    for (int i = 0; i < k; ++i) {
      Constraint c;
      c.type = static_cast<ConstraintType>(type(g));
      c.fixed_point = Vector3d(n(g), n(g), n(g));
      c.model_point = Vector3d(n(g), n(g), n(g)) * 0.1;
      // Mix exact duplicates, near-parallel, near-zero and random directions.
      const int mode = trial % 4;
      c.fixed_dir = mode == 0   ? Vector3d(0, 0, 1) + Vector3d(tiny(g), tiny(g), tiny(g))
                    : mode == 1 ? Vector3d(tiny(g), tiny(g), tiny(g))
                                : Vector3d(n(g), n(g), n(g));
      c.model_dir = mode == 3 ? Vector3d(0, 0, 1) : Vector3d(n(g), n(g), n(g));
      c.distance = n(g) * 0.01;
      c.sigma_t = std::fabs(n(g)) * 0.001;
      c.sigma_r = std::fabs(n(g)) * 0.01;
      cs.push_back(c);
    }
    const P prev = random_pose(g);
    const auto s = solve1(cs, &prev);
    ASSERT_TRUE(finite(s)) << "trial " << trial;
    ASSERT_LE(s.num_rows, sdk::Subspace::kMaxRows);
    const P out = project(s, random_pose(g));
    ASSERT_TRUE(out.t.allFinite() && out.q.coeffs().allFinite()) << "trial " << trial;
  }
}

// ---- Symmetry and noise ------------------------------------------------------------------------

TEST(Symmetry, SpinAboutTheSymmetryAxisOfAStandingCanIsNotFree) {
  const Vector3d up(0, 0, 1);
  const std::vector<Constraint> cs{plane(Vector3d(0, 0, 0.7), up, Vector3d(0, 0, -0.06), -up)};
  const P prev{Quaterniond::Identity(), Vector3d(0, 0, 0.76)};
  const auto s = solve1(cs, &prev, nullptr, {{0, 0, 1}});
  EXPECT_EQ(s.free_rotation, 0);
  EXPECT_EQ(s.free_translation, 2);
  expect_span(basis_r(s), 0, 3, {Vector3d::UnitX(), Vector3d::UnitY(), Vector3d::UnitZ()});
}

TEST(Symmetry, UnconstrainedCanLosesOnlyTheSpinAboutItsAxis) {
  const Quaterniond q(Eigen::AngleAxisd(0.7, Vector3d(1, 0, 0)));
  const P prev{q, Vector3d(0, 0, 0.8)};
  const auto s = solve1({}, &prev, nullptr, {{0, 0, 1}});
  EXPECT_EQ(s.free_rotation, 2);
  EXPECT_EQ(s.free_translation, 3);
  expect_span(basis_r(s), 2, 1, {q * Vector3d::UnitZ()});
  EXPECT_EQ(s.sigma_r, 0.0);  // controlled only by the symmetry: no noise needed there
}

TEST(Symmetry, SymmetryAxisAcrossTheFreeSpinChangesNothing) {
  const Vector3d up(0, 0, 1);
  const std::vector<Constraint> cs{plane(Vector3d(0, 0, 0.7), up, Vector3d(0, 0, -0.06), -up)};
  const P prev{Quaterniond::Identity(), Vector3d(0, 0, 0.76)};
  const auto s = solve1(cs, &prev, nullptr, {{1, 0, 0}});  // a can lying on its side
  EXPECT_EQ(s.free_rotation, 1);
}

TEST(Noise, ControlledSigmasComeFromTheFittingErrors) {
  const Vector3d up(0, 0, 1);
  std::vector<Constraint> cs{
      plane(Vector3d(0, 0, 0.7), up, Vector3d(0, 0, -0.06), -up, 0.0, 0.003)};
  cs[0].sigma_r = 0.02;
  const auto s = solve1(cs);
  EXPECT_NEAR(s.sigma_t, 0.003, 1e-12);
  EXPECT_NEAR(s.sigma_r, 0.02, 1e-12);
  // Floors apply to a perfect fit.
  cs[0].sigma_t = cs[0].sigma_r = 0.0;
  const auto s0 = solve1(cs);
  EXPECT_NEAR(s0.sigma_t, SolverOptions{}.sigma_t_min, 1e-12);
  EXPECT_NEAR(s0.sigma_r, SolverOptions{}.sigma_r_min, 1e-12);
}

TEST(Noise, SubspaceNoiseMovesFreeDirectionsByDefaultAndControlledBySigma) {
  const Vector3d up(0, 0, 1);
  const auto s = solve1({plane(Vector3d(0, 0, 0.7), up, Vector3d(0, 0, -0.06), -up, 0.0, 0.002)});
  const double xi_t[3] = {1, 1, 1}, xi_r[3] = {1, 1, 1};
  double dt[3], dr[3];
  sdk::geom::subspace_noise(s, 0.01, 0.05, xi_t, xi_r, dt, dr);
  // Along the table normal only σ_t; the spin about it gets w_def.
  EXPECT_NEAR(std::fabs(dt[2]), 0.002, 1e-12);
  EXPECT_NEAR(std::fabs(dr[2]), 0.05, 1e-12);
}

TEST(Solver, SolvesInTensOfMicroseconds) {
  std::mt19937 g(41);
  const P gt = random_pose(g);
  const auto cs = box_planes(gt, {{2, -1}, {0, 1}, {1, -1}});
  const int n = 2000;
  const sdk::Subspace first = solve1(cs, &gt);
  const auto t0 = std::chrono::steady_clock::now();
  int free_dof = 0, differ = 0;
  for (int i = 0; i < n; ++i) {
    const sdk::Subspace s = solve1(cs, &gt);
    free_dof += s.free_dof();
    differ += s.sigma_t != first.sigma_t || s.fixed_q[3] != first.fixed_q[3];
  }
  const double us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / n;
  // What was timed is the whole solve: every one fixes the pose, and the same way.
  EXPECT_EQ(free_dof, 0);
  EXPECT_EQ(differ, 0);
  std::printf("solve, 3 planes: %.2f us\n", us);
  EXPECT_LT(us, 100.0);
}
