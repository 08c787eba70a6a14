// Primitive builders, appearance, surface sampling, extents and symmetry analysis.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "tpsc/model/model.h"

namespace tpsc::model {
namespace {

using Eigen::Vector3d;
constexpr double kPi = 3.14159265358979323846;

Vector3d ev(const sdk::Vec3& v) { return Vector3d(v[0], v[1], v[2]); }
sdk::Vec3 sv(const Vector3d& v) { return {v.x(), v.y(), v.z()}; }

bool is_disc(const sdk::Primitive& p) {
  return p.kind == sdk::PrimitiveKind::Plane && p.radius > 0;
}
bool bounded(const sdk::Primitive& p) {
  switch (p.kind) {
    case sdk::PrimitiveKind::Plane:
      return p.radius > 0 || (p.half_u > 0 && p.half_v > 0);
    case sdk::PrimitiveKind::Cylinder:
      return p.h_max > p.h_min && p.radius > 0;
    case sdk::PrimitiveKind::Sphere:
      return p.radius > 0;
    default:
      return false;
  }
}

sdk::Primitive plane(const std::string& name, Vector3d c, Vector3d n, Vector3d u, double hu,
                     double hv) {
  sdk::Primitive p;
  p.kind = sdk::PrimitiveKind::Plane;
  p.name = name;
  p.point = sv(c);
  p.direction = sv(n);
  p.u = sv(u);
  p.v = sv(n.cross(u));
  p.half_u = hu;
  p.half_v = hv;
  return p;
}

// Unit vector perpendicular to n (deterministic choice).
Vector3d perpendicular(const Vector3d& n) {
  const Vector3d a = std::fabs(n.x()) < 0.9 ? Vector3d::UnitX() : Vector3d::UnitY();
  return (a - a.dot(n) * n).normalized();
}

Eigen::Matrix3d rot(const double R[9]) {
  Eigen::Matrix3d m;
  m << R[0], R[1], R[2], R[3], R[4], R[5], R[6], R[7], R[8];
  return m;
}

}  // namespace

const char* to_string(TextureKind k) {
  switch (k) {
    case TextureKind::Solid:
      return "solid";
    case TextureKind::Stripes:
      return "stripes";
    case TextureKind::Checker:
      return "checker";
    case TextureKind::Band:
      return "band";
  }
  return "?";
}

std::vector<sdk::Primitive> box_faces(const sdk::Vec3& size) {
  const double hx = size[0] / 2, hy = size[1] / 2, hz = size[2] / 2;
  const Vector3d X = Vector3d::UnitX(), Y = Vector3d::UnitY(), Z = Vector3d::UnitZ();
  // u x v = outward normal for every face.
  return {plane("top", hz * Z, Z, X, hx, hy),   plane("bottom", -hz * Z, -Z, X, hx, hy),
          plane("front", hx * X, X, Y, hy, hz), plane("back", -hx * X, -X, -Y, hy, hz),
          plane("left", hy * Y, Y, -X, hx, hz), plane("right", -hy * Y, -Y, X, hx, hz)};
}

std::vector<sdk::Primitive> cylinder_faces(double radius, double height) {
  sdk::Primitive m;
  m.kind = sdk::PrimitiveKind::Cylinder;
  m.name = "mantle";
  m.point = {0, 0, 0};
  m.direction = {0, 0, 1};
  m.u = {1, 0, 0};
  m.v = {0, 1, 0};
  m.radius = radius;
  m.h_min = -height / 2;
  m.h_max = height / 2;
  const Vector3d Z = Vector3d::UnitZ(), X = Vector3d::UnitX();
  sdk::Primitive top = plane("top", height / 2 * Z, Z, X, radius, radius);
  sdk::Primitive bottom = plane("bottom", -height / 2 * Z, -Z, X, radius, radius);
  top.radius = bottom.radius = radius;
  return {m, top, bottom};
}

sdk::Primitive sphere_primitive(double radius, const std::string& name) {
  sdk::Primitive s;
  s.kind = sdk::PrimitiveKind::Sphere;
  s.name = name;
  s.point = {0, 0, 0};
  s.direction = {0, 0, 1};
  s.u = {1, 0, 0};
  s.v = {0, 1, 0};
  s.radius = radius;
  s.half_u = s.half_v = radius;
  return s;
}

sdk::Primitive transform(const sdk::Primitive& p, const sdk::Pose& pose) {
  const Eigen::Quaterniond q(pose.q[3], pose.q[0], pose.q[1], pose.q[2]);
  const Eigen::Matrix3d R = q.normalized().toRotationMatrix();
  sdk::Primitive o = p;
  o.point = sv(R * ev(p.point) + ev(pose.t));
  o.direction = sv(R * ev(p.direction));
  o.u = sv(R * ev(p.u));
  o.v = sv(R * ev(p.v));
  return o;
}

std::array<double, 2> texture_coords(const sdk::Primitive& prim, const sdk::Vec3& p) {
  const Vector3d d = ev(p) - ev(prim.point);
  const Vector3d n = ev(prim.direction), u = ev(prim.u);
  switch (prim.kind) {
    case sdk::PrimitiveKind::Cylinder: {
      const Vector3d w = n.cross(u);
      const double ang = std::atan2(d.dot(w), d.dot(u));
      return {prim.radius * ang, d.dot(n)};
    }
    case sdk::PrimitiveKind::Sphere: {
      const Vector3d w = n.cross(u);
      const double r = std::max(d.norm(), 1e-12);
      const double lon = std::atan2(d.dot(w), d.dot(u));
      const double lat = std::asin(std::clamp(d.dot(n) / r, -1.0, 1.0));
      return {prim.radius * lon, prim.radius * lat};
    }
    default:
      return {d.dot(u), d.dot(ev(prim.v))};
  }
}

Rgb shade(const Appearance& look, const sdk::Primitive& prim, const sdk::Vec3& p) {
  if (look.texture == TextureKind::Solid) return look.color;
  const auto tc = texture_coords(prim, p);
  const double period = look.period > 1e-9 ? look.period : 1e-9;
  switch (look.texture) {
    case TextureKind::Stripes: {
      const double s = tc[look.axis == 1 ? 1 : 0] / period;
      return (s - std::floor(s)) < 0.5 ? look.color : look.color2;
    }
    case TextureKind::Checker: {
      const long a = static_cast<long>(std::floor(2.0 * tc[0] / period));
      const long b = static_cast<long>(std::floor(2.0 * tc[1] / period));
      return ((a + b) & 1) == 0 ? look.color : look.color2;
    }
    case TextureKind::Band: {
      const double s = tc[look.axis == 1 ? 1 : 0];
      return (s >= look.from && s <= look.to) ? look.color2 : look.color;
    }
    default:
      return look.color;
  }
}

double surface_area(const std::vector<sdk::Primitive>& prims) {
  double a = 0;
  for (const auto& p : prims) {
    if (!bounded(p)) continue;
    switch (p.kind) {
      case sdk::PrimitiveKind::Plane:
        a += is_disc(p) ? kPi * p.radius * p.radius : 4 * p.half_u * p.half_v;
        break;
      case sdk::PrimitiveKind::Cylinder:
        a += 2 * kPi * p.radius * (p.h_max - p.h_min);
        break;
      case sdk::PrimitiveKind::Sphere:
        a += 4 * kPi * p.radius * p.radius;
        break;
      default:
        break;
    }
  }
  return a;
}

double auto_spacing(const std::vector<sdk::Primitive>& prims, int target_points) {
  const double a = surface_area(prims);
  if (a <= 0 || target_points <= 0) return 0.01;
  return std::clamp(std::sqrt(a / target_points), 0.001, 0.05);
}

sdk::PointCloud sample_surface(const std::vector<sdk::Primitive>& prims,
                               const std::vector<Appearance>& appearance, double spacing) {
  sdk::PointCloud out;
  out.frame_id = "object";
  if (!(spacing > 0)) spacing = auto_spacing(prims, 1000);
  auto emit = [&](std::size_t i, const Vector3d& p, const Vector3d& n) {
    const sdk::Primitive& prim = prims[i];
    const Rgb c = i < appearance.size() ? shade(appearance[i], prim, sv(p)) : Appearance{}.color;
    const Vector3d nn = n.normalized();
    for (int k = 0; k < 3; ++k) {
      out.xyz.push_back(static_cast<float>(p[k]));
      out.normal.push_back(static_cast<float>(nn[k]));
    }
    out.rgb.push_back(c.r);
    out.rgb.push_back(c.g);
    out.rgb.push_back(c.b);
  };
  for (std::size_t i = 0; i < prims.size(); ++i) {
    const sdk::Primitive& pr = prims[i];
    if (!bounded(pr)) continue;
    const Vector3d c = ev(pr.point), n = ev(pr.direction).normalized();
    switch (pr.kind) {
      case sdk::PrimitiveKind::Plane: {
        const Vector3d u = ev(pr.u), v = ev(pr.v);
        if (is_disc(pr)) {
          const int rings = std::max(1, static_cast<int>(std::lround(pr.radius / spacing)));
          const double dr = pr.radius / rings;
          for (int k = 0; k < rings; ++k) {
            const double r = (k + 0.5) * dr;
            const int m = std::max(1, static_cast<int>(std::lround(2 * kPi * r / spacing)));
            for (int j = 0; j < m; ++j) {
              const double a = 2 * kPi * (j + 0.5 * (k & 1)) / m;
              emit(i, c + r * (std::cos(a) * u + std::sin(a) * v), n);
            }
          }
        } else {
          const int nu = std::max(1, static_cast<int>(std::lround(2 * pr.half_u / spacing)));
          const int nv = std::max(1, static_cast<int>(std::lround(2 * pr.half_v / spacing)));
          for (int a = 0; a < nu; ++a)
            for (int b = 0; b < nv; ++b) {
              const double x = -pr.half_u + (a + 0.5) * 2 * pr.half_u / nu;
              const double y = -pr.half_v + (b + 0.5) * 2 * pr.half_v / nv;
              emit(i, c + x * u + y * v, n);
            }
        }
        break;
      }
      case sdk::PrimitiveKind::Cylinder: {
        const Vector3d u = (ev(pr.u) - ev(pr.u).dot(n) * n).norm() > 1e-9
                               ? (ev(pr.u) - ev(pr.u).dot(n) * n).normalized()
                               : perpendicular(n);
        const Vector3d w = n.cross(u);
        const double len = pr.h_max - pr.h_min;
        const int na = std::max(3, static_cast<int>(std::lround(2 * kPi * pr.radius / spacing)));
        const int nh = std::max(1, static_cast<int>(std::lround(len / spacing)));
        for (int b = 0; b < nh; ++b) {
          const double h = pr.h_min + (b + 0.5) * len / nh;
          for (int a = 0; a < na; ++a) {
            const double ang = -kPi + 2 * kPi * (a + 0.5 * ((b & 1) + 0.5)) / na;
            const Vector3d radial = std::cos(ang) * u + std::sin(ang) * w;
            emit(i, c + h * n + pr.radius * radial, radial);
          }
        }
        break;
      }
      case sdk::PrimitiveKind::Sphere: {
        const Vector3d u = (ev(pr.u) - ev(pr.u).dot(n) * n).norm() > 1e-9
                               ? (ev(pr.u) - ev(pr.u).dot(n) * n).normalized()
                               : perpendicular(n);
        const Vector3d w = n.cross(u);
        const int m = std::max(4, static_cast<int>(std::lround(4 * kPi * pr.radius * pr.radius /
                                                               (spacing * spacing))));
        const double golden = kPi * (3.0 - std::sqrt(5.0));
        for (int k = 0; k < m; ++k) {
          const double z = 1.0 - (2.0 * k + 1.0) / m;
          const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
          const double a = golden * k;
          const Vector3d dir = r * std::cos(a) * u + r * std::sin(a) * w + z * n;
          emit(i, c + pr.radius * dir, dir);
        }
        break;
      }
      default:
        break;
    }
  }
  return out;
}

sdk::Vec3 half_extent(const std::vector<sdk::Primitive>& prims) {
  Vector3d h = Vector3d::Zero();
  for (const auto& p : prims) {
    if (!bounded(p)) continue;
    const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    for (int k = 0; k < 3; ++k) {
      sdk::Vec3 d{0, 0, 0};
      d[k] = 1;
      const double hi = support({p}, I, d);
      d[k] = -1;
      const double lo = support({p}, I, d);
      h[k] = std::max({h[k], hi, lo});
    }
  }
  if (h.norm() == 0) return {0.1, 0.1, 0.1};
  return sv(h);
}

double support(const std::vector<sdk::Primitive>& prims, const double R_in[9],
               const sdk::Vec3& dir_in) {
  const Eigen::Matrix3d R = rot(R_in);
  // dir · (R p) = (Rᵀ dir) · p: work in the object frame.
  const Vector3d d = R.transpose() * ev(dir_in);
  double best = -1e300;
  for (const auto& p : prims) {
    if (!bounded(p)) continue;
    const Vector3d c = ev(p.point), n = ev(p.direction).normalized();
    double s = -1e300;
    switch (p.kind) {
      case sdk::PrimitiveKind::Plane:
        if (is_disc(p)) {
          const Vector3d dp = d - d.dot(n) * n;
          s = c.dot(d) + p.radius * dp.norm();
        } else {
          s = c.dot(d) + p.half_u * std::fabs(ev(p.u).dot(d)) +
              p.half_v * std::fabs(ev(p.v).dot(d));
        }
        break;
      case sdk::PrimitiveKind::Cylinder: {
        const Vector3d dp = d - d.dot(n) * n;
        const double ends = std::max(p.h_min * n.dot(d), p.h_max * n.dot(d));
        s = c.dot(d) + ends + p.radius * dp.norm();
        break;
      }
      case sdk::PrimitiveKind::Sphere:
        s = c.dot(d) + p.radius * d.norm();
        break;
      default:
        break;
    }
    best = std::max(best, s);
  }
  return best;
}

namespace {

// Is the primitive (shape, and colour if asked) invariant under rotation about the line through
// the origin along unit axis a?
bool invariant(const sdk::Primitive& p, const Appearance* look, const Vector3d& a) {
  const Vector3d c = ev(p.point), n = ev(p.direction).normalized();
  const double tol = 1e-6;
  auto on_axis = [&](const Vector3d& x) { return (x - x.dot(a) * a).norm() < tol; };
  auto parallel = [&](const Vector3d& x) { return std::fabs(std::fabs(x.dot(a)) - 1.0) < tol; };
  switch (p.kind) {
    case sdk::PrimitiveKind::Sphere:
      if (!on_axis(c)) return false;
      if (!look || look->texture == TextureKind::Solid) return true;
      // Latitude bands/stripes are invariant about the pole only.
      return parallel(n) && look->axis == 1 &&
             (look->texture == TextureKind::Band || look->texture == TextureKind::Stripes);
    case sdk::PrimitiveKind::Cylinder:
      if (!on_axis(c) || !parallel(n)) return false;
      if (!look || look->texture == TextureKind::Solid) return true;
      return look->axis == 1 &&
             (look->texture == TextureKind::Band || look->texture == TextureKind::Stripes);
    case sdk::PrimitiveKind::Plane: {
      if (!parallel(n)) return false;
      const bool unbounded = p.radius <= 0 && (p.half_u <= 0 || p.half_v <= 0);
      if (!unbounded && !(p.radius > 0 && on_axis(c))) return false;
      return !look || look->texture == TextureKind::Solid;
    }
    default:
      return false;
  }
}

}  // namespace

std::vector<sdk::Vec3> analyse_symmetry(const std::vector<sdk::Primitive>& prims,
                                        const std::vector<Appearance>& appearance,
                                        bool use_appearance) {
  std::vector<sdk::Vec3> out;
  if (prims.empty()) return out;
  auto look = [&](std::size_t i) -> const Appearance* {
    return use_appearance && i < appearance.size() ? &appearance[i] : nullptr;
  };
  // Candidate axes: cylinder axes, disc and plane normals, and for spheres the frame axes.
  std::vector<Vector3d> cand;
  bool spheres_only = true;
  for (const auto& p : prims) {
    if (p.kind != sdk::PrimitiveKind::Sphere) spheres_only = false;
    if (p.kind == sdk::PrimitiveKind::Cylinder || p.kind == sdk::PrimitiveKind::Plane)
      cand.push_back(ev(p.direction).normalized());
  }
  if (spheres_only) {
    // All concentric at the origin with solid colours: every axis. Else the pole, if any.
    bool all = true;
    for (std::size_t i = 0; i < prims.size(); ++i)
      for (int k = 0; k < 3; ++k)
        if (!invariant(prims[i], look(i), Vector3d::Unit(k))) all = false;
    if (all) return {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    for (const auto& p : prims) cand.push_back(ev(p.direction).normalized());
  }
  for (const Vector3d& a0 : cand) {
    Vector3d a = a0;
    // Canonical sign: first non-zero component positive.
    for (int k = 0; k < 3; ++k)
      if (std::fabs(a[k]) > 1e-9) {
        if (a[k] < 0) a = -a;
        break;
      }
    bool dup = false;
    for (const auto& o : out)
      if (std::fabs(std::fabs(ev(o).dot(a)) - 1.0) < 1e-6) dup = true;
    if (dup) continue;
    bool ok = true;
    for (std::size_t i = 0; i < prims.size() && ok; ++i) ok = invariant(prims[i], look(i), a);
    if (ok) out.push_back(sv(a));
  }
  // Two independent continuous rotational symmetries imply all of SO(3) about the origin.
  if (out.size() >= 2) return {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  return out;
}

int find_primitive(const sdk::ObjectModel& model, const std::string& name) {
  for (std::size_t i = 0; i < model.primitives.size(); ++i)
    if (model.primitives[i].name == name) return static_cast<int>(i);
  return -1;
}

sdk::PointCloud thin_surface(const sdk::PointCloud& in, int target_points) {
  const std::size_t n = in.size();
  if (target_points <= 0 || n <= static_cast<std::size_t>(target_points)) return in;
  float lo[3] = {in.xyz[0], in.xyz[1], in.xyz[2]}, hi[3] = {lo[0], lo[1], lo[2]};
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], in.xyz[3 * i + k]);
      hi[k] = std::max(hi[k], in.xyz[3 * i + k]);
    }
  // Per grid cell, the point nearest the cell centre (a real point: its colour and normal kept).
  auto thin = [&](double leaf, std::vector<std::size_t>* keep) {
    std::unordered_map<std::uint64_t, std::pair<std::size_t, double>> cells;
    cells.reserve(2 * static_cast<std::size_t>(target_points));
    for (std::size_t i = 0; i < n; ++i) {
      std::uint64_t key = 0;
      double d2 = 0;
      for (int k = 0; k < 3; ++k) {
        const double g = (in.xyz[3 * i + k] - lo[k]) / leaf;
        const double c = std::floor(g);
        d2 += (g - c - 0.5) * (g - c - 0.5);
        key = key * 2097152u + static_cast<std::uint64_t>(c);
      }
      auto [it, fresh] = cells.emplace(key, std::make_pair(i, d2));
      if (!fresh && d2 < it->second.second) it->second = {i, d2};
    }
    if (keep) {
      keep->clear();
      for (const auto& [key, v] : cells) keep->push_back(v.first);
      std::sort(keep->begin(), keep->end());  // input order: deterministic
    }
    return cells.size();
  };
  // Smallest leaf (bisection) whose cells number at most target_points.
  double a = 1e-5, b = 1e-5;
  for (int k = 0; k < 3; ++k) b = std::max(b, static_cast<double>(hi[k] - lo[k]));
  for (int it = 0; it < 30; ++it) {
    const double m = std::sqrt(a * b);
    if (thin(m, nullptr) > static_cast<std::size_t>(target_points))
      a = m;
    else
      b = m;
  }
  std::vector<std::size_t> keep;
  thin(b, &keep);
  sdk::PointCloud out;
  out.frame_id = in.frame_id;
  out.stamp = in.stamp;
  out.viewpoints = in.viewpoints;
  const bool normals = in.has_normals(), colors = in.has_colors();
  const bool sensors = in.sensor.size() == n;
  out.reserve(keep.size(), normals, colors);
  for (std::size_t i : keep) {
    out.xyz.insert(out.xyz.end(), in.xyz.begin() + 3 * i, in.xyz.begin() + 3 * i + 3);
    if (normals)
      out.normal.insert(out.normal.end(), in.normal.begin() + 3 * i, in.normal.begin() + 3 * i + 3);
    if (colors) out.rgb.insert(out.rgb.end(), in.rgb.begin() + 3 * i, in.rgb.begin() + 3 * i + 3);
    if (sensors) out.sensor.push_back(in.sensor[i]);
  }
  return out;
}

void finalize(Model& model, double spacing, int target_points) {
  auto& obj = model.object;
  model.appearance.resize(obj.primitives.size());
  if (!(spacing > 0)) spacing = auto_spacing(obj.primitives, target_points);
  // At most about kMaxSurfaceSamples points, whatever the object's size or the spacing asked
  // (auto_spacing stops at 5 cm: a cylinder of 86 km radius, or `spacing: 1e-9`, asked for
  // 10^13 and more points, and the load never ended).
  constexpr double kMaxSurfaceSamples = 1e6;
  const double area = surface_area(obj.primitives);
  if (area > 0) spacing = std::max(spacing, std::sqrt(area / kMaxSurfaceSamples));
  if (obj.surface.empty()) obj.surface = sample_surface(obj.primitives, model.appearance, spacing);
  obj.surface.frame_id = "object";
  obj.half_extent = half_extent(obj.primitives);
  if (obj.primitives.empty() && !obj.surface.empty()) {
    sdk::Vec3 h{0, 0, 0};
    for (std::size_t i = 0; i < obj.surface.xyz.size(); ++i)
      h[i % 3] = std::max(h[i % 3], static_cast<double>(std::fabs(obj.surface.xyz[i])));
    obj.half_extent = h;
  }
  if (model.symmetry_rule == "auto")
    obj.symmetry_rotation_axes = analyse_symmetry(obj.primitives, model.appearance, true);
  else if (model.symmetry_rule == "shape")
    obj.symmetry_rotation_axes = analyse_symmetry(obj.primitives, model.appearance, false);
  else if (model.symmetry_rule == "none")
    obj.symmetry_rotation_axes.clear();
}

}  // namespace tpsc::model
