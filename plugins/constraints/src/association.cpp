#include "tpsc/constraints/association.h"

#include <algorithm>
#include <cmath>
#include <set>

namespace tpsc::constraints {
namespace {

Eigen::Vector3d vec(const sdk::Vec3& v) { return Eigen::Vector3d(v[0], v[1], v[2]); }

Eigen::Vector3d unit_or_zero(const Eigen::Vector3d& v) {
  const double n = v.norm();
  return (std::isfinite(n) && n > 1e-9) ? Eigen::Vector3d(v / n) : Eigen::Vector3d::Zero();
}

double half_or_inf(double h) { return h > 0 ? h : 1e9; }

// A model primitive moved into the world frame.
struct Moved {
  Eigen::Vector3d p, d, u, v;
};

Moved move(const sdk::Primitive& m, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  return Moved{R * vec(m.point) + t, R * unit_or_zero(vec(m.direction)), R * unit_or_zero(vec(m.u)),
               R * unit_or_zero(vec(m.v))};
}

double angle_sigma(const sdk::Primitive& s, double min_extent) {
  double lever = std::min(s.half_u > 0 ? s.half_u : 1e9, s.half_v > 0 ? s.half_v : 1e9);
  if (s.kind == sdk::PrimitiveKind::Cylinder) lever = 0.5 * std::fabs(s.h_max - s.h_min);
  if (!(lever < 1e8)) lever = 1.0;
  lever = std::max(lever, min_extent);
  const double r = std::isfinite(s.fit_rms) ? std::max(0.0, s.fit_rms) : 0.0;
  return std::atan2(r, lever);
}

double safe_rms(const sdk::Primitive& s) {
  return std::isfinite(s.fit_rms) ? std::max(0.0, s.fit_rms) : 0.0;
}

// Plane test: returns false when the moved model face and the scene plane are not associated.
bool plane_test(const sdk::Primitive& mp, const Moved& mm, const sdk::Primitive& sp,
                bool sign_insensitive, double expected_offset, const AssociationOptions& o,
                double& angle, double& offset, double& signed_offset) {
  const Eigen::Vector3d ns = unit_or_zero(vec(sp.direction));
  if (ns.isZero() || mm.d.isZero()) return false;
  double c = ns.dot(mm.d);
  if (sign_insensitive) c = std::fabs(c);
  angle = std::acos(std::clamp(c, -1.0, 1.0));
  if (!(angle <= o.max_angle)) return false;
  const Eigen::Vector3d ps = vec(sp.point);
  signed_offset = ns.dot(mm.p - ps);
  offset = std::fabs(std::fabs(signed_offset) - expected_offset);
  if (!(offset <= o.max_distance)) return false;
  return faces_overlap(mm.p, mm.u, mm.v, mp.half_u, mp.half_v, ps, unit_or_zero(vec(sp.u)),
                       unit_or_zero(vec(sp.v)), sp.half_u, sp.half_v, o.extent_margin);
}

bool cylinder_test(const sdk::Primitive& mp, const Moved& mm, const sdk::Primitive& sp,
                   const AssociationOptions& o, double& angle, double& offset) {
  const Eigen::Vector3d as = unit_or_zero(vec(sp.direction));
  if (as.isZero() || mm.d.isZero()) return false;
  angle = std::acos(std::clamp(std::fabs(as.dot(mm.d)), 0.0, 1.0));
  if (!(angle <= o.max_angle)) return false;
  if (!(std::fabs(sp.radius - mp.radius) <= o.radius_tolerance)) return false;
  const double mid = 0.5 * (mp.h_min + mp.h_max);
  const Eigen::Vector3d ps = vec(sp.point);
  const Eigen::Vector3d q = mm.p + mid * mm.d - ps;
  offset = (q - q.dot(as) * as).norm();
  if (!(offset <= o.max_distance)) return false;
  if (mp.h_max > mp.h_min && sp.h_max > sp.h_min) {
    const double t1 = as.dot(mm.p + mp.h_min * mm.d - ps), t2 = as.dot(mm.p + mp.h_max * mm.d - ps);
    const double lo = std::min(t1, t2), hi = std::max(t1, t2);
    if (hi < sp.h_min - o.extent_margin || lo > sp.h_max + o.extent_margin) return false;
  }
  return true;
}

}  // namespace

bool faces_overlap(const Eigen::Vector3d& c1, const Eigen::Vector3d& u1, const Eigen::Vector3d& v1,
                   double hu1, double hv1, const Eigen::Vector3d& c2, const Eigen::Vector3d& u2,
                   const Eigen::Vector3d& v2, double hu2, double hv2, double margin) {
  const Eigen::Vector3d d = c2 - c1;
  const double a1 = half_or_inf(hu1), b1 = half_or_inf(hv1);
  const double a2 = half_or_inf(hu2), b2 = half_or_inf(hv2);
  auto separated = [&](const Eigen::Vector3d& axis) {
    if (axis.isZero()) return false;
    const double r1 = a1 * std::fabs(u1.dot(axis)) + b1 * std::fabs(v1.dot(axis));
    const double r2 = a2 * std::fabs(u2.dot(axis)) + b2 * std::fabs(v2.dot(axis));
    return std::fabs(d.dot(axis)) > r1 + r2 + margin;
  };
  return !(separated(u1) || separated(v1) || separated(u2) || separated(v2));
}

namespace {

// How well a moved model primitive fits one scene primitive (lower score: better).
struct Fit {
  double angle = 0, offset = 0, signed_offset = 0;
  double score(const AssociationOptions& o) const {
    return angle / o.max_angle + offset / o.max_distance;
  }
};

int find_model_primitive(const sdk::ObjectModel& model, const std::string& name) {
  for (std::size_t i = 0; i < model.primitives.size(); ++i)
    if (model.primitives[i].name == name) return static_cast<int>(i);
  return -1;
}

// The offset a sphere or point declared on a plane keeps from it: coincident, the sphere touches
// the plane (centre at its radius); distance, the centre at the declared distance.
double point_on_plane_offset(const sdk::EnvironmentConstraint& e, const sdk::Primitive& mp) {
  return e.type == "distance" ? std::fabs(e.distance)
                              : (mp.kind == sdk::PrimitiveKind::Sphere ? mp.radius : 0.0);
}

// The association test of an environment constraint `e` of model primitive `mp` (moved: `mm`)
// against the scene plane `sp`.
bool environment_test(const sdk::EnvironmentConstraint& e, const sdk::Primitive& mp,
                      const Moved& mm, const sdk::Primitive& sp, const AssociationOptions& o,
                      Fit& f) {
  if (mp.kind == sdk::PrimitiveKind::Plane) {
    const double expect = e.type == "distance" ? std::fabs(e.distance) : 0.0;
    return plane_test(mp, mm, sp, true, expect, o, f.angle, f.offset, f.signed_offset);
  }
  if (mp.kind == sdk::PrimitiveKind::Sphere || mp.kind == sdk::PrimitiveKind::Point) {
    const Eigen::Vector3d ns = unit_or_zero(vec(sp.direction));
    f.signed_offset = ns.dot(mm.p - vec(sp.point));
    f.offset = std::fabs(std::fabs(f.signed_offset) - point_on_plane_offset(e, mp));
    return !ns.isZero() && f.offset <= o.max_distance &&
           faces_overlap(mm.p, ns.unitOrthogonal(), ns.cross(ns.unitOrthogonal()), 1e-3, 1e-3,
                         vec(sp.point), unit_or_zero(vec(sp.u)), unit_or_zero(vec(sp.v)), sp.half_u,
                         sp.half_v, o.extent_margin);
  }
  if (mp.kind == sdk::PrimitiveKind::Cylinder || mp.kind == sdk::PrimitiveKind::Line) {
    // An axis declared parallel to a plane's normal (a can standing on the table).
    const Eigen::Vector3d ns = unit_or_zero(vec(sp.direction));
    f.angle = std::acos(std::clamp(std::fabs(ns.dot(mm.d)), 0.0, 1.0));
    return e.type == "parallel" && f.angle <= o.max_angle;
  }
  return false;
}

// The best scene plane named as `e` says that passes its association test (-1: none).
int best_environment_plane(const sdk::EnvironmentConstraint& e, const sdk::Primitive& mp,
                           const Moved& mm, const sdk::PrimitiveSet& scene,
                           const AssociationOptions& o, Fit& best_fit) {
  int best = -1;
  double best_score = 1e18;
  for (std::size_t si = 0; si < scene.items.size(); ++si) {
    const sdk::Primitive& sp = scene.items[si];
    if (sp.name != e.scene_primitive || sp.kind != sdk::PrimitiveKind::Plane) continue;
    Fit f;
    if (!environment_test(e, mp, mm, sp, o, f)) continue;
    const double score = f.score(o);
    if (score < best_score) {
      best_score = score;
      best = static_cast<int>(si);
      best_fit = f;
    }
  }
  return best;
}

Constraint environment_constraint(const sdk::EnvironmentConstraint& e, const sdk::Primitive& mp,
                                  const sdk::Primitive& sp, double signed_offset,
                                  const AssociationOptions& o) {
  Constraint c;
  c.fixed_point = vec(sp.point);
  c.fixed_dir = unit_or_zero(vec(sp.direction));
  c.model_point = vec(mp.point);
  c.model_dir = unit_or_zero(vec(mp.direction));
  c.sigma_t = safe_rms(sp);
  c.sigma_r = angle_sigma(sp, o.min_extent);
  const double side = signed_offset < 0 ? -1.0 : 1.0;
  if (mp.kind == sdk::PrimitiveKind::Plane) {
    if (e.type == "parallel") {
      c.type = ConstraintType::LineParallel;
    } else if (e.type == "distance" && e.distance != 0.0) {
      c.type = ConstraintType::PlaneDistance;
      c.distance = side * std::fabs(e.distance);
    } else {
      c.type = ConstraintType::PlaneCoincident;
    }
  } else if (mp.kind == sdk::PrimitiveKind::Sphere || mp.kind == sdk::PrimitiveKind::Point) {
    c.type = ConstraintType::PointOnPlane;
    c.distance = side * point_on_plane_offset(e, mp);
  } else {
    c.type = ConstraintType::LineParallel;
  }
  c.label = e.model_primitive + " " + e.type + " " + e.scene_primitive;
  return c;
}

// Environment constraints: declared, active only while their association test holds. Returns
// the model primitives they hold.
std::set<int> associate_environment(const sdk::ObjectModel& model, const sdk::PrimitiveSet& scene,
                                    const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                                    const AssociationOptions& o, std::vector<Constraint>& out,
                                    std::vector<Match>* matches) {
  std::set<int> env_models;
  for (const auto& e : model.environment) {
    const int mi = find_model_primitive(model, e.model_primitive);
    if (mi < 0) continue;
    const sdk::Primitive& mp = model.primitives[static_cast<std::size_t>(mi)];
    Fit fit;
    const int best = best_environment_plane(e, mp, move(mp, R, t), scene, o, fit);
    if (best < 0) continue;
    out.push_back(environment_constraint(e, mp, scene.items[static_cast<std::size_t>(best)],
                                         fit.signed_offset, o));
    env_models.insert(mi);
    if (matches) matches->push_back(Match{mi, best, true, fit.angle, fit.offset});
  }
  return env_models;
}

// A model primitive against a scene primitive of its kind.
struct Pairing {
  int mi, si;
  double score, angle, offset;
};

// Every pairing of the object's own primitives with scene primitives that passes its test. The
// scene primitives that environment constraints name and the model primitives they hold (but
// spheres) are left out.
std::vector<Pairing> own_pairings(const sdk::ObjectModel& model, const sdk::PrimitiveSet& scene,
                                  const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                                  const AssociationOptions& o, const std::set<int>& env_models) {
  std::set<std::string> env_targets;
  for (const auto& e : model.environment) env_targets.insert(e.scene_primitive);
  std::vector<Pairing> pairings;
  for (std::size_t mi = 0; mi < model.primitives.size(); ++mi) {
    const sdk::Primitive& mp = model.primitives[mi];
    const bool plane = mp.kind == sdk::PrimitiveKind::Plane && o.match_planes;
    const bool cyl = mp.kind == sdk::PrimitiveKind::Cylinder && o.match_cylinders;
    const bool sph = mp.kind == sdk::PrimitiveKind::Sphere && o.match_spheres;
    // A sphere's environment constraint (centre above the support) leaves its centre free in the
    // plane; an observed scene sphere may pin it as well (the solver drops the duplicate row).
    if (env_models.count(static_cast<int>(mi)) && !sph) continue;
    if (!plane && !cyl && !sph) continue;
    const Moved mm = move(mp, R, t);
    for (std::size_t si = 0; si < scene.items.size(); ++si) {
      const sdk::Primitive& sp = scene.items[si];
      if (env_targets.count(sp.name) || sp.kind != mp.kind) continue;
      Fit f;
      bool ok = false;
      if (sph) {
        f.offset = (mm.p - vec(sp.point)).norm();
        ok = std::fabs(sp.radius - mp.radius) <= o.radius_tolerance && f.offset <= o.max_distance;
      } else {
        ok = plane ? plane_test(mp, mm, sp, false, 0.0, o, f.angle, f.offset, f.signed_offset)
                   : cylinder_test(mp, mm, sp, o, f.angle, f.offset);
      }
      if (ok)
        pairings.push_back(
            Pairing{static_cast<int>(mi), static_cast<int>(si), f.score(o), f.angle, f.offset});
    }
  }
  return pairings;
}

Constraint own_constraint(const sdk::Primitive& mp, const sdk::Primitive& sp,
                          const AssociationOptions& o) {
  Constraint c;
  c.fixed_point = vec(sp.point);
  c.fixed_dir = unit_or_zero(vec(sp.direction));
  c.model_dir = unit_or_zero(vec(mp.direction));
  c.sigma_t = safe_rms(sp);
  c.sigma_r = angle_sigma(sp, o.min_extent);
  if (mp.kind == sdk::PrimitiveKind::Plane) {
    c.type = ConstraintType::PlaneCoincident;
    c.model_point = vec(mp.point);
  } else if (mp.kind == sdk::PrimitiveKind::Sphere) {
    c.type = ConstraintType::PointCoincident;  // centre on centre, rotation free
    c.model_point = vec(mp.point);
    c.fixed_dir = c.model_dir = Eigen::Vector3d::UnitZ();
    c.sigma_r = 0.0;
  } else {
    c.type = ConstraintType::LineCoincident;
    c.model_point = vec(mp.point) + 0.5 * (mp.h_min + mp.h_max) * c.model_dir;
  }
  c.label = mp.name + " coincident " + sp.name;
  return c;
}

}  // namespace

std::vector<Constraint> associate(const sdk::ObjectModel& model, const sdk::PrimitiveSet& scene,
                                  const sdk::Pose& pose, const AssociationOptions& o,
                                  std::vector<Match>* matches) {
  std::vector<Constraint> out;
  Eigen::Vector3d t;
  const Eigen::Matrix3d R = to_eigen(pose, &t).toRotationMatrix();
  if (!t.allFinite()) return out;

  const std::set<int> env_models =
      o.environment ? associate_environment(model, scene, R, t, o, out, matches) : std::set<int>{};

  // The object's own primitives observed in the scene: the best pairings first, each primitive
  // in one at most.
  std::vector<Pairing> pairings = own_pairings(model, scene, R, t, o, env_models);
  std::stable_sort(pairings.begin(), pairings.end(),
                   [](const Pairing& a, const Pairing& b) { return a.score < b.score; });
  std::set<int> used_m, used_s;
  for (const Pairing& pr : pairings) {
    if (used_m.count(pr.mi) || used_s.count(pr.si)) continue;
    used_m.insert(pr.mi);
    used_s.insert(pr.si);
    out.push_back(own_constraint(model.primitives[static_cast<std::size_t>(pr.mi)],
                                 scene.items[static_cast<std::size_t>(pr.si)], o));
    if (matches) matches->push_back(Match{pr.mi, pr.si, false, pr.angle, pr.offset});
  }
  return out;
}

}  // namespace tpsc::constraints
