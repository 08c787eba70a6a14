// Analytic ray casting of primitive bodies into pinhole depth cameras, with the sensor noise model.
//
// Per frame every primitive is moved into the world frame; per camera each gets a conservative
// pixel rectangle (projection of its bounding box corners), so a pixel only tests the primitives
// whose rectangle contains it. Rays are r(t) = o + t d with d = R_wc (x, y, 1): t is the camera z.
// Surfaces are one-sided (outward normals): bodies are closed solids.
#include <omp.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "tpsc/synthetic/synthetic.h"

namespace tpsc::synthetic {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

enum Kind : int { kRect, kDisc, kCylinder, kSphere, kInfinitePlane };

struct WorldPrim {
  int kind = kRect;
  Vector3d p, n, u, v;
  double hu = 0, hv = 0, r = 0, hmin = 0, hmax = 0;
  int body = 0;
  sdk::Primitive world;  // for texture coordinates
  const model::Appearance* look = nullptr;
};

struct CamPrim {
  const WorldPrim* w = nullptr;
  Vector3d po;     // p - o
  double npo = 0;  // n · (p - o)
  Vector3d wp;     // cylinder: component of (o - p) perpendicular to the axis; sphere: o - c
  double c = 0;    // cylinder |wp|^2 - r^2, sphere |o - c|^2 - r^2
  int x0 = 0, x1 = -1, y0 = 0, y1 = -1;  // inclusive pixel rectangle
};

Vector3d ev(const sdk::Vec3& v) { return Vector3d(v[0], v[1], v[2]); }

Matrix3d rotation(const sdk::Pose& p) {
  return Eigen::Quaterniond(p.q[3], p.q[0], p.q[1], p.q[2]).normalized().toRotationMatrix();
}

inline std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Approximately standard normal from 64 random bits (Irwin-Hall, 4 uniforms; |x| <= 3.46).
inline double normal_from(std::uint64_t r) {
  const double s = static_cast<double>(r & 0xFFFF) + static_cast<double>((r >> 16) & 0xFFFF) +
                   static_cast<double>((r >> 32) & 0xFFFF) + static_cast<double>(r >> 48);
  return ((s + 2.0) / 65536.0 - 2.0) * 1.7320508075688772;
}
inline double uniform_from(std::uint64_t r) { return static_cast<double>(r >> 11) * 0x1.0p-53; }

std::vector<Vector3d> bound_corners(const WorldPrim& w) {
  std::vector<Vector3d> c;
  auto box = [&](const Vector3d& centre, const Vector3d& a, const Vector3d& b, const Vector3d& e) {
    for (int i = 0; i < 8; ++i)
      c.push_back(centre + ((i & 1) ? a : -a) + ((i & 2) ? b : -b) + ((i & 4) ? e : -e));
  };
  switch (w.kind) {
    case kRect:
      for (int i = 0; i < 4; ++i)
        c.push_back(w.p + ((i & 1) ? w.hu : -w.hu) * w.u + ((i & 2) ? w.hv : -w.hv) * w.v);
      break;
    case kDisc:
      for (int i = 0; i < 4; ++i)
        c.push_back(w.p + ((i & 1) ? w.r : -w.r) * w.u + ((i & 2) ? w.r : -w.r) * w.v);
      break;
    case kCylinder: {
      const Vector3d mid = w.p + 0.5 * (w.hmin + w.hmax) * w.n;
      box(mid, w.r * w.u, w.r * w.v, 0.5 * (w.hmax - w.hmin) * w.n);
      break;
    }
    case kSphere:
      box(w.p, w.r * Vector3d::UnitX(), w.r * Vector3d::UnitY(), w.r * Vector3d::UnitZ());
      break;
    default:
      break;
  }
  return c;
}

void perpendicular_frame(WorldPrim& w) {
  Vector3d u = w.u - w.u.dot(w.n) * w.n;
  if (u.norm() < 1e-9) u = (std::fabs(w.n.x()) < 0.9 ? Vector3d::UnitX() : Vector3d::UnitY());
  u = (u - u.dot(w.n) * w.n).normalized();
  w.u = u;
  w.v = w.n.cross(u);
}

std::vector<WorldPrim> world_prims(const std::vector<Body>& bodies) {
  std::vector<WorldPrim> out;
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    const Body& body = bodies[b];
    if (!body.visible) continue;
    for (std::size_t i = 0; i < body.primitives.size(); ++i) {
      const sdk::Primitive& pr = body.primitives[i];
      WorldPrim w;
      w.world = model::transform(pr, body.world_from_body);
      w.p = ev(w.world.point);
      w.n = ev(w.world.direction).normalized();
      w.u = ev(w.world.u);
      w.v = ev(w.world.v);
      w.r = pr.radius;
      w.hmin = pr.h_min;
      w.hmax = pr.h_max;
      w.hu = pr.half_u;
      w.hv = pr.half_v;
      w.body = static_cast<int>(b);
      w.look = i < body.appearance.size() ? &body.appearance[i] : nullptr;
      switch (pr.kind) {
        case sdk::PrimitiveKind::Plane:
          if (pr.radius > 0) {
            w.kind = kDisc;
          } else if (pr.half_u > 0 && pr.half_v > 0) {
            w.kind = kRect;
          } else {
            w.kind = kInfinitePlane;
          }
          // Re-orthonormalise u, v within the plane (rect/disc tests rely on it).
          if (w.kind != kRect) perpendicular_frame(w);
          break;
        case sdk::PrimitiveKind::Cylinder:
          if (!(pr.h_max > pr.h_min) || !(pr.radius > 0)) continue;  // unbounded: not rendered
          w.kind = kCylinder;
          perpendicular_frame(w);
          break;
        case sdk::PrimitiveKind::Sphere:
          if (!(pr.radius > 0)) continue;
          w.kind = kSphere;
          perpendicular_frame(w);
          break;
        default:
          continue;
      }
      if (w.kind == kRect && std::max(w.hu, w.hv) > 4 * std::min(w.hu, w.hv) &&
          std::max(w.hu, w.hv) > 0.1) {
        // Long thin faces (table edges) are split along their long side into near-square tiles
        // that partition the face, so their pixel rectangles stay tight. Texture coordinates still
        // come from the whole face (w.world).
        const bool along_u = w.hu > w.hv;
        const double longer = along_u ? w.hu : w.hv, shorter = along_u ? w.hv : w.hu;
        const int k = std::min(64, static_cast<int>(std::ceil(longer / (2 * shorter))));
        const Vector3d axis = along_u ? w.u : w.v;
        for (int j = 0; j < k; ++j) {
          WorldPrim t = w;
          const double half = longer / k;
          (along_u ? t.hu : t.hv) = half;
          t.p = w.p + (-longer + (2 * j + 1) * half) * axis;
          out.push_back(t);
        }
        continue;
      }
      out.push_back(std::move(w));
    }
  }
  return out;
}

struct CameraSetup {
  Vector3d o;
  Matrix3d R;  // world_from_camera rotation
  sdk::CameraIntrinsics K;
  std::vector<CamPrim> prims;
  std::vector<std::vector<int>> rows;  // per rendered row: indices of prims whose rect covers it
};

CameraSetup setup_camera(const sdk::Camera& cam, const std::vector<WorldPrim>& prims, int stride,
                         double jitter_px) {
  CameraSetup s;
  s.o = ev(cam.world_from_camera.t);
  s.R = rotation(cam.world_from_camera);
  s.K = cam.intrinsics;
  const Matrix3d Rt = s.R.transpose();
  const int W = s.K.width, H = s.K.height;
  for (const WorldPrim& w : prims) {
    CamPrim c;
    c.w = &w;
    c.po = w.p - s.o;
    c.npo = w.n.dot(c.po);
    if (w.kind == kCylinder) {
      const Vector3d op = s.o - w.p;
      c.wp = op - op.dot(w.n) * w.n;
      c.c = c.wp.squaredNorm() - w.r * w.r;
      if (c.c <= 0) continue;  // camera inside the infinite cylinder: the outer mantle faces away
    } else if (w.kind == kSphere) {
      c.wp = s.o - w.p;
      c.c = c.wp.squaredNorm() - w.r * w.r;
      if (c.c <= 0) continue;
    } else {
      if (c.npo >= 0) continue;  // camera behind (or on) the plane: one-sided, never visible
    }
    // Pixel rectangle.
    if (w.kind == kInfinitePlane) {
      c.x0 = 0, c.x1 = W - 1, c.y0 = 0, c.y1 = H - 1;
    } else {
      double umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
      bool behind = true, crosses = false;
      for (const Vector3d& q : bound_corners(w)) {
        const Vector3d pc = Rt * (q - s.o);
        if (pc.z() > 1e-3) {
          behind = false;
          const double u = s.K.fx * pc.x() / pc.z() + s.K.cx, v = s.K.fy * pc.y() / pc.z() + s.K.cy;
          umin = std::min(umin, u), umax = std::max(umax, u);
          vmin = std::min(vmin, v), vmax = std::max(vmax, v);
        } else {
          crosses = true;
        }
      }
      if (behind) continue;
      if (crosses) {
        umin = vmin = -1e9;
        umax = vmax = 1e9;
      }
      // Margin for rounding and the lateral jitter (5 sigma).
      const double m = 3.0 + 5.0 * jitter_px;
      c.x0 = static_cast<int>(std::max(0.0, std::floor(umin - m)));
      c.x1 = static_cast<int>(std::min(W - 1.0, std::ceil(umax + m)));
      c.y0 = static_cast<int>(std::max(0.0, std::floor(vmin - m)));
      c.y1 = static_cast<int>(std::min(H - 1.0, std::ceil(vmax + m)));
      if (c.x0 > c.x1 || c.y0 > c.y1) continue;
    }
    s.prims.push_back(c);
  }
  // Nearest first, so that farther surfaces are rejected by depth early; unbounded planes last.
  std::stable_sort(s.prims.begin(), s.prims.end(), [](const CamPrim& a, const CamPrim& b) {
    const double da = a.w->kind == kInfinitePlane ? 1e300 : a.po.squaredNorm();
    const double db = b.w->kind == kInfinitePlane ? 1e300 : b.po.squaredNorm();
    return da < db;
  });
  const int rows = (H + stride - 1) / stride;
  s.rows.resize(rows);
  for (int r = 0; r < rows; ++r) {
    const int y = r * stride;
    for (std::size_t i = 0; i < s.prims.size(); ++i)
      if (y >= s.prims[i].y0 && y <= s.prims[i].y1) s.rows[r].push_back(static_cast<int>(i));
  }
  return s;
}

// Nearest hit along d (t = camera depth). Returns the CamPrim index or -1; t and the hit normal.
inline int cast(const CameraSetup& s, const std::vector<int>& cand, int x, const Vector3d& d,
                double& t_best, Vector3d& n_best) {
  int best = -1;
  t_best = std::numeric_limits<double>::infinity();
  for (int idx : cand) {
    const CamPrim& c = s.prims[idx];
    if (x < c.x0 || x > c.x1) continue;
    const WorldPrim& w = *c.w;
    switch (w.kind) {
      case kRect:
      case kDisc:
      case kInfinitePlane: {
        const double den = w.n.dot(d);
        if (den >= -1e-12) break;
        const double t = c.npo / den;
        if (t <= 0 || t >= t_best) break;
        if (w.kind != kInfinitePlane) {
          const Vector3d q = t * d - c.po;
          const double a = q.dot(w.u), b = q.dot(w.v);
          if (w.kind == kRect) {
            if (std::fabs(a) > w.hu || std::fabs(b) > w.hv) break;
          } else if (a * a + b * b > w.r * w.r) {
            break;
          }
        }
        t_best = t;
        n_best = w.n;
        best = idx;
        break;
      }
      case kCylinder: {
        const double da = d.dot(w.n);
        const Vector3d dp = d - da * w.n;
        const double A = dp.squaredNorm();
        if (A < 1e-18) break;
        const double B = dp.dot(c.wp);  // half of the usual B
        const double disc = B * B - A * c.c;
        if (disc < 0) break;
        const double t = (-B - std::sqrt(disc)) / A;
        if (t <= 0 || t >= t_best) break;
        // Height along the axis: (o - p + t d)·n
        const double h = -c.po.dot(w.n) + t * da;
        if (h < w.hmin || h > w.hmax) break;
        t_best = t;
        n_best = (c.wp + t * dp) / w.r;
        best = idx;
        break;
      }
      case kSphere: {
        const double A = d.squaredNorm();
        const double B = d.dot(c.wp);
        const double disc = B * B - A * c.c;
        if (disc < 0) break;
        const double t = (-B - std::sqrt(disc)) / A;
        if (t <= 0 || t >= t_best) break;
        t_best = t;
        n_best = (c.wp + t * d) / w.r;
        best = idx;
        break;
      }
      default:
        break;
    }
  }
  return best;
}

struct Pixel {
  float z;  // 0 = no return
  std::uint8_t rgb[3];
  std::int32_t label;
};

// The sensor noise of a frame's pixels, scaled by NoiseModel::scale (all 0 without noise).
struct PixelNoise {
  double dropout, lateral, axial, quantization, cos_graze, min_range, max_range;
};

PixelNoise pixel_noise(const NoiseModel& nm) {
  const bool noisy = nm.scale > 0;
  PixelNoise p;
  p.dropout = noisy ? nm.dropout * nm.scale : 0.0;
  p.lateral = noisy ? nm.lateral_px * nm.scale : 0.0;
  p.axial = noisy ? nm.axial * nm.scale : 0.0;
  p.quantization = noisy ? nm.quantization : 0.0;
  p.cos_graze = nm.grazing_deg >= 90 ? -1.0 : std::cos(nm.grazing_deg * M_PI / 180.0);
  p.min_range = nm.min_range;
  p.max_range = nm.max_range;
  return p;
}

// Lambert shading from an overhead light.
struct Lighting {
  Vector3d light = Vector3d(0.3, 0.2, 1.0).normalized();
  double amount = 0;
};

// The rendered (strided) grid of every camera, its rows counted through all cameras.
struct RenderGrid {
  std::vector<int> cols, rows, row_offset;  // row_offset[c]: camera c's first global row

  RenderGrid(const std::vector<CameraSetup>& setups, int stride)
      : cols(setups.size()), rows(setups.size()), row_offset(setups.size() + 1, 0) {
    for (std::size_t c = 0; c < setups.size(); ++c) {
      cols[c] = (setups[c].K.width + stride - 1) / stride;
      rows[c] = (setups[c].K.height + stride - 1) / stride;
      row_offset[c + 1] = row_offset[c] + rows[c];
    }
  }
  int cameras() const { return static_cast<int>(cols.size()); }
  int total_rows() const { return row_offset.back(); }
  std::size_t pixels(int c) const { return static_cast<std::size_t>(cols[c]) * rows[c]; }
  int camera_of(int global_row) const {
    int c = 0;
    while (global_row >= row_offset[c + 1]) ++c;
    return c;
  }
};

// Per camera, a pixel buffer of the rendered grid: scratch reused across calls (per calling
// thread); Pixel is trivial, so no zero-fill.
std::vector<Pixel*> pixel_buffers(const RenderGrid& grid) {
  struct Scratch {
    std::unique_ptr<Pixel[]> data;
    std::size_t size = 0;
  };
  static thread_local std::vector<Scratch> scratch;
  const int ncam = grid.cameras();
  if (scratch.size() < static_cast<std::size_t>(ncam)) scratch.resize(ncam);
  std::vector<Pixel*> buf(ncam);
  for (int c = 0; c < ncam; ++c) {
    const std::size_t n = grid.pixels(c);
    if (scratch[c].size < n) {
      scratch[c].data.reset(new Pixel[n]);
      scratch[c].size = n;
    }
    buf[c] = scratch[c].data.get();
  }
  return buf;
}

// One pixel's return: the nearest hit of the (jittered) ray through (x, yv), its noisy depth and
// shaded colour; px.z stays 0 without one. pk: the pixel's random key.
inline void cast_pixel(const CameraSetup& s, const std::vector<int>& cand, int x, double yv,
                       std::uint64_t pk, const PixelNoise& nz, const Lighting& lit, Pixel& px) {
  px.z = 0;
  px.label = -1;
  if (nz.dropout > 0 && uniform_from(mix64(pk)) < nz.dropout) return;
  double u = x, v = yv;
  if (nz.lateral > 0) {
    u += nz.lateral * normal_from(mix64(pk + 0x9E3779B97F4A7C15ull));
    v += nz.lateral * normal_from(mix64(pk + 2 * 0x9E3779B97F4A7C15ull));
  }
  const Vector3d dc((u - s.K.cx) / s.K.fx, (v - s.K.cy) / s.K.fy, 1.0);
  const Vector3d d = s.R * dc;
  double t;
  Vector3d n;
  const int hit = cast(s, cand, x, d, t, n);
  if (hit < 0) return;
  if (nz.cos_graze > 0) {  // incidence > grazing_deg  <=>  cos(incidence) < cos_graze
    const double nd = -n.dot(d);
    if (nd < 0 || nd * nd < nz.cos_graze * nz.cos_graze * d.squaredNorm()) return;
  }
  double z = t;
  if (nz.axial > 0)
    z += nz.axial * NoiseModel::axial_sigma(t) * normal_from(mix64(pk + 3 * 0x9E3779B97F4A7C15ull));
  if (nz.quantization > 0)
    z = static_cast<double>(static_cast<std::int64_t>(z / nz.quantization + 0.5)) * nz.quantization;
  if (z < nz.min_range || z > nz.max_range) return;
  const WorldPrim& w = *s.prims[hit].w;
  model::Rgb col = w.look ? w.look->color : model::Rgb{};
  if (w.look && w.look->texture != model::TextureKind::Solid) {
    const Vector3d q = s.o + t * d;
    col = model::shade(*w.look, w.world, {q.x(), q.y(), q.z()});
  }
  const double f = (1.0 - lit.amount) + lit.amount * std::max(0.0, n.dot(lit.light));
  px.z = static_cast<float>(z);
  px.rgb[0] = static_cast<std::uint8_t>(col.r * f + 0.5);
  px.rgb[1] = static_cast<std::uint8_t>(col.g * f + 0.5);
  px.rgb[2] = static_cast<std::uint8_t>(col.b * f + 0.5);
  px.label = w.body;
}

// Casts rendered row r of camera c into `out`; returns its number of returns.
std::size_t cast_row(const CameraSetup& s, int c, int r, int cols, int stride,
                     std::uint64_t frame_key, const PixelNoise& nz, const Lighting& lit,
                     Pixel* out) {
  const std::vector<int>& cand = s.rows[r];
  const double yv = r * stride;
  const std::uint64_t row_key = mix64(frame_key ^ mix64((static_cast<std::uint64_t>(c) << 32) | r));
  std::size_t valid = 0;
  for (int k = 0; k < cols; ++k) {
    const int x = k * stride;
    const std::uint64_t pk = row_key + 4ull * static_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ull;
    cast_pixel(s, cand, x, yv, pk, nz, lit, out[k]);
    valid += out[k].z > 0;  // the compaction's test
  }
  return valid;
}

// Sizes each view for its returns and turns row_count (returns per global row) into each row's
// first output index within its camera.
void size_views(const std::vector<sdk::Camera>& cameras, const RenderGrid& grid,
                std::vector<std::size_t>& row_count, std::vector<sdk::PointCloud>& views,
                std::vector<std::vector<std::int32_t>>* labels) {
  for (int c = 0; c < grid.cameras(); ++c) {
    sdk::PointCloud& pc = views[c];
    pc.frame_id = cameras[c].name;
    // No clear() before the resize below: every element up to the new size is overwritten, and a
    // recycled frame buffer then keeps its values instead of being zero-filled (~5 MB).
    pc.normal.clear();
    pc.sensor.clear();
    pc.viewpoints = {{0.f, 0.f, 0.f}};
    std::size_t n = 0;
    for (int gr = grid.row_offset[c]; gr < grid.row_offset[c + 1]; ++gr) {
      const std::size_t k = row_count[gr];
      row_count[gr] = n;  // now: the row's first output index
      n += k;
    }
    pc.xyz.resize(3 * n);
    pc.rgb.resize(3 * n);
    if (labels) (*labels)[c].resize(n);
  }
}

// Writes the returns of rendered row r (camera frame points) from output index `first` on.
void write_row(const CameraSetup& s, const Pixel* row, int cols, int stride, int r,
               std::size_t first, sdk::PointCloud& pc, std::vector<std::int32_t>* lab) {
  float* xyz = pc.xyz.data();
  std::uint8_t* rgb = pc.rgb.data();
  const double yv = r * stride;
  const double yn = (yv - s.K.cy) / s.K.fy;
  std::size_t i = first;
  for (int k = 0; k < cols; ++k) {
    const Pixel& p = row[k];
    if (!(p.z > 0)) continue;
    const double xn = (k * stride - s.K.cx) / s.K.fx;
    xyz[3 * i] = static_cast<float>(xn * p.z);
    xyz[3 * i + 1] = static_cast<float>(yn * p.z);
    xyz[3 * i + 2] = p.z;
    rgb[3 * i] = p.rgb[0];
    rgb[3 * i + 1] = p.rgb[1];
    rgb[3 * i + 2] = p.rgb[2];
    if (lab) (*lab)[i] = p.label;
    ++i;
  }
}

}  // namespace

sdk::Pose look_at(const sdk::Vec3& position, const sdk::Vec3& target) {
  const Vector3d o = ev(position);
  const Vector3d z = (ev(target) - o).normalized();
  Vector3d x = z.cross(Vector3d::UnitZ());
  if (x.norm() < 1e-9) x = Vector3d::UnitX();
  x.normalize();
  const Vector3d y = z.cross(x);
  Matrix3d R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  const Eigen::Quaterniond q(R);
  sdk::Pose p;
  p.t = position;
  p.q = {q.x(), q.y(), q.z(), q.w()};
  return p;
}

void render(const std::vector<Body>& bodies, const std::vector<sdk::Camera>& cameras,
            const RenderOptions& opt, std::uint64_t seed, std::uint32_t frame,
            std::vector<sdk::PointCloud>& views, std::vector<std::vector<std::int32_t>>* labels) {
  const int stride = std::max(1, opt.stride);
  const std::vector<WorldPrim> prims = world_prims(bodies);
  std::vector<CameraSetup> setups;
  setups.reserve(cameras.size());
  const double jitter = opt.noise.scale > 0 ? opt.noise.lateral_px * opt.noise.scale : 0.0;
  for (const auto& cam : cameras) setups.push_back(setup_camera(cam, prims, stride, jitter));
  const PixelNoise noise = pixel_noise(opt.noise);
  Lighting lit;
  lit.amount = std::clamp(opt.shading, 0.0, 1.0);

  // Dense per-camera buffers of the rendered (strided) grid, filled in parallel, compacted in
  // order.
  const RenderGrid grid(setups, stride);
  const std::vector<Pixel*> buf = pixel_buffers(grid);
  const std::uint64_t frame_key =
      mix64(seed * 0x9E3779B97F4A7C15ull + 0x5EED) ^ mix64(frame + 1ull);
  const int total_rows = grid.total_rows();
  // Returns per rendered row (counted while casting), then each row's first output index within
  // its camera: the compaction writes rows in parallel, in row order, as a serial pass would.
  std::vector<std::size_t> row_count(static_cast<std::size_t>(total_rows) + 1, 0);
  views.resize(grid.cameras());
  if (labels) labels->resize(grid.cameras());
  // One parallel region per frame (casting, then compaction per camera), and none for small
  // frames: on a busy machine every region costs a thread wake-up.
  std::size_t rays = 0;
  for (int c = 0; c < grid.cameras(); ++c) rays += grid.pixels(c);
  const int threads = opt.threads > 0 ? opt.threads : omp_get_max_threads();
#pragma omp parallel if (rays > 60000) num_threads(threads)
  {
#pragma omp for schedule(dynamic, 8)
    for (int gr = 0; gr < total_rows; ++gr) {
      const int c = grid.camera_of(gr);
      const int r = gr - grid.row_offset[c];
      row_count[gr] = cast_row(setups[c], c, r, grid.cols[c], stride, frame_key, noise, lit,
                               &buf[c][static_cast<std::size_t>(r) * grid.cols[c]]);
    }

#pragma omp single
    size_views(cameras, grid, row_count, views, labels);
    // implicit barrier: offsets and sizes are set

#pragma omp for schedule(static)
    for (int gr = 0; gr < total_rows; ++gr) {
      const int c = grid.camera_of(gr);
      const int r = gr - grid.row_offset[c];
      write_row(setups[c], &buf[c][static_cast<std::size_t>(r) * grid.cols[c]], grid.cols[c],
                stride, r, row_count[gr], views[c], labels ? &(*labels)[c] : nullptr);
    }
  }  // omp parallel
}

}  // namespace tpsc::synthetic
