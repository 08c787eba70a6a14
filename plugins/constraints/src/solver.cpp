#include "tpsc/constraints/solver.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numeric>

namespace tpsc::constraints {

const char* to_string(ConstraintType t) {
  switch (t) {
    case ConstraintType::PlaneDistance:
      return "distance";
    case ConstraintType::PlaneCoincident:
      return "coincident";
    case ConstraintType::LineCoincident:
      return "line-coincident";
    case ConstraintType::LineParallel:
      return "parallel";
    case ConstraintType::PointCoincident:
      return "point-coincident";
    case ConstraintType::PointOnPlane:
      return "point-on-plane";
  }
  return "?";
}

Eigen::Quaterniond to_eigen(const sdk::Pose& p, Eigen::Vector3d* t) {
  if (t) *t = Eigen::Vector3d(p.t[0], p.t[1], p.t[2]);
  Eigen::Quaterniond q(p.q[3], p.q[0], p.q[1], p.q[2]);
  const double n = q.norm();
  if (!(n > 1e-12) || !std::isfinite(n)) return Eigen::Quaterniond::Identity();
  q.coeffs() /= n;
  return q;
}

sdk::Pose to_pose(const Eigen::Quaterniond& q, const Eigen::Vector3d& t) {
  sdk::Pose p;
  p.t = {t.x(), t.y(), t.z()};
  p.q = {q.x(), q.y(), q.z(), q.w()};
  return p;
}

void orthonormal_complement(const Eigen::Vector3d& n, Eigen::Vector3d& a, Eigen::Vector3d& b) {
  // The coordinate axis least aligned with n seeds a; b = n × a.
  Eigen::Vector3d seed = Eigen::Vector3d::UnitX();
  if (std::fabs(n.y()) < std::fabs(n.x()) && std::fabs(n.y()) <= std::fabs(n.z()))
    seed = Eigen::Vector3d::UnitY();
  else if (std::fabs(n.z()) < std::fabs(n.x()) && std::fabs(n.z()) < std::fabs(n.y()))
    seed = Eigen::Vector3d::UnitZ();
  a = (seed - n.dot(seed) * n).normalized();
  b = n.cross(a);
}

namespace {

struct Pair {
  Eigen::Vector3d f, m;
  double sigma = 0.0;
  int c = -1;  // constraint index
};

struct Row {
  Eigen::Vector3d n, m;
  double c = 0.0;
  double sigma = 0.0;
  int k = -1;
};

bool finite(const Eigen::Vector3d& v) { return v.allFinite(); }

bool has_pair(ConstraintType t) {
  return t == ConstraintType::PlaneDistance || t == ConstraintType::PlaneCoincident ||
         t == ConstraintType::LineCoincident || t == ConstraintType::LineParallel;
}
bool needs_model_dir(ConstraintType t) { return has_pair(t); }
bool needs_fixed_dir(ConstraintType t) { return t != ConstraintType::PointCoincident; }

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// Kabsch/Horn: the rotation R minimizing Σ |s_i f_i − R m_i|² (unit vectors, equal weights).
Eigen::Matrix3d kabsch(const std::vector<Pair>& pairs, const std::vector<double>& sign) {
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < pairs.size(); ++i)
    H += pairs[i].m * (sign[i] * pairs[i].f).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d U = svd.matrixU(), V = svd.matrixV();
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((V * U.transpose()).determinant() < 0) D(2, 2) = -1.0;
  return V * D * U.transpose();
}

// Completes orthonormal columns `first` to a basis of R³, keeping their order; extra seeds are
// tried in order (then the coordinate axes).
Eigen::Matrix3d complete_basis(const std::vector<Eigen::Vector3d>& first,
                               const std::vector<Eigen::Vector3d>& seeds) {
  std::vector<Eigen::Vector3d> cols;
  auto add = [&](Eigen::Vector3d v) {
    if (cols.size() >= 3 || !finite(v)) return;
    for (const auto& c : cols) v -= c.dot(v) * c;
    const double n = v.norm();
    if (n > 1e-6) cols.push_back(v / n);
  };
  for (const auto& v : first) add(v);
  for (const auto& v : seeds) add(v);
  add(Eigen::Vector3d::UnitX());
  add(Eigen::Vector3d::UnitY());
  add(Eigen::Vector3d::UnitZ());
  Eigen::Matrix3d B;
  for (int i = 0; i < 3; ++i) B.col(i) = cols[static_cast<std::size_t>(i)];
  return B;
}

// Removes from the free block (first `free` columns of B) every direction that is a symmetry
// axis `w` (world frame); returns the new free count and rewrites B (free first).
int remove_symmetric(Eigen::Matrix3d& B, int free, const std::vector<Eigen::Vector3d>& axes,
                     double cos_tol) {
  for (const auto& w : axes) {
    if (free == 0) break;
    const Eigen::MatrixXd F = B.leftCols(free);
    const Eigen::VectorXd coef = F.transpose() * w;
    if (coef.norm() < cos_tol) continue;  // w is not (nearly) inside the free span
    std::vector<Eigen::Vector3d> new_free;
    for (int i = 0; i < free; ++i) {
      Eigen::Vector3d v = B.col(i) - B.col(i).dot(w) * w;
      for (const auto& c : new_free) v -= c.dot(v) * c;
      if (v.norm() > 1e-6 && static_cast<int>(new_free.size()) < free - 1)
        new_free.push_back(v.normalized());
    }
    std::vector<Eigen::Vector3d> seeds{w};
    for (int i = free; i < 3; ++i) seeds.push_back(B.col(i));
    B = complete_basis(new_free, seeds);
    free = static_cast<int>(new_free.size());
  }
  return free;
}

bool subspace_finite(const sdk::Subspace& s) {
  auto ok = [](double v) { return std::isfinite(v); };
  for (int i = 0; i < sdk::Subspace::kMaxRows; ++i) {
    if (!ok(s.row_c[i])) return false;
    for (int k = 0; k < 3; ++k)
      if (!ok(s.row_n[i][k]) || !ok(s.row_m[i][k]) || !ok(s.pinv[k][i])) return false;
  }
  for (int k = 0; k < 3; ++k) {
    if (!ok(s.fixed_dir[k]) || !ok(s.model_dir[k])) return false;
    for (int j = 0; j < 3; ++j)
      if (!ok(s.basis_t[k][j]) || !ok(s.basis_r[k][j])) return false;
  }
  for (int k = 0; k < 4; ++k)
    if (!ok(s.fixed_q[k])) return false;
  return ok(s.sigma_t) && ok(s.sigma_r);
}

// 1. Finite constraints with unit directions; the others are counted invalid and dropped.
std::vector<Constraint> normalized(const std::vector<Constraint>& input, SolveInfo& inf) {
  std::vector<Constraint> cs;
  cs.reserve(input.size());
  for (const Constraint& c0 : input) {
    Constraint c = c0;
    bool ok = finite(c.fixed_point) && finite(c.model_point) && std::isfinite(c.distance);
    if (ok && needs_fixed_dir(c.type)) {
      const double n = c.fixed_dir.norm();
      ok = std::isfinite(n) && n > 1e-6;
      if (ok) c.fixed_dir /= n;
    }
    if (ok && needs_model_dir(c.type)) {
      const double n = c.model_dir.norm();
      ok = std::isfinite(n) && n > 1e-6;
      if (ok) c.model_dir /= n;
    }
    if (!std::isfinite(c.sigma_t) || c.sigma_t < 0) c.sigma_t = 0;
    if (!std::isfinite(c.sigma_r) || c.sigma_r < 0) c.sigma_r = 0;
    if (!ok) {
      ++inf.invalid;
      continue;
    }
    cs.push_back(std::move(c));
  }
  return cs;
}

// What the direction pairs decide about the rotation: fixed (>= 2 non-parallel pairs that hold
// together), one pair (used.size() == 1, or parallel ones), or nothing.
struct RotationFit {
  Eigen::Matrix3d R_fixed = Eigen::Matrix3d::Identity();
  bool fixed = false;
  std::vector<Pair> used;
};

// Drops `p` (its constraint) from the solution.
void drop(const Pair& p, std::vector<bool>& keep, SolveInfo& inf) {
  keep[static_cast<std::size_t>(p.c)] = false;
  ++inf.dropped_pairs;
}

// Pairs with non-parallel world directions: Kabsch, dropping the worst pair until the rest hold
// within max_pair_residual; down to the best pair alone when no two can.
void fit_non_parallel(const std::vector<Pair>& pairs, const Eigen::Matrix3d& R_prev,
                      const SolverOptions& opt, double cos_par, std::vector<bool>& keep,
                      SolveInfo& inf, RotationFit& fit) {
  const Pair& p0 = pairs.front();
  // A pair whose world direction is parallel to p0 but whose model direction is not (or the
  // reverse) can never hold together with p0: drop it before Kabsch.
  std::vector<Pair> act;
  for (const Pair& p : pairs) {
    const bool fp = std::fabs(p.f.dot(p0.f)) >= cos_par, mp = std::fabs(p.m.dot(p0.m)) >= cos_par;
    if (fp != mp)
      drop(p, keep, inf);
    else
      act.push_back(p);
  }
  for (;;) {
    std::vector<double> sign(act.size());
    for (std::size_t i = 0; i < act.size(); ++i)
      sign[i] = act[i].f.dot(R_prev * act[i].m) < 0 ? -1.0 : 1.0;
    const Eigen::Matrix3d R = kabsch(act, sign);
    double worst = -1, sum2 = 0;
    std::size_t worst_i = 0;
    for (std::size_t i = 0; i < act.size(); ++i) {
      const double a = angle_between(sign[i] * act[i].f, R * act[i].m);
      sum2 += a * a;
      if (a > worst) {
        worst = a;
        worst_i = i;
      }
    }
    bool still_non_parallel = false;
    for (std::size_t i = 1; i < act.size(); ++i)
      if (std::fabs(act[i].f.dot(act[0].f)) < cos_par) still_non_parallel = true;
    if (worst <= opt.max_pair_residual && still_non_parallel) {
      fit.R_fixed = R;
      fit.fixed = true;
      fit.used = act;
      inf.rotation_residual = std::sqrt(sum2 / static_cast<double>(act.size()));
      return;
    }
    if (act.size() <= 2 || !still_non_parallel) {
      // Cannot be met together: keep the best pair alone (1-pair mode).
      for (std::size_t i = 1; i < act.size(); ++i) drop(act[i], keep, inf);
      act.resize(1);
      fit.used = act;
      return;
    }
    drop(act[worst_i], keep, inf);
    act.erase(act.begin() + static_cast<std::ptrdiff_t>(worst_i));
  }
}

// 2. The rotation from the direction pairs, most precise first.
RotationFit fit_rotation(const std::vector<Constraint>& cs, const Eigen::Matrix3d& R_prev,
                         const SolverOptions& opt, double cos_par, std::vector<bool>& keep,
                         SolveInfo& inf) {
  std::vector<Pair> pairs;
  for (std::size_t i = 0; i < cs.size(); ++i)
    if (has_pair(cs[i].type))
      pairs.push_back(Pair{cs[i].fixed_dir, cs[i].model_dir, cs[i].sigma_r, static_cast<int>(i)});
  std::stable_sort(pairs.begin(), pairs.end(),
                   [](const Pair& a, const Pair& b) { return a.sigma < b.sigma; });
  RotationFit fit;
  if (pairs.empty()) return fit;
  const Pair& p0 = pairs.front();
  bool non_parallel = false;
  for (const Pair& p : pairs)
    if (std::fabs(p.f.dot(p0.f)) < cos_par && std::fabs(p.m.dot(p0.m)) < cos_par)
      non_parallel = true;
  if (non_parallel) {
    fit_non_parallel(pairs, R_prev, opt, cos_par, keep, inf, fit);
    return fit;
  }
  // All world directions parallel: one pair; a pair whose model direction is not parallel to
  // p0's cannot hold together with it.
  for (const Pair& p : pairs) {
    if (std::fabs(p.m.dot(p0.m)) < cos_par)
      drop(p, keep, inf);
    else
      fit.used.push_back(p);
  }
  return fit;
}

// The rotation block of `sub` and its noise basis; R_ref is the rotation the projection gives
// the previous estimate (it places the symmetry axes).
struct Block {
  Eigen::Matrix3d basis = Eigen::Matrix3d::Identity();  // free columns first
  int free = 3;
};
Block rotation_block(const RotationFit& fit, const Eigen::Matrix3d& R_prev, sdk::Subspace& sub,
                     Eigen::Matrix3d& R_ref) {
  Block b;
  R_ref = R_prev;
  if (fit.fixed) {
    const Eigen::Quaterniond q(fit.R_fixed);
    sub.num_direction_pairs = 2;
    sub.fixed_q[0] = q.x();
    sub.fixed_q[1] = q.y();
    sub.fixed_q[2] = q.z();
    sub.fixed_q[3] = q.w();
    R_ref = fit.R_fixed;
    b.free = 0;
  } else if (!fit.used.empty()) {
    const Pair& p = fit.used.front();
    sub.num_direction_pairs = 1;
    for (int k = 0; k < 3; ++k) {
      sub.fixed_dir[k] = p.f[k];
      sub.model_dir[k] = p.m[k];
    }
    Eigen::Vector3d a = R_prev * p.m;
    const Eigen::Vector3d f = a.dot(p.f) < 0 ? Eigen::Vector3d(-p.f) : p.f;
    R_ref = Eigen::Quaterniond::FromTwoVectors(a, f).toRotationMatrix() * R_prev;
    Eigen::Vector3d c1, c2;
    orthonormal_complement(p.f, c1, c2);
    b.basis.col(0) = p.f;
    b.basis.col(1) = c1;
    b.basis.col(2) = c2;
    b.free = 1;
  }
  return b;
}

// 3. Translation rows n . (R m + u) = c of the kept constraints, most precise first, without
// (nearly) parallel duplicates, at most kMaxRows.
std::vector<Row> translation_rows(const std::vector<Constraint>& cs, const std::vector<bool>& keep,
                                  double cos_par, SolveInfo& inf) {
  std::vector<Row> rows;
  for (std::size_t i = 0; i < cs.size(); ++i) {
    if (!keep[i]) continue;
    const Constraint& c = cs[i];
    const int k = static_cast<int>(i);
    switch (c.type) {
      case ConstraintType::PlaneDistance:
      case ConstraintType::PlaneCoincident: {
        const double d = c.type == ConstraintType::PlaneDistance ? c.distance : 0.0;
        rows.push_back(
            Row{c.fixed_dir, c.model_point, c.fixed_dir.dot(c.fixed_point) + d, c.sigma_t, k});
        break;
      }
      case ConstraintType::PointOnPlane:
        rows.push_back(Row{c.fixed_dir, c.model_point, c.fixed_dir.dot(c.fixed_point) + c.distance,
                           c.sigma_t, k});
        break;
      case ConstraintType::LineCoincident: {
        Eigen::Vector3d a1, a2;
        orthonormal_complement(c.fixed_dir, a1, a2);
        rows.push_back(Row{a1, c.model_point, a1.dot(c.fixed_point), c.sigma_t, k});
        rows.push_back(Row{a2, c.model_point, a2.dot(c.fixed_point), c.sigma_t, k});
        break;
      }
      case ConstraintType::PointCoincident:
        for (int a = 0; a < 3; ++a) {
          const Eigen::Vector3d e = Eigen::Vector3d::Unit(a);
          rows.push_back(Row{e, c.model_point, c.fixed_point[a], c.sigma_t, k});
        }
        break;
      case ConstraintType::LineParallel:
        break;
    }
  }
  std::stable_sort(rows.begin(), rows.end(),
                   [](const Row& a, const Row& b) { return a.sigma < b.sigma; });
  std::vector<Row> kept_rows;
  for (const Row& r : rows) {
    bool dup = false;
    for (const Row& q : kept_rows)
      if (std::fabs(q.n.dot(r.n)) >= cos_par) dup = true;
    if (dup || static_cast<int>(kept_rows.size()) >= sdk::Subspace::kMaxRows) {
      ++inf.duplicate_rows;
      continue;
    }
    kept_rows.push_back(r);
  }
  return kept_rows;
}

// The translation block of `sub`: rows, their pseudo-inverse, and the noise basis (free first).
Block translation_block(const std::vector<Row>& rows, const SolverOptions& opt, sdk::Subspace& sub,
                        SolveInfo& inf) {
  Block b;
  if (rows.empty()) return b;
  const int k = static_cast<int>(rows.size());
  Eigen::MatrixXd A(k, 3);
  for (int i = 0; i < k; ++i) A.row(i) = rows[static_cast<std::size_t>(i)].n.transpose();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::VectorXd s = svd.singularValues();
  const Eigen::MatrixXd U = svd.matrixU();
  const Eigen::Matrix3d V = svd.matrixV();
  int rank = 0;
  for (int i = 0; i < s.size(); ++i)
    if (s[i] > opt.rank_tolerance) ++rank;
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(3, k);
  for (int i = 0; i < rank; ++i) P += V.col(i) * (1.0 / s[i]) * U.col(i).transpose();
  sub.num_rows = k;
  for (int i = 0; i < k; ++i) {
    const Row& r = rows[static_cast<std::size_t>(i)];
    for (int a = 0; a < 3; ++a) {
      sub.row_n[i][a] = r.n[a];
      sub.row_m[i][a] = r.m[a];
      sub.pinv[a][i] = P(a, i);
    }
    sub.row_c[i] = r.c;
  }
  inf.rank_t = rank;
  b.free = 3 - rank;
  for (int i = 0; i < b.free; ++i) b.basis.col(i) = V.col(rank + i);
  for (int i = 0; i < rank; ++i) b.basis.col(b.free + i) = V.col(i);
  return b;
}

// Unit symmetry axes (object frame) moved to the world by R_ref; degenerate ones skipped.
std::vector<Eigen::Vector3d> world_axes(const std::vector<sdk::Vec3>& axes,
                                        const Eigen::Matrix3d& R_ref) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& a : axes) {
    const Eigen::Vector3d v(a[0], a[1], a[2]);
    if (finite(v) && v.norm() > 1e-6) out.push_back(R_ref * v.normalized());
  }
  return out;
}

// 5. Noise in the controlled directions: the controlling primitives' fitting errors; the labels
// of the active constraints into inf.
void set_noise(const std::vector<Constraint>& cs, const std::vector<bool>& keep,
               const std::vector<Row>& rows, const std::vector<Pair>& used_pairs,
               bool translation_controlled, const SolverOptions& opt, sdk::Subspace& sub,
               SolveInfo& inf) {
  double st2 = 0;
  int nst = 0;
  std::vector<bool> seen(cs.size(), false);
  for (const Row& r : rows)
    if (!seen[static_cast<std::size_t>(r.k)]) {
      seen[static_cast<std::size_t>(r.k)] = true;
      st2 += r.sigma * r.sigma;
      ++nst;
    }
  for (const Pair& p : used_pairs) seen[static_cast<std::size_t>(p.c)] = true;
  for (std::size_t i = 0; i < cs.size(); ++i)
    if (seen[i] && keep[i]) inf.active.push_back(cs[i].label);
  if (translation_controlled || nst > 0)
    sub.sigma_t = std::max(opt.sigma_t_min, opt.sigma_scale * std::sqrt(st2 / std::max(1, nst)));
  if (!used_pairs.empty()) {
    double sr2 = 0;
    for (const Pair& p : used_pairs) sr2 += p.sigma * p.sigma;
    sr2 /= static_cast<double>(used_pairs.size());
    sr2 += inf.rotation_residual * inf.rotation_residual;
    sub.sigma_r = std::max(opt.sigma_r_min, opt.sigma_scale * std::sqrt(sr2));
  }
}

}  // namespace

sdk::Subspace solve(const std::vector<Constraint>& input, const sdk::Pose* previous,
                    const std::vector<sdk::Vec3>& symmetry_rotation_axes,
                    const std::vector<sdk::Vec3>& symmetry_translation_axes,
                    const SolverOptions& opt, SolveInfo* info) {
  SolveInfo local;
  SolveInfo& inf = info ? *info : local;
  inf = SolveInfo{};
  inf.input = static_cast<int>(input.size());
  const double cos_par = std::cos(opt.parallel_angle);

  Eigen::Vector3d t_prev = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_prev = Eigen::Quaterniond::Identity();
  if (previous) {
    q_prev = to_eigen(*previous, &t_prev);
    if (!finite(t_prev)) t_prev.setZero();
  }
  const Eigen::Matrix3d R_prev = q_prev.toRotationMatrix();

  const std::vector<Constraint> cs = normalized(input, inf);
  std::vector<bool> keep(cs.size(), true);
  sdk::Subspace sub;  // defaults: unconstrained, identity bases
  const RotationFit rot = fit_rotation(cs, R_prev, opt, cos_par, keep, inf);
  Eigen::Matrix3d R_ref;
  Block r = rotation_block(rot, R_prev, sub, R_ref);
  const std::vector<Row> rows = translation_rows(cs, keep, cos_par, inf);
  Block t = translation_block(rows, opt, sub, inf);
  const bool translation_controlled = t.free < 3;

  // 4. Symmetries: a free direction that is a symmetry axis needs no particles.
  const double cos_sym = std::cos(opt.symmetry_angle);
  r.free = remove_symmetric(r.basis, r.free, world_axes(symmetry_rotation_axes, R_ref), cos_sym);
  t.free = remove_symmetric(t.basis, t.free, world_axes(symmetry_translation_axes, R_ref), cos_sym);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      sub.basis_t[i][j] = t.basis(i, j);
      sub.basis_r[i][j] = r.basis(i, j);
    }
  sub.free_translation = t.free;
  sub.free_rotation = r.free;

  set_noise(cs, keep, rows, rot.used, translation_controlled, opt, sub, inf);
  if (!subspace_finite(sub)) {
    inf.active.clear();
    ++inf.invalid;
    return sdk::Subspace{};
  }
  return sub;
}

}  // namespace tpsc::constraints
