// The region a stage looks at for the tracked object (crop, the sequence source's ROI, the
// primitive detector): the model's bounding sphere placed by a pose, grown by a margin. One
// implementation, so that every stage cuts the same sphere (docs/preprocessing.md).
#pragma once

#include <algorithm>
#include <cmath>

#include "tpsc/sdk/geometry.h"
#include "tpsc/sdk/types.h"

namespace tpsc::sdk {

struct Sphere {
  Vec3 centre{0.0, 0.0, 0.0};
  double radius = 0.0;
};

namespace region_detail {

// Running box and farthest distance over the model's elements: two passes over the same list
// (box first, for the centre; then the exact farthest point of each element from it).
struct Elements {
  const ObjectModel& m;

  static bool bounded_plane(const Primitive& p) {
    return p.kind == PrimitiveKind::Plane && p.half_u > 0 && p.half_v > 0;
  }
  static bool bounded_cylinder(const Primitive& p) {
    return p.kind == PrimitiveKind::Cylinder && p.h_max > p.h_min;
  }
  static Vec3 along(const Vec3& o, const Vec3& d, double s) {
    return {o[0] + s * d[0], o[1] + s * d[1], o[2] + s * d[2]};
  }
  // Calls f(point) for the surface points, or without any for the plane corners, g(centre,
  // axis, radius) for the cylinders' end circles and h(centre, radius) for spheres and points
  // (radius 0).
  template <class F, class G, class H>
  bool visit(F f, G g, H h) const {
    bool any = false;
    const auto& xyz = m.surface.xyz;
    for (std::size_t i = 0; i + 2 < xyz.size(); i += 3, any = true)
      f(Vec3{xyz[i], xyz[i + 1], xyz[i + 2]});
    if (any) return true;
    for (const auto& p : m.primitives) {
      if (bounded_plane(p)) {
        for (double su : {-p.half_u, p.half_u})
          for (double sv : {-p.half_v, p.half_v}) f(along(along(p.point, p.u, su), p.v, sv));
        any = true;
      } else if (bounded_cylinder(p)) {
        g(along(p.point, p.direction, p.h_min), p.direction, p.radius);
        g(along(p.point, p.direction, p.h_max), p.direction, p.radius);
        any = true;
      } else if (p.kind == PrimitiveKind::Sphere) {
        h(p.point, p.radius);
        any = true;
      } else if (p.kind == PrimitiveKind::Point) {
        h(p.point, 0.0);
        any = true;
      }
    }
    return any;
  }
};

inline double norm(const Vec3& a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }

}  // namespace region_detail

// The model's bounding sphere in the object frame: centred on the bounding box of its surface
// sample, radius the farthest sample point from that centre. The sample is what the likelihood
// matches, so the region must hold its scene points; fitted primitives can reach well beyond the
// object (a curved patch fitted as a 14 cm cylinder on a 6 cm can), declared unseen faces lie on
// the support. Without a sample: the bounded primitives (plane rectangles, cylinder segments,
// spheres; unbounded ones have no extent); with neither, the box `half_extent` about the origin.
inline Sphere bounding_sphere(const ObjectModel& model) {
  using region_detail::norm;
  Vec3 lo{HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi{-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
  auto grow = [&](const Vec3& c, const Vec3& r) {
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], c[k] - r[k]);
      hi[k] = std::max(hi[k], c[k] + r[k]);
    }
  };
  const region_detail::Elements e{model};
  const bool any = e.visit(
      [&](const Vec3& p) {
        grow(p, {0, 0, 0});
      },
      [&](const Vec3& c, const Vec3& a, double r) {
        // A circle of radius r normal to unit a spans r sqrt(1 - a_k^2).
        const double n = std::max(norm(a), 1e-300);
        Vec3 ext{};
        for (int k = 0; k < 3; ++k)
          ext[k] = r * std::sqrt(std::max(0.0, 1.0 - (a[k] / n) * (a[k] / n)));
        grow(c, ext);
      },
      [&](const Vec3& c, double r) {
        grow(c, {r, r, r});
      });
  Sphere s;
  if (!any) {
    s.radius = norm(model.half_extent);
    return s;
  }
  for (int k = 0; k < 3; ++k) s.centre[k] = 0.5 * (lo[k] + hi[k]);
  const Vec3 c = s.centre;
  auto off = [&c](const Vec3& p) { return Vec3{p[0] - c[0], p[1] - c[1], p[2] - c[2]}; };
  double r = 0;
  e.visit([&](const Vec3& p) { r = std::max(r, norm(off(p))); },
          [&](const Vec3& q, const Vec3& a, double rad) {
            // Farthest point of the circle from c: sqrt(|d|^2 + rad^2 + 2 rad |d_perp|).
            const Vec3 d = off(q);
            const double n = std::max(norm(a), 1e-300);
            const double along = (d[0] * a[0] + d[1] * a[1] + d[2] * a[2]) / n;
            const double dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            const double perp = std::sqrt(std::max(0.0, dd - along * along));
            r = std::max(r, std::sqrt(dd + rad * rad + 2 * rad * perp));
          },
          [&](const Vec3& q, double rad) { r = std::max(r, norm(off(q)) + rad); });
  s.radius = r;
  return s;
}

// The model's sphere placed by world_from_object, grown by `margin` [m].
inline Sphere placed_region(const Sphere& model_sphere, const Pose& world_from_object,
                            double margin) {
  double R[9];
  geom::quat_to_matrix(world_from_object.q.data(), R);
  Sphere s;
  geom::rotate(R, model_sphere.centre.data(), s.centre.data());
  for (int k = 0; k < 3; ++k) s.centre[k] += world_from_object.t[k];
  s.radius = model_sphere.radius + margin;
  return s;
}

// The region of the frame stamped `stamp` from the estimate of an earlier frame: the model's
// sphere placed by the estimate and moved on by its motion over dt = stamp - estimate.stamp (the
// origin by velocity dt, the sphere's offset from the origin turned by angular_velocity dt),
// grown by `margin` and the filter's search_radius. dt <= 0 or not finite, or a motion that is
// not finite, counts as no motion.
inline Sphere predicted_region(const Sphere& model_sphere, const Estimate& estimate, double stamp,
                               double margin) {
  double dt = stamp - estimate.stamp;
  if (!(dt > 0) || !std::isfinite(dt)) dt = 0;
  auto finite = [](const Vec3& v) {
    return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
  };
  const Vec3 zero{0, 0, 0};
  const Vec3& v = finite(estimate.velocity) ? estimate.velocity : zero;
  const Vec3& w = finite(estimate.angular_velocity) ? estimate.angular_velocity : zero;
  double R[9], off[3];
  geom::quat_to_matrix(estimate.world_from_object.q.data(), R);
  geom::rotate(R, model_sphere.centre.data(), off);
  const double turn[3] = {w[0] * dt, w[1] * dt, w[2] * dt};
  if (turn[0] != 0 || turn[1] != 0 || turn[2] != 0) {
    double q[4], T[9], moved[3];
    geom::quat_from_rotvec(turn, q);
    geom::quat_to_matrix(q, T);
    geom::rotate(T, off, moved);
    for (int k = 0; k < 3; ++k) off[k] = moved[k];
  }
  Sphere s;
  for (int k = 0; k < 3; ++k) s.centre[k] = estimate.world_from_object.t[k] + v[k] * dt + off[k];
  const double search = std::isfinite(estimate.search_radius) && estimate.search_radius > 0
                            ? estimate.search_radius
                            : 0.0;
  s.radius = model_sphere.radius + margin + search;
  return s;
}

}  // namespace tpsc::sdk
