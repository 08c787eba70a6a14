// Hypothesis verification (docs/detection.md, "Verification").
#include "tpsc/detection/verify.h"

#include <omp.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <utility>

namespace tpsc::detection {
namespace {

constexpr double kPi = 3.14159265358979323846;
// Score by which a turned pose must beat the refined one (rank()): the colour term alone separates
// a flipped box by ~0.1; noise between two equally good poses stays below 0.005.
constexpr double kTurnMargin = 0.02;

Eigen::Isometry3d iso(const sdk::Pose& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(p.q[3], p.q[0], p.q[1], p.q[2]).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.t[0], p.t[1], p.t[2]);
  return T;
}

sdk::Pose pose(const Eigen::Isometry3d& T) {
  Eigen::Quaterniond q(T.linear());
  q.normalize();
  sdk::Pose p;
  p.t = {T.translation().x(), T.translation().y(), T.translation().z()};
  p.q = {q.x(), q.y(), q.z(), q.w()};
  return p;
}

// A hashed voxel grid over the scene's points (copied in cell order).
struct Grid {
  float cell = 0.01f;
  std::vector<Eigen::Vector3f> p, n;
  std::vector<std::array<std::uint8_t, 3>> rgb;
  bool normals = false, colors = false;
  std::vector<std::uint64_t> keys;  // table: key or kEmpty
  std::vector<std::uint32_t> start, count;
  std::uint64_t mask = 0;
  static constexpr std::uint64_t kEmpty = ~std::uint64_t{0};

  static std::uint64_t pack(int x, int y, int z) {
    const auto b = [](int v) { return static_cast<std::uint64_t>(v + (1 << 20)) & 0x1FFFFF; };
    return b(x) | (b(y) << 21) | (b(z) << 42);
  }
  static std::uint64_t hash(std::uint64_t k) { return (k * 0x9E3779B97F4A7C15ull) >> 20; }
  int coord(float v) const { return static_cast<int>(std::floor(v / cell)); }

  void build(const sdk::PointCloud& s, float cell_size) {
    cell = cell_size;
    const std::size_t m = s.size();
    normals = s.has_normals();
    colors = s.has_colors();
    std::vector<std::pair<std::uint64_t, std::uint32_t>> order;
    order.reserve(m);
    for (std::size_t i = 0; i < m; ++i) {
      const float x = s.xyz[3 * i], y = s.xyz[3 * i + 1], z = s.xyz[3 * i + 2];
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) continue;
      order.emplace_back(pack(coord(x), coord(y), coord(z)), static_cast<std::uint32_t>(i));
    }
    std::sort(order.begin(), order.end());
    p.resize(order.size());
    n.assign(normals ? order.size() : 0, Eigen::Vector3f::Zero());
    rgb.assign(colors ? order.size() : 0, {0, 0, 0});
    std::size_t runs = 0;
    for (std::size_t j = 0; j < order.size(); ++j) {
      const std::uint32_t i = order[j].second;
      p[j] = Eigen::Vector3f(s.xyz[3 * i], s.xyz[3 * i + 1], s.xyz[3 * i + 2]);
      if (normals)
        n[j] = Eigen::Vector3f(s.normal[3 * i], s.normal[3 * i + 1], s.normal[3 * i + 2]);
      if (colors) rgb[j] = {s.rgb[3 * i], s.rgb[3 * i + 1], s.rgb[3 * i + 2]};
      if (j == 0 || order[j].first != order[j - 1].first) ++runs;
    }
    std::size_t size = 16;
    while (size < 2 * runs) size <<= 1;
    mask = size - 1;
    keys.assign(size, kEmpty);
    start.assign(size, 0);
    count.assign(size, 0);
    for (std::size_t j = 0; j < order.size();) {
      std::size_t e = j;
      while (e < order.size() && order[e].first == order[j].first) ++e;
      std::uint64_t h = hash(order[j].first) & mask;
      while (keys[h] != kEmpty) h = (h + 1) & mask;
      keys[h] = order[j].first;
      start[h] = static_cast<std::uint32_t>(j);
      count[h] = static_cast<std::uint32_t>(e - j);
      j = e;
    }
  }
  // The point range of a cell, or count 0.
  std::pair<std::uint32_t, std::uint32_t> find(int x, int y, int z) const {
    if (keys.empty()) return {0, 0};
    const std::uint64_t k = pack(x, y, z);
    std::uint64_t h = hash(k) & mask;
    while (keys[h] != kEmpty) {
      if (keys[h] == k) return {start[h], count[h]};
      h = (h + 1) & mask;
    }
    return {0, 0};
  }
  // Calls f(index, squared distance) for every point within r of q; f returns false to stop.
  template <class F>
  void within(const Eigen::Vector3f& q, float r, F f) const {
    const int x0 = coord(q.x() - r), x1 = coord(q.x() + r);
    const int y0 = coord(q.y() - r), y1 = coord(q.y() + r);
    const int z0 = coord(q.z() - r), z1 = coord(q.z() + r);
    const float r2 = r * r;
    for (int x = x0; x <= x1; ++x)
      for (int y = y0; y <= y1; ++y)
        for (int z = z0; z <= z1; ++z) {
          const auto [s, c] = find(x, y, z);
          for (std::uint32_t j = s; j < s + c; ++j) {
            const float d2 = (p[j] - q).squaredNorm();
            if (d2 <= r2 && !f(j, d2)) return;
          }
        }
  }
};

// Every proper rotation with entries in {-1, 0, 1} (the cube's 24) but the identity that maps
// the points' bounding box onto itself (sides equal within 5 mm or 5 %), about the box centre.
std::vector<Eigen::Isometry3d> box_turns(const std::vector<Eigen::Vector3f>& points) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::max()), hi = -lo;
  for (const auto& p : points) {
    lo = lo.cwiseMin(p.cast<double>());
    hi = hi.cwiseMax(p.cast<double>());
  }
  const Eigen::Vector3d c = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
  const double tol = std::max(0.005, 0.05 * half.maxCoeff());
  std::vector<Eigen::Isometry3d> out;
  const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (const auto& pm : perms) {
    for (int signs = 0; signs < 8; ++signs) {
      Eigen::Matrix3d R = Eigen::Matrix3d::Zero();
      for (int r = 0; r < 3; ++r) R(r, pm[r]) = (signs >> r) & 1 ? -1.0 : 1.0;
      if (R.determinant() < 0 || R.isIdentity()) continue;
      if (((R.cwiseAbs() * half) - half).cwiseAbs().maxCoeff() > tol) continue;
      Eigen::Isometry3d F = Eigen::Isometry3d::Identity();
      F.linear() = R;
      F.translation() = c - R * c;
      out.push_back(F);
    }
  }
  return out;
}

}  // namespace

void pose_error(const sdk::Pose& a, const sdk::Pose& b, const std::vector<sdk::Vec3>& symmetry_axes,
                double* translation, double* rotation) {
  const Eigen::Isometry3d A = iso(a), B = iso(b);
  if (translation) *translation = (A.translation() - B.translation()).norm();
  if (!rotation) return;
  if (symmetry_axes.size() >= 2) {
    *rotation = 0.0;
  } else if (symmetry_axes.size() == 1) {
    Eigen::Vector3d ax(symmetry_axes[0][0], symmetry_axes[0][1], symmetry_axes[0][2]);
    ax.normalize();
    const double c = std::clamp((A.linear() * ax).dot(B.linear() * ax), -1.0, 1.0);
    *rotation = std::acos(c);
  } else {
    *rotation = Eigen::AngleAxisd(A.linear().transpose() * B.linear()).angle();
  }
}

struct Verifier::Impl {
  bool has_model = false;
  sdk::ObjectModel model;
  std::vector<Eigen::Vector3f> mp, mn;  // thinned surface, object frame
  std::vector<std::array<std::uint8_t, 3>> mrgb;
  bool model_normals = false, model_colors = false;
  // The rotations of the model's bounding box onto itself (object frame, about the box centre):
  // half turns about its axes, and quarter turns where two sides are equal (a square carton, a
  // cube). Geometry alone (features, faces) cannot tell such a turn from the true pose of a box or
  // a can; the colours can.
  std::vector<Eigen::Isometry3d> box_turns;
  Grid grid;
  std::vector<Eigen::Vector3f> viewpoints;
  bool has_scene = false;

  // Visible model points of a pose: world position, world normal, the viewpoint's ray direction.
  struct Visible {
    Eigen::Vector3f p, n, ray;
    std::uint32_t m;
  };
  void visible(const Eigen::Isometry3d& T, std::vector<Visible>& out, int stride = 1) const {
    out.clear();
    const Eigen::Matrix3f R = T.linear().cast<float>();
    const Eigen::Vector3f t = T.translation().cast<float>();
    const std::size_t step = static_cast<std::size_t>(std::max(1, stride));
    for (std::size_t i = 0; i < mp.size(); i += step) {
      const Eigen::Vector3f p = R * mp[i] + t;
      const Eigen::Vector3f n =
          model_normals ? Eigen::Vector3f(R * mn[i]) : Eigen::Vector3f::Zero();
      for (const auto& v : viewpoints) {
        const Eigen::Vector3f to = v - p;
        if (!model_normals || n.dot(to) > 0.0f) {
          const float len = to.norm();
          out.push_back({p, n, len > 0 ? Eigen::Vector3f(-to / len) : Eigen::Vector3f::Zero(),
                         static_cast<std::uint32_t>(i)});
          break;
        }
      }
    }
  }
};

Verifier::Verifier(VerifyOptions o) : options_(o), impl_(std::make_unique<Impl>()) {
  if (!(o.inlier_radius > 0) || !std::isfinite(o.inlier_radius))
    throw std::invalid_argument("verifier: inlier_radius must be > 0");
  if (!(o.max_normal_angle_deg > 0 && o.max_normal_angle_deg <= 180))
    throw std::invalid_argument("verifier: max_normal_angle_deg must be in (0, 180]");
  if (o.refine_iterations < 0)
    throw std::invalid_argument("verifier: refine_iterations must be >= 0");
  if (o.max_model_points < 10) throw std::invalid_argument("verifier: max_model_points < 10");
}
Verifier::~Verifier() = default;
Verifier::Verifier(const Verifier& o)
    : options_(o.options_), impl_(std::make_unique<Impl>(*o.impl_)) {}
Verifier& Verifier::operator=(const Verifier& o) {
  if (this != &o) {
    options_ = o.options_;
    impl_ = std::make_unique<Impl>(*o.impl_);
  }
  return *this;
}

const sdk::ObjectModel& Verifier::model() const { return impl_->model; }
bool Verifier::has_model() const { return impl_->has_model; }
std::size_t Verifier::scene_points() const { return impl_->grid.p.size(); }

void Verifier::set_model(const sdk::ObjectModel& model) {
  Impl& m = *impl_;
  m.model = model;
  m.mp.clear();
  m.mn.clear();
  m.mrgb.clear();
  const sdk::PointCloud& s = model.surface;
  const std::size_t n = s.size();
  m.model_normals = s.has_normals();
  m.model_colors = s.has_colors();
  const std::size_t keep =
      std::min<std::size_t>(n, static_cast<std::size_t>(options_.max_model_points));
  for (std::size_t j = 0; j < keep; ++j) {
    // Evenly spaced through the sample (samples are written face by face / scan order).
    const std::size_t i = keep == n ? j : (j * n) / keep;
    m.mp.emplace_back(s.xyz[3 * i], s.xyz[3 * i + 1], s.xyz[3 * i + 2]);
    if (m.model_normals) {
      Eigen::Vector3f nn(s.normal[3 * i], s.normal[3 * i + 1], s.normal[3 * i + 2]);
      const float l = nn.norm();
      m.mn.push_back(l > 0 ? Eigen::Vector3f(nn / l) : nn);
    }
    if (m.model_colors) m.mrgb.push_back({s.rgb[3 * i], s.rgb[3 * i + 1], s.rgb[3 * i + 2]});
  }
  m.has_model = !m.mp.empty();
  m.box_turns.clear();
  if (m.has_model && m.model_colors) m.box_turns = box_turns(m.mp);
}

void Verifier::set_scene(const sdk::PointCloud& scene) {
  Impl& m = *impl_;
  // Cells of the ICP start radius: every query scans at most 2-3 cells per axis.
  m.grid.build(scene, static_cast<float>(options_.inlier_radius *
                                         std::max(1.0, options_.refine_start_radius_factor)));
  m.viewpoints.clear();
  for (const auto& v : scene.viewpoints) m.viewpoints.emplace_back(v[0], v[1], v[2]);
  if (m.viewpoints.empty()) m.viewpoints.emplace_back(0.0f, 0.0f, 0.0f);
  m.has_scene = true;
}

Verifier::Evaluation Verifier::evaluate(const sdk::Pose& world_from_object, int stride) const {
  const Impl& m = *impl_;
  Evaluation e;
  if (!m.has_model || !m.has_scene || m.grid.p.empty()) return e;
  thread_local std::vector<Impl::Visible> vis;
  m.visible(iso(world_from_object), vis, stride);
  const float r = static_cast<float>(options_.inlier_radius);
  const float cmin = static_cast<float>(std::cos(options_.max_normal_angle_deg * kPi / 180.0));
  const bool use_n = m.model_normals && m.grid.normals;
  const bool use_c = m.model_colors && m.grid.colors && options_.color_weight > 0;
  const float c2 = static_cast<float>(options_.max_color_distance * options_.max_color_distance);
  int color_ok = 0;
  for (const auto& v : vis) {
    bool hit = false, col = false;
    m.grid.within(v.p, r, [&](std::uint32_t j, float) {
      if (use_n && m.grid.n[j].dot(v.n) < cmin) return true;
      hit = true;
      if (use_c) {
        const auto& a = m.grid.rgb[j];
        const auto& b = m.mrgb[v.m];
        const float dr = float(a[0]) - float(b[0]), dg = float(a[1]) - float(b[1]),
                    db = float(a[2]) - float(b[2]);
        if (dr * dr + dg * dg + db * db <= c2) col = true;
      }
      return use_c && !col;
    });
    if (hit) {
      ++e.matched;
      if (col) ++color_ok;
      continue;
    }
    // Seen through: a scene point on the viewing ray 1..4 inlier radii behind the surface.
    if (options_.free_space_weight > 0) {
      bool through = false;
      const Eigen::Vector3f q = v.p + v.ray * (2.5f * r);
      m.grid.within(q, 1.5f * r, [&](std::uint32_t, float) {
        through = true;
        return false;
      });
      if (through) ++e.violations;
    }
  }
  e.visible = static_cast<int>(vis.size());
  if (e.visible == 0) return e;
  e.inlier_share = static_cast<double>(e.matched) / e.visible;
  const double total = static_cast<double>((m.mp.size() + std::max(1, stride) - 1) /
                                           static_cast<std::size_t>(std::max(1, stride)));
  const double denom = std::max<double>(e.visible, options_.min_visible_share * total);
  const double geo = std::max(0.0, (e.matched - options_.free_space_weight * e.violations) / denom);
  double s = geo;
  if (use_c) {
    const double cs = std::max(0.0, (color_ok - options_.free_space_weight * e.violations) / denom);
    s = (1.0 - options_.color_weight) * geo + options_.color_weight * cs;
  }
  e.score = std::clamp(s, 0.0, 1.0);
  return e;
}

double Verifier::inlier_share(const sdk::Pose& world_from_object, int* visible) const {
  const Evaluation e = evaluate(world_from_object);
  if (visible) *visible = e.visible;
  return e.inlier_share;
}

double Verifier::score(const sdk::Pose& world_from_object) const {
  return evaluate(world_from_object).score;
}

sdk::Pose Verifier::refine(const sdk::Pose& world_from_object) const {
  const Impl& m = *impl_;
  if (!m.has_model || !m.has_scene || m.grid.p.empty() || options_.refine_iterations == 0)
    return world_from_object;
  Eigen::Isometry3d T = iso(world_from_object);
  const int iters = options_.refine_iterations;
  const double r_end = options_.inlier_radius;
  const double r_start = std::max(1.0, options_.refine_start_radius_factor) * r_end;
  const float cmin = static_cast<float>(std::cos(options_.max_normal_angle_deg * kPi / 180.0));
  const bool use_n = m.model_normals && m.grid.normals;
  thread_local std::vector<Impl::Visible> vis;
  for (int it = 0; it < iters; ++it) {
    const double a = iters > 1 ? static_cast<double>(it) / (iters - 1) : 1.0;
    const float r = static_cast<float>(r_start + (r_end - r_start) * std::min(1.0, 2.0 * a));
    m.visible(T, vis);
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& v : vis) c += v.p.cast<double>();
    if (vis.size() < 6) break;
    c /= static_cast<double>(vis.size());
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    int used = 0;
    for (const auto& v : vis) {
      int best = -1;
      float bd = std::numeric_limits<float>::max();
      m.grid.within(v.p, r, [&](std::uint32_t j, float d2) {
        if (use_n && m.grid.n[j].dot(v.n) < cmin) return true;
        if (d2 < bd) {
          bd = d2;
          best = static_cast<int>(j);
        }
        return true;
      });
      if (best < 0) continue;
      const Eigen::Vector3d s = m.grid.p[best].cast<double>();
      Eigen::Vector3d n = m.grid.normals ? m.grid.n[best].cast<double>() : v.n.cast<double>();
      if (n.squaredNorm() < 1e-12) n = (v.p.cast<double>() - s);
      const double nl = n.norm();
      if (nl < 1e-12) continue;
      n /= nl;
      const Eigen::Vector3d p = v.p.cast<double>() - c;
      const double res = (v.p.cast<double>() - s).dot(n);
      Eigen::Matrix<double, 6, 1> J;
      J.head<3>() = p.cross(n);
      J.tail<3>() = n;
      H += J * J.transpose();
      g += J * res;
      ++used;
    }
    if (used < 6) break;
    H.diagonal().array() += 1e-6 * static_cast<double>(used);  // damping: unobserved directions
    const Eigen::Matrix<double, 6, 1> x = H.ldlt().solve(-g);
    if (!x.allFinite()) break;
    const Eigen::Vector3d w = x.head<3>(), dt = x.tail<3>();
    Eigen::Isometry3d D = Eigen::Isometry3d::Identity();
    const double ang = w.norm();
    if (ang > 1e-12) D.linear() = Eigen::AngleAxisd(ang, w / ang).toRotationMatrix();
    D.translation() = c + dt - D.linear() * c;
    T = D * T;
    if (ang < 1e-5 && dt.norm() < 1e-5) break;
  }
  return pose(T);
}

std::vector<sdk::PoseHypothesis> Verifier::rank(std::vector<sdk::PoseHypothesis> candidates,
                                                int top_k) const {
  std::vector<sdk::PoseHypothesis> out;
  if (top_k <= 0 || candidates.empty() || !impl_->has_model || !impl_->has_scene) return out;
  const int n_model = static_cast<int>(impl_->mp.size());
  const int stride = std::max(1, n_model / std::max(10, options_.coarse_model_points));
  const int nc = static_cast<int>(candidates.size());
  const int threads = options_.threads > 0 ? options_.threads : omp_get_max_threads();
#pragma omp parallel for schedule(dynamic, 4) num_threads(threads)
  for (int i = 0; i < nc; ++i) {
    auto& c = candidates[static_cast<std::size_t>(i)];
    const Evaluation e = evaluate(c.world_from_object, stride);
    c.score = e.score;
    c.inlier_share = e.inlier_share;
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const auto& a, const auto& b) { return a.score > b.score; });
  const auto& sym = impl_->model.symmetry_rotation_axes;
  const double dmax = options_.duplicate_distance;
  const double amax = options_.duplicate_angle_deg * kPi / 180.0;
  auto duplicate = [&](const sdk::Pose& a, const std::vector<sdk::PoseHypothesis>& kept) {
    for (const auto& k : kept) {
      double dt = 0, dr = 0;
      pose_error(a, k.world_from_object, sym, &dt, &dr);
      if (dt < dmax && dr < amax) return true;
    }
    return false;
  };
  // Refine the best few distinct seeds (duplicates before refinement are dropped too).
  const std::size_t budget =
      static_cast<std::size_t>(std::max(options_.refine_candidates, 3 * top_k));
  std::vector<sdk::PoseHypothesis> seeds;
  for (const auto& c : candidates) {
    if (seeds.size() >= budget) break;
    if (c.score <= 0.0 || duplicate(c.world_from_object, seeds)) continue;
    seeds.push_back(c);
  }
  const int ns = static_cast<int>(seeds.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (int i = 0; i < ns; ++i) {
    auto& s = seeds[static_cast<std::size_t>(i)];
    s.world_from_object = refine(s.world_from_object);
    Evaluation e = evaluate(s.world_from_object);
    // A turn that the shape does not show but the colours do (a flipped box): taken only when
    // clearly better, so that noise cannot turn a right pose over.
    const Eigen::Isometry3d T = iso(s.world_from_object);
    for (const auto& F : impl_->box_turns) {
      const sdk::Pose turned = pose(T * F);
      const Evaluation et = evaluate(turned);
      if (et.score > e.score + kTurnMargin) {
        s.world_from_object = turned;
        e = et;
      }
    }
    s.score = e.score;
    s.inlier_share = e.inlier_share;
  }
  std::stable_sort(seeds.begin(), seeds.end(),
                   [](const auto& a, const auto& b) { return a.score > b.score; });
  for (auto& s : seeds) {
    if (static_cast<int>(out.size()) >= top_k) break;
    if (duplicate(s.world_from_object, out)) continue;
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace tpsc::detection
