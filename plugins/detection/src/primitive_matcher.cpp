// The primitive-matching pose detector (docs/detection.md, "tpsc.pose_detector.primitives").
#include "tpsc/detection/primitive_matcher.h"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <unordered_map>
#include <utility>

#include "tpsc/primitives/detector.h"

namespace tpsc::detection {
namespace {

constexpr double kPi = 3.14159265358979323846;
using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}
Eigen::Vector3d v3(const sdk::Vec3& v) { return {v[0], v[1], v[2]}; }
Eigen::Matrix3d rz(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).matrix(); }
double heading(const Eigen::Vector3d& v) { return std::atan2(v.y(), v.x()); }

// One way the object can rest on the support: the model face `down` (object frame, outward)
// lies on it, the object's origin `lift` above it. Everything else in the rest frame (R0 applied:
// up = +z, the origin at the support).
struct Rest {
  Eigen::Matrix3d R0 = Eigen::Matrix3d::Identity();
  double lift = 0.0;
  double height = 0.0;  // top of the surface sample above the support
  struct Side {
    double angle;  // heading of the face's outward normal
    Eigen::Vector3d point;
  };
  std::vector<Side> sides;
  struct Top {
    double angle;  // heading of the face's u axis
    Eigen::Vector3d point;
  };
  std::vector<Top> tops;
  struct Cyl {
    bool vertical;
    double radius, angle;
    Eigen::Vector3d mid;  // centre of the bounded mantle
  };
  std::vector<Cyl> cylinders;
};

}  // namespace

struct PrimitiveMatcher::Impl {
  bool has_model = false;
  sdk::ObjectModel model;
  std::vector<Rest> rests;
  std::vector<Eigen::Vector3d> mp, mn;  // thinned sample, object frame
  double radius_xy = 0.05;              // the model's largest horizontal reach (any rest)
  Verifier verifier;
  std::unique_ptr<primitives::PrimitiveDetector> support_detector, cluster_detector;
  int support_frame = 0;
};

PrimitiveMatcher::PrimitiveMatcher(MatcherOptions o)
    : options_(o), impl_(std::make_unique<Impl>()) {
  const Eigen::Vector3d up(o.up[0], o.up[1], o.up[2]);
  if (!(up.norm() > 1e-9) || !up.allFinite())
    throw std::invalid_argument("up must be a non-zero direction");
  if (!(o.inlier_radius > 0)) throw std::invalid_argument("inlier_radius must be > 0");
  if (!(o.cluster_tolerance > 0)) throw std::invalid_argument("cluster_tolerance must be > 0");
  if (o.yaw_steps < 1) throw std::invalid_argument("yaw_steps must be >= 1");
  if (o.max_clusters < 1) throw std::invalid_argument("max_clusters must be >= 1");
  if (!(o.min_score >= 0 && o.min_score <= 1))
    throw std::invalid_argument("min_score must be in [0, 1]");
  if (o.min_height < 0 || o.height_margin < 0)
    throw std::invalid_argument("min_height and height_margin must be >= 0");
  VerifyOptions vo;
  vo.inlier_radius = o.inlier_radius;
  vo.max_normal_angle_deg = o.max_normal_angle_deg;
  vo.refine_iterations = o.refine_iterations;
  vo.refine_candidates = o.refine_candidates;
  impl_->verifier = Verifier(vo);
  primitives::DetectorOptions so;
  so.planes = so.cylinders = false;
  so.up = o.up;
  so.region_radius = 0;
  so.support_refresh = 0;
  impl_->support_detector = std::make_unique<primitives::PrimitiveDetector>(so);
  primitives::DetectorOptions co;
  co.support = false;
  co.region_radius = 0;
  co.max_primitives = 4;
  co.min_inliers = 30;
  co.max_points = 400;
  co.distance_threshold = 0.005;
  co.refine_iterations = 2;
  impl_->cluster_detector = std::make_unique<primitives::PrimitiveDetector>(co);
}

PrimitiveMatcher::~PrimitiveMatcher() = default;
bool PrimitiveMatcher::has_model() const { return impl_->has_model; }

void PrimitiveMatcher::set_model(const sdk::ObjectModel& model) {
  Impl& im = *impl_;
  if (model.surface.empty())
    throw std::invalid_argument("pose detector: model '" + model.name + "' has no surface sample");
  notes_.clear();
  im.model = model;
  im.verifier.set_model(model);
  im.cluster_detector->set_model(&model);
  im.mp.clear();
  im.mn.clear();
  const auto& s = model.surface;
  const std::size_t n = s.size(), keep = std::min<std::size_t>(n, 400);
  for (std::size_t j = 0; j < keep; ++j) {
    const std::size_t i = (j * n) / keep;
    im.mp.emplace_back(s.xyz[3 * i], s.xyz[3 * i + 1], s.xyz[3 * i + 2]);
    im.mn.push_back(s.has_normals()
                        ? Eigen::Vector3d(s.normal[3 * i], s.normal[3 * i + 1], s.normal[3 * i + 2])
                        : Eigen::Vector3d::Zero());
  }
  // Resting faces: the declared contact with the support, else each large plane face, else the
  // model frame's -z.
  std::vector<std::pair<Eigen::Vector3d, double>> downs;  // outward normal, origin's lift
  for (const auto& c : model.environment) {
    if (c.scene_primitive != "support" || (c.type != "coincident" && c.type != "distance"))
      continue;
    for (const auto& p : model.primitives)
      if (p.name == c.model_primitive && p.kind == sdk::PrimitiveKind::Plane) {
        const Eigen::Vector3d d = v3(p.direction).normalized();
        downs.emplace_back(d, d.dot(v3(p.point)) + (c.type == "distance" ? c.distance : 0.0));
      }
  }
  if (downs.empty()) {
    std::vector<const sdk::Primitive*> planes;
    for (const auto& p : model.primitives)
      if (p.kind == sdk::PrimitiveKind::Plane) planes.push_back(&p);
    std::sort(planes.begin(), planes.end(), [](const auto* a, const auto* b) {
      return a->half_u * a->half_v > b->half_u * b->half_v;
    });
    for (std::size_t i = 0; i < planes.size() && i < 6; ++i) {
      const Eigen::Vector3d d = v3(planes[i]->direction).normalized();
      downs.emplace_back(d, d.dot(v3(planes[i]->point)));
    }
    if (!downs.empty())
      notes_.push_back("model '" + model.name +
                       "' declares no contact with the support: each of its " +
                       std::to_string(downs.size()) + " largest plane faces tried as resting face");
  }
  if (downs.empty()) {
    double lo = HUGE_VAL;
    for (const auto& p : im.mp) lo = std::min(lo, p.z());
    downs.emplace_back(Eigen::Vector3d(0, 0, -1), -lo);
    notes_.push_back("model '" + model.name +
                     "' has no primitives: resting on its lowest point (object z up), seeded by "
                     "clusters and the yaw sweep only");
  }
  im.rests.clear();
  im.radius_xy = 0.0;
  const double sin_tol = std::sin(options_.vertical_tolerance_deg * kPi / 180.0);
  for (const auto& [d, lift] : downs) {
    Rest r;
    r.R0 = Eigen::Quaterniond::FromTwoVectors(d, -Eigen::Vector3d::UnitZ()).toRotationMatrix();
    r.lift = lift;
    double hi = -HUGE_VAL;
    for (const auto& p : im.mp) {
      const Eigen::Vector3d q = r.R0 * p;
      hi = std::max(hi, q.z() + lift);
      im.radius_xy = std::max(im.radius_xy, q.head<2>().norm());
    }
    r.height = hi;
    for (const auto& p : model.primitives) {
      if (p.kind == sdk::PrimitiveKind::Plane) {
        const Eigen::Vector3d nn = r.R0 * v3(p.direction).normalized();
        const Eigen::Vector3d pt = r.R0 * v3(p.point);
        if (std::fabs(nn.z()) < sin_tol) r.sides.push_back({heading(nn), pt});
        if (nn.z() > std::cos(options_.vertical_tolerance_deg * kPi / 180.0))
          r.tops.push_back({heading(r.R0 * v3(p.u)), pt});
      } else if (p.kind == sdk::PrimitiveKind::Cylinder && p.radius > 0) {
        const Eigen::Vector3d a = r.R0 * v3(p.direction).normalized();
        const double hm = p.h_max > p.h_min ? 0.5 * (p.h_min + p.h_max) : 0.0;
        const Eigen::Vector3d mid = r.R0 * (v3(p.point) + hm * v3(p.direction).normalized());
        if (std::fabs(a.z()) > std::cos(options_.vertical_tolerance_deg * kPi / 180.0))
          r.cylinders.push_back({true, p.radius, 0.0, mid});
        else if (std::fabs(a.z()) < sin_tol)
          r.cylinders.push_back({false, p.radius, heading(a), mid});
      }
    }
    im.rests.push_back(std::move(r));
  }
  im.has_model = true;
}

std::vector<sdk::PoseHypothesis> PrimitiveMatcher::detect(const sdk::PointCloud& scene,
                                                          const sdk::PrimitiveSet* prims,
                                                          int top_k) {
  Impl& im = *impl_;
  if (!im.has_model) throw std::runtime_error("pose detector: detect() before set_model()");
  const auto t0 = Clock::now();
  stats_ = MatcherStats{};
  std::vector<sdk::PoseHypothesis> none;
  if (scene.empty() || top_k <= 0) return none;
  const MatcherOptions& o = options_;

  // 1. The support plane.
  auto ts = Clock::now();
  std::optional<sdk::Primitive> support;
  if (prims)
    for (const auto& p : prims->items)
      if (p.name == "support" && p.kind == sdk::PrimitiveKind::Plane) support = p;
  if (!support) {
    // A fresh search on every call (frame numbers far apart: no cache, no retry delay).
    im.support_detector->reset_support();
    im.support_frame += 1000;
    im.support_detector->detect(scene, nullptr, im.support_frame);
    support = im.support_detector->support();
  }
  stats_.ms_support = ms_since(ts);
  if (!support) return none;
  stats_.support_found = true;
  Eigen::Vector3d up(o.up[0], o.up[1], o.up[2]);
  up.normalize();
  Eigen::Vector3d sn = v3(support->direction).normalized();
  if (sn.dot(up) < 0) sn = -sn;
  // The support frame S: z = the support's normal, origin on it.
  Eigen::Isometry3d S = Eigen::Isometry3d::Identity();
  {
    Eigen::Vector3d ex = Eigen::Vector3d::UnitX() - sn.x() * sn;
    if (ex.norm() < 0.1) ex = Eigen::Vector3d::UnitY() - sn.y() * sn;
    ex.normalize();
    S.linear().col(0) = ex;
    S.linear().col(1) = sn.cross(ex);
    S.linear().col(2) = sn;
    S.translation() = v3(support->point);
  }
  const Eigen::Isometry3d Sinv = S.inverse();

  // 2. Points above the support, clustered by a grid flood fill.
  const auto tc = Clock::now();
  double height = 0;
  for (const auto& r : im.rests) height = std::max(height, r.height);
  const double zmax = height + o.height_margin;
  const double cell = o.cluster_tolerance;
  std::vector<std::uint32_t> above;
  std::vector<Eigen::Vector3f> ps;  // S-frame positions of `above`
  const std::size_t n = scene.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p(scene.xyz[3 * i], scene.xyz[3 * i + 1], scene.xyz[3 * i + 2]);
    if (!p.allFinite()) continue;
    const Eigen::Vector3d q = Sinv * p;
    if (q.z() < o.min_height || q.z() > zmax) continue;
    above.push_back(static_cast<std::uint32_t>(i));
    ps.push_back(q.cast<float>());
  }
  auto key = [](int x, int y, int z) {
    const auto b = [](int v) { return static_cast<std::uint64_t>(v + (1 << 20)) & 0x1FFFFF; };
    return b(x) | (b(y) << 21) | (b(z) << 42);
  };
  std::unordered_map<std::uint64_t, int> cells;  // cell -> cell index
  std::vector<std::array<int, 3>> cell_xyz;
  std::vector<int> point_cell(ps.size());
  cells.reserve(ps.size());
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const int x = static_cast<int>(std::floor(ps[i].x() / cell)),
              y = static_cast<int>(std::floor(ps[i].y() / cell)),
              z = static_cast<int>(std::floor(ps[i].z() / cell));
    auto [it, fresh] = cells.emplace(key(x, y, z), static_cast<int>(cell_xyz.size()));
    if (fresh) cell_xyz.push_back({x, y, z});
    point_cell[i] = it->second;
  }
  std::vector<int> cell_cluster(cell_xyz.size(), -1);
  int nclusters = 0;
  std::vector<int> stack;
  for (std::size_t c0 = 0; c0 < cell_xyz.size(); ++c0) {
    if (cell_cluster[c0] >= 0) continue;
    cell_cluster[c0] = nclusters;
    stack.assign(1, static_cast<int>(c0));
    while (!stack.empty()) {
      const auto c = cell_xyz[static_cast<std::size_t>(stack.back())];
      stack.pop_back();
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) {
            auto it = cells.find(key(c[0] + dx, c[1] + dy, c[2] + dz));
            if (it == cells.end() || cell_cluster[static_cast<std::size_t>(it->second)] >= 0)
              continue;
            cell_cluster[static_cast<std::size_t>(it->second)] = nclusters;
            stack.push_back(it->second);
          }
    }
    ++nclusters;
  }
  struct Cluster {
    std::vector<std::uint32_t> members;  // into above/ps
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    double radius = 0;
  };
  std::vector<Cluster> clusters(static_cast<std::size_t>(nclusters));
  for (std::size_t i = 0; i < ps.size(); ++i)
    clusters[static_cast<std::size_t>(cell_cluster[static_cast<std::size_t>(point_cell[i])])]
        .members.push_back(static_cast<std::uint32_t>(i));
  clusters.erase(std::remove_if(clusters.begin(), clusters.end(),
                                [&](const Cluster& c) {
                                  return static_cast<int>(c.members.size()) < o.min_cluster_points;
                                }),
                 clusters.end());
  for (auto& c : clusters) {
    for (auto i : c.members) c.centroid += ps[i].cast<double>();
    c.centroid /= static_cast<double>(c.members.size());
    for (auto i : c.members)
      c.radius = std::max(c.radius, (ps[i].cast<double>() - c.centroid).head<2>().norm());
  }
  // Plausible first: not far smaller than the model, then by size.
  const double small = 0.25 * im.radius_xy;
  std::stable_sort(clusters.begin(), clusters.end(), [&](const Cluster& a, const Cluster& b) {
    const bool pa = a.radius >= small, pb = b.radius >= small;
    if (pa != pb) return pa;
    return a.members.size() > b.members.size();
  });
  if (static_cast<int>(clusters.size()) > o.max_clusters)
    clusters.resize(static_cast<std::size_t>(o.max_clusters));
  stats_.clusters = static_cast<int>(clusters.size());
  stats_.ms_clusters = ms_since(tc);
  if (clusters.empty()) {
    stats_.ms_total = ms_since(t0);
    return none;
  }

  // 3. Seeds.
  const auto tseed = Clock::now();
  std::vector<sdk::PoseHypothesis> cand;
  Eigen::Vector3d view(0, 0, 0);
  if (!scene.viewpoints.empty())
    view = Eigen::Vector3d(scene.viewpoints[0][0], scene.viewpoints[0][1], scene.viewpoints[0][2]);
  const Eigen::Vector3d view_s = Sinv * view;
  auto emit = [&](const Rest& r, double yaw, const Eigen::Vector2d& xy, const char* cue) {
    const Eigen::Matrix3d R = rz(yaw) * r.R0;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = S.linear() * R;
    T.translation() = S * Eigen::Vector3d(xy.x(), xy.y(), r.lift);
    Eigen::Quaterniond q(T.linear());
    q.normalize();
    sdk::PoseHypothesis h;
    h.world_from_object.t = {T.translation().x(), T.translation().y(), T.translation().z()};
    h.world_from_object.q = {q.x(), q.y(), q.z(), q.w()};
    h.cue = cue;
    cand.push_back(std::move(h));
  };
  // The object's origin (xy, S frame) that puts the centroid of the model points facing the
  // viewpoint at `centroid`.
  auto place = [&](const Rest& r, double yaw, const Eigen::Vector3d& centroid) {
    const Eigen::Matrix3d R = rz(yaw) * r.R0;
    const Eigen::Vector3d to = view_s - centroid;
    Eigen::Vector3d m = Eigen::Vector3d::Zero();
    int k = 0;
    for (std::size_t i = 0; i < im.mp.size(); ++i)
      if (im.mn[i].squaredNorm() == 0 || (R * im.mn[i]).dot(to) > 0) {
        m += R * im.mp[i];
        ++k;
      }
    if (k) m /= k;
    return Eigen::Vector2d(centroid.x() - m.x(), centroid.y() - m.y());
  };
  const double step = 2 * kPi / o.yaw_steps;
  const double cos_tol = std::cos(o.vertical_tolerance_deg * kPi / 180.0);
  const double sin_tol = std::sin(o.vertical_tolerance_deg * kPi / 180.0);
  for (const auto& c : clusters) {
    // Sweep positions: the centroid, and for a cluster much wider than the model, the centroids
    // of model-sized tiles.
    std::vector<Eigen::Vector3d> centres{c.centroid};
    if (c.radius > 1.5 * im.radius_xy) {
      std::unordered_map<std::uint64_t, std::pair<Eigen::Vector3d, int>> tiles;
      const double t = std::max(0.02, im.radius_xy);
      for (auto i : c.members) {
        const Eigen::Vector3d p = ps[i].cast<double>();
        auto& e = tiles[key(static_cast<int>(std::floor(p.x() / t)),
                            static_cast<int>(std::floor(p.y() / t)), 0)];
        e.first += p;
        ++e.second;
      }
      std::vector<std::pair<int, Eigen::Vector3d>> tl;
      for (const auto& [k, e] : tiles) tl.emplace_back(e.second, e.first / e.second);
      std::sort(tl.begin(), tl.end(),
                [](const auto& a, const auto& b) { return a.first > b.first; });
      for (std::size_t i = 0; i < tl.size() && i < 6; ++i) centres.push_back(tl[i].second);
    }
    for (const auto& r : im.rests)
      for (const auto& ctr : centres)
        for (int k = 0; k < o.yaw_steps; ++k) {
          const double yaw = k * step;
          emit(r, yaw, place(r, yaw, ctr), "support+yaw");
        }
    if (!o.primitive_seeds) continue;
    // In-cluster primitives by the primitives core.
    sdk::PointCloud sub;
    sub.viewpoints = scene.viewpoints;
    const bool nrm = scene.has_normals();
    const bool sen = scene.sensor.size() == n;
    sub.reserve(c.members.size(), nrm, false);
    for (auto i : c.members) {
      const std::size_t j = above[i];
      for (int d = 0; d < 3; ++d) sub.xyz.push_back(scene.xyz[3 * j + d]);
      if (nrm)
        for (int d = 0; d < 3; ++d) sub.normal.push_back(scene.normal[3 * j + d]);
      if (sen) sub.sensor.push_back(scene.sensor[j]);
    }
    const sdk::PrimitiveSet found = im.cluster_detector->detect(sub, nullptr, 0);
    for (const auto& p : found.items) {
      const Eigen::Vector3d a = Sinv.linear() * v3(p.direction).normalized();
      const Eigen::Vector3d pt = Sinv * v3(p.point);
      for (const auto& r : im.rests) {
        if (p.kind == sdk::PrimitiveKind::Plane && std::fabs(a.z()) < sin_tol) {
          for (const auto& f : r.sides)
            for (double sgn : {1.0, -1.0}) {
              const double yaw = heading(sgn * a) - f.angle;
              const Eigen::Vector3d w = rz(yaw) * f.point;
              emit(r, yaw, Eigen::Vector2d(pt.x() - w.x(), pt.y() - w.y()), "support+plane");
              ++stats_.primitive_candidates;
            }
        } else if (p.kind == sdk::PrimitiveKind::Plane && a.z() > cos_tol) {
          const Eigen::Vector3d u = Sinv.linear() * v3(p.u);
          for (const auto& f : r.tops) {
            if (std::fabs(pt.z() - (f.point.z() + r.lift)) > 0.015) continue;
            for (int q = 0; q < 4; ++q) {
              const double yaw = heading(u) - f.angle + q * 0.5 * kPi;
              const Eigen::Vector3d w = rz(yaw) * f.point;
              emit(r, yaw, Eigen::Vector2d(pt.x() - w.x(), pt.y() - w.y()), "support+top");
              ++stats_.primitive_candidates;
            }
          }
        } else if (p.kind == sdk::PrimitiveKind::Cylinder) {
          const bool vertical = std::fabs(a.z()) > cos_tol;
          if (!vertical && std::fabs(a.z()) > sin_tol) continue;
          const double hm = p.h_max > p.h_min ? 0.5 * (p.h_min + p.h_max) : 0.0;
          const Eigen::Vector3d mid = Sinv * (v3(p.point) + hm * v3(p.direction).normalized());
          for (const auto& m : r.cylinders) {
            if (m.vertical != vertical ||
                std::fabs(p.radius - m.radius) > o.radius_tolerance * m.radius)
              continue;
            if (vertical) {
              for (int k = 0; k < o.yaw_steps; ++k) {
                const double yaw = k * step;
                const Eigen::Vector3d w = rz(yaw) * m.mid;
                emit(r, yaw, Eigen::Vector2d(mid.x() - w.x(), mid.y() - w.y()), "support+cylinder");
                ++stats_.primitive_candidates;
              }
            } else {
              for (double turn : {0.0, kPi}) {
                const double yaw = heading(a) - m.angle + turn;
                const Eigen::Vector3d w = rz(yaw) * m.mid;
                emit(r, yaw, Eigen::Vector2d(mid.x() - w.x(), mid.y() - w.y()), "support+cylinder");
                ++stats_.primitive_candidates;
              }
            }
          }
        }
      }
    }
  }
  stats_.candidates = static_cast<int>(cand.size());
  stats_.ms_seeds = ms_since(tseed);

  // 4. Verify, refine, rank.
  const auto tr = Clock::now();
  im.verifier.set_scene(scene);
  auto out = im.verifier.rank(std::move(cand), top_k);
  out.erase(
      std::remove_if(out.begin(), out.end(), [&](const auto& h) { return h.score < o.min_score; }),
      out.end());
  stats_.ms_rank = ms_since(tr);
  stats_.ms_total = ms_since(t0);
  return out;
}

}  // namespace tpsc::detection
