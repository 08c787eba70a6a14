// The primitive-matching pose detector (docs/detection.md, "tpsc.pose_detector.primitives").
#include "tpsc/detection/primitive_matcher.h"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <optional>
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
  double height = 0.0;    // top of the surface sample above the support
  double reach_xy = 0.0;  // the surface sample's largest horizontal distance from the origin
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

// At most 400 points of the surface sample, evenly spaced through it, with their normals (zero
// where the sample has none).
void thin_surface(const sdk::PointCloud& s, std::vector<Eigen::Vector3d>& mp,
                  std::vector<Eigen::Vector3d>& mn) {
  mp.clear();
  mn.clear();
  const std::size_t n = s.size(), keep = std::min<std::size_t>(n, 400);
  for (std::size_t j = 0; j < keep; ++j) {
    const std::size_t i = (j * n) / keep;
    mp.emplace_back(s.xyz[3 * i], s.xyz[3 * i + 1], s.xyz[3 * i + 2]);
    mn.push_back(s.has_normals()
                     ? Eigen::Vector3d(s.normal[3 * i], s.normal[3 * i + 1], s.normal[3 * i + 2])
                     : Eigen::Vector3d::Zero());
  }
}

// Resting faces (outward normal, the origin's lift above the support): the declared contact with
// the support, else each large plane face, else the model frame's -z. A fallback adds a note.
std::vector<std::pair<Eigen::Vector3d, double>> resting_faces(
    const sdk::ObjectModel& model, const std::vector<Eigen::Vector3d>& mp,
    std::vector<std::string>& notes) {
  std::vector<std::pair<Eigen::Vector3d, double>> downs;
  for (const auto& c : model.environment) {
    if (c.scene_primitive != "support" || (c.type != "coincident" && c.type != "distance"))
      continue;
    for (const auto& p : model.primitives)
      if (p.name == c.model_primitive && p.kind == sdk::PrimitiveKind::Plane) {
        const Eigen::Vector3d d = v3(p.direction).normalized();
        downs.emplace_back(d, d.dot(v3(p.point)) + (c.type == "distance" ? c.distance : 0.0));
      }
  }
  if (!downs.empty()) return downs;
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
  if (!downs.empty()) {
    notes.push_back("model '" + model.name +
                    "' declares no contact with the support: each of its " +
                    std::to_string(downs.size()) + " largest plane faces tried as resting face");
    return downs;
  }
  double lo = HUGE_VAL;
  for (const auto& p : mp) lo = std::min(lo, p.z());
  downs.emplace_back(Eigen::Vector3d(0, 0, -1), -lo);
  notes.push_back("model '" + model.name +
                  "' has no primitives: resting on its lowest point (object z up), seeded by "
                  "clusters and the yaw sweep only");
  return downs;
}

// The object resting on its face `down` (outward normal, object frame), the origin `lift` above
// the support: its height and its side faces, top faces and cylinders in the rest frame.
Rest rest_on(const Eigen::Vector3d& down, double lift, const sdk::ObjectModel& model,
             const std::vector<Eigen::Vector3d>& mp, double vertical_tolerance_deg) {
  const double sin_tol = std::sin(vertical_tolerance_deg * kPi / 180.0);
  const double cos_tol = std::cos(vertical_tolerance_deg * kPi / 180.0);
  Rest r;
  r.R0 = Eigen::Quaterniond::FromTwoVectors(down, -Eigen::Vector3d::UnitZ()).toRotationMatrix();
  r.lift = lift;
  double hi = -HUGE_VAL;
  for (const auto& p : mp) {
    const Eigen::Vector3d q = r.R0 * p;
    hi = std::max(hi, q.z() + lift);
    r.reach_xy = std::max(r.reach_xy, q.head<2>().norm());
  }
  r.height = hi;
  for (const auto& p : model.primitives) {
    if (p.kind == sdk::PrimitiveKind::Plane) {
      const Eigen::Vector3d nn = r.R0 * v3(p.direction).normalized();
      const Eigen::Vector3d pt = r.R0 * v3(p.point);
      if (std::fabs(nn.z()) < sin_tol) r.sides.push_back({heading(nn), pt});
      if (nn.z() > cos_tol) r.tops.push_back({heading(r.R0 * v3(p.u)), pt});
    } else if (p.kind == sdk::PrimitiveKind::Cylinder && p.radius > 0) {
      const Eigen::Vector3d a = r.R0 * v3(p.direction).normalized();
      const double hm = p.h_max > p.h_min ? 0.5 * (p.h_min + p.h_max) : 0.0;
      const Eigen::Vector3d mid = r.R0 * (v3(p.point) + hm * v3(p.direction).normalized());
      if (std::fabs(a.z()) > cos_tol)
        r.cylinders.push_back({true, p.radius, 0.0, mid});
      else if (std::fabs(a.z()) < sin_tol)
        r.cylinders.push_back({false, p.radius, heading(a), mid});
    }
  }
  return r;
}

// The support frame S: z = the support's normal (turned to `up`), origin on the support.
Eigen::Isometry3d support_frame(const sdk::Primitive& support, const std::array<double, 3>& up_in) {
  Eigen::Vector3d up(up_in[0], up_in[1], up_in[2]);
  up.normalize();
  Eigen::Vector3d sn = v3(support.direction).normalized();
  if (sn.dot(up) < 0) sn = -sn;
  Eigen::Isometry3d S = Eigen::Isometry3d::Identity();
  Eigen::Vector3d ex = Eigen::Vector3d::UnitX() - sn.x() * sn;
  if (ex.norm() < 0.1) ex = Eigen::Vector3d::UnitY() - sn.y() * sn;
  ex.normalize();
  S.linear().col(0) = ex;
  S.linear().col(1) = sn.cross(ex);
  S.linear().col(2) = sn;
  S.translation() = v3(support.point);
  return S;
}

double highest_rest(const std::vector<Rest>& rests) {
  double height = 0;
  for (const auto& r : rests) height = std::max(height, r.height);
  return height;
}

// The scene points between zmin and zmax above the support: their scene indices and S-frame
// positions.
struct AboveSupport {
  std::vector<std::uint32_t> index;
  std::vector<Eigen::Vector3f> s_frame;
};

AboveSupport points_above_support(const sdk::PointCloud& scene, const Eigen::Isometry3d& Sinv,
                                  double zmin, double zmax) {
  AboveSupport above;
  const std::size_t n = scene.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p(scene.xyz[3 * i], scene.xyz[3 * i + 1], scene.xyz[3 * i + 2]);
    if (!p.allFinite()) continue;
    const Eigen::Vector3d q = Sinv * p;
    if (q.z() < zmin || q.z() > zmax) continue;
    above.index.push_back(static_cast<std::uint32_t>(i));
    above.s_frame.push_back(q.cast<float>());
  }
  return above;
}

std::uint64_t cell_key(int x, int y, int z) {
  const auto b = [](int v) { return static_cast<std::uint64_t>(v + (1 << 20)) & 0x1FFFFF; };
  return b(x) | (b(y) << 21) | (b(z) << 42);
}

struct Cluster {
  std::vector<std::uint32_t> members;  // into AboveSupport
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double radius = 0;
};

// The cluster of each occupied grid cell: a flood fill over the 26 neighbours.
std::vector<int> flood_fill(const std::unordered_map<std::uint64_t, int>& cells,
                            const std::vector<std::array<int, 3>>& cell_xyz, int* nclusters) {
  std::vector<int> cell_cluster(cell_xyz.size(), -1);
  *nclusters = 0;
  std::vector<int> stack;
  for (std::size_t c0 = 0; c0 < cell_xyz.size(); ++c0) {
    if (cell_cluster[c0] >= 0) continue;
    cell_cluster[c0] = *nclusters;
    stack.assign(1, static_cast<int>(c0));
    while (!stack.empty()) {
      const auto c = cell_xyz[static_cast<std::size_t>(stack.back())];
      stack.pop_back();
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) {
            auto it = cells.find(cell_key(c[0] + dx, c[1] + dy, c[2] + dz));
            if (it == cells.end() || cell_cluster[static_cast<std::size_t>(it->second)] >= 0)
              continue;
            cell_cluster[static_cast<std::size_t>(it->second)] = *nclusters;
            stack.push_back(it->second);
          }
    }
    ++*nclusters;
  }
  return cell_cluster;
}

// The points grouped by connected cells of edge `cell` (members only; clusters in fill order).
std::vector<Cluster> grid_clusters(const std::vector<Eigen::Vector3f>& ps, double cell) {
  std::unordered_map<std::uint64_t, int> cells;  // cell -> cell index
  std::vector<std::array<int, 3>> cell_xyz;
  std::vector<int> point_cell(ps.size());
  cells.reserve(ps.size());
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const int x = static_cast<int>(std::floor(ps[i].x() / cell)),
              y = static_cast<int>(std::floor(ps[i].y() / cell)),
              z = static_cast<int>(std::floor(ps[i].z() / cell));
    auto [it, fresh] = cells.emplace(cell_key(x, y, z), static_cast<int>(cell_xyz.size()));
    if (fresh) cell_xyz.push_back({x, y, z});
    point_cell[i] = it->second;
  }
  int nclusters = 0;
  const std::vector<int> cell_cluster = flood_fill(cells, cell_xyz, &nclusters);
  std::vector<Cluster> clusters(static_cast<std::size_t>(nclusters));
  for (std::size_t i = 0; i < ps.size(); ++i)
    clusters[static_cast<std::size_t>(cell_cluster[static_cast<std::size_t>(point_cell[i])])]
        .members.push_back(static_cast<std::uint32_t>(i));
  return clusters;
}

// Drops the noise clusters, measures the others (centroid, horizontal reach) and keeps the
// max_clusters most plausible: not far smaller than the model, then by size.
void keep_plausible_clusters(std::vector<Cluster>& clusters, const std::vector<Eigen::Vector3f>& ps,
                             const MatcherOptions& o, double model_radius_xy) {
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
  const double small = 0.25 * model_radius_xy;
  std::stable_sort(clusters.begin(), clusters.end(), [&](const Cluster& a, const Cluster& b) {
    const bool pa = a.radius >= small, pb = b.radius >= small;
    if (pa != pb) return pa;
    return a.members.size() > b.members.size();
  });
  if (static_cast<int>(clusters.size()) > o.max_clusters)
    clusters.resize(static_cast<std::size_t>(o.max_clusters));
}

// Sweep positions of a cluster: its centroid, and for a cluster much wider than the model, the
// centroids of its six fullest model-sized tiles.
std::vector<Eigen::Vector3d> sweep_centres(const Cluster& c, const std::vector<Eigen::Vector3f>& ps,
                                           double model_radius_xy) {
  std::vector<Eigen::Vector3d> centres{c.centroid};
  if (!(c.radius > 1.5 * model_radius_xy)) return centres;
  std::unordered_map<std::uint64_t, std::pair<Eigen::Vector3d, int>> tiles;
  const double t = std::max(0.02, model_radius_xy);
  for (auto i : c.members) {
    const Eigen::Vector3d p = ps[i].cast<double>();
    auto& e = tiles[cell_key(static_cast<int>(std::floor(p.x() / t)),
                             static_cast<int>(std::floor(p.y() / t)), 0)];
    e.first += p;
    ++e.second;
  }
  std::vector<std::pair<int, Eigen::Vector3d>> tl;
  for (const auto& [k, e] : tiles) tl.emplace_back(e.second, e.first / e.second);
  std::sort(tl.begin(), tl.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  for (std::size_t i = 0; i < tl.size() && i < 6; ++i) centres.push_back(tl[i].second);
  return centres;
}

// The cluster's points as a cloud of their own (normals and sensor indices kept).
sdk::PointCloud cluster_cloud(const sdk::PointCloud& scene, const Cluster& c,
                              const std::vector<std::uint32_t>& scene_index) {
  sdk::PointCloud sub;
  sub.viewpoints = scene.viewpoints;
  const bool nrm = scene.has_normals();
  const bool sen = scene.sensor.size() == scene.size();
  sub.reserve(c.members.size(), nrm, false);
  for (auto i : c.members) {
    const std::size_t j = scene_index[i];
    for (int d = 0; d < 3; ++d) sub.xyz.push_back(scene.xyz[3 * j + d]);
    if (nrm)
      for (int d = 0; d < 3; ++d) sub.normal.push_back(scene.normal[3 * j + d]);
    if (sen) sub.sensor.push_back(scene.sensor[j]);
  }
  return sub;
}

Eigen::Vector3d first_viewpoint(const sdk::PointCloud& scene) {
  if (scene.viewpoints.empty()) return Eigen::Vector3d(0, 0, 0);
  return Eigen::Vector3d(scene.viewpoints[0][0], scene.viewpoints[0][1], scene.viewpoints[0][2]);
}

// Turns (rest, yaw, position on the support) into pose hypotheses.
class SeedEmitter {
 public:
  SeedEmitter(const Eigen::Isometry3d& S, const Eigen::Vector3d& view_s,
              const std::vector<Eigen::Vector3d>& mp, const std::vector<Eigen::Vector3d>& mn,
              std::vector<sdk::PoseHypothesis>& out)
      : S_(S), view_s_(view_s), mp_(mp), mn_(mn), out_(out) {}

  // The object resting as `r`, turned by `yaw`, its origin at `xy` (S frame).
  void emit(const Rest& r, double yaw, const Eigen::Vector2d& xy, const char* cue) {
    const Eigen::Matrix3d R = rz(yaw) * r.R0;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = S_.linear() * R;
    T.translation() = S_ * Eigen::Vector3d(xy.x(), xy.y(), r.lift);
    Eigen::Quaterniond q(T.linear());
    q.normalize();
    sdk::PoseHypothesis h;
    h.world_from_object.t = {T.translation().x(), T.translation().y(), T.translation().z()};
    h.world_from_object.q = {q.x(), q.y(), q.z(), q.w()};
    h.cue = cue;
    out_.push_back(std::move(h));
  }

  // The object's origin (xy, S frame) that puts the centroid of the model points facing the
  // viewpoint at `centroid`.
  Eigen::Vector2d place(const Rest& r, double yaw, const Eigen::Vector3d& centroid) const {
    const Eigen::Matrix3d R = rz(yaw) * r.R0;
    const Eigen::Vector3d to = view_s_ - centroid;
    Eigen::Vector3d m = Eigen::Vector3d::Zero();
    int k = 0;
    for (std::size_t i = 0; i < mp_.size(); ++i)
      if (mn_[i].squaredNorm() == 0 || (R * mn_[i]).dot(to) > 0) {
        m += R * mp_[i];
        ++k;
      }
    if (k) m /= k;
    return Eigen::Vector2d(centroid.x() - m.x(), centroid.y() - m.y());
  }

  // The object resting as `r`, turned by `yaw`, with its S-frame point `model_point` (before the
  // yaw) over `scene_point`.
  void emit_over(const Rest& r, double yaw, const Eigen::Vector3d& model_point,
                 const Eigen::Vector3d& scene_point, const char* cue) {
    const Eigen::Vector3d w = rz(yaw) * model_point;
    emit(r, yaw, Eigen::Vector2d(scene_point.x() - w.x(), scene_point.y() - w.y()), cue);
  }

 private:
  const Eigen::Isometry3d& S_;
  Eigen::Vector3d view_s_;
  const std::vector<Eigen::Vector3d>& mp_;
  const std::vector<Eigen::Vector3d>& mn_;
  std::vector<sdk::PoseHypothesis>& out_;
};

void yaw_sweep_seeds(SeedEmitter& emitter, const std::vector<Rest>& rests,
                     const std::vector<Eigen::Vector3d>& centres, int yaw_steps) {
  const double step = 2 * kPi / yaw_steps;
  for (const auto& r : rests)
    for (const auto& ctr : centres)
      for (int k = 0; k < yaw_steps; ++k) {
        const double yaw = k * step;
        emitter.emit(r, yaw, emitter.place(r, yaw, ctr), "support+yaw");
      }
}

// A vertical scene plane (normal `a`, point `pt`, S frame) against each side face, both ways.
void side_plane_seeds(SeedEmitter& emitter, const Rest& r, const Eigen::Vector3d& a,
                      const Eigen::Vector3d& pt) {
  for (const auto& f : r.sides)
    for (double sgn : {1.0, -1.0})
      emitter.emit_over(r, heading(sgn * a) - f.angle, f.point, pt, "support+plane");
}

// A horizontal scene plane at a top face's height against that face, its u axis four ways.
void top_plane_seeds(SeedEmitter& emitter, const Rest& r, const Eigen::Vector3d& u,
                     const Eigen::Vector3d& pt) {
  for (const auto& f : r.tops) {
    if (std::fabs(pt.z() - (f.point.z() + r.lift)) > 0.015) continue;
    for (int q = 0; q < 4; ++q)
      emitter.emit_over(r, heading(u) - f.angle + q * 0.5 * kPi, f.point, pt, "support+top");
  }
}

// A scene cylinder (axis `a`, S frame) against each model cylinder of its radius and
// orientation: a vertical one at every sweep yaw, a horizontal one along the axis both ways.
void cylinder_seeds(SeedEmitter& emitter, const Rest& r, const sdk::Primitive& p,
                    const Eigen::Isometry3d& Sinv, const Eigen::Vector3d& a,
                    const MatcherOptions& o) {
  const double cos_tol = std::cos(o.vertical_tolerance_deg * kPi / 180.0);
  const double sin_tol = std::sin(o.vertical_tolerance_deg * kPi / 180.0);
  const bool vertical = std::fabs(a.z()) > cos_tol;
  if (!vertical && std::fabs(a.z()) > sin_tol) return;
  const double hm = p.h_max > p.h_min ? 0.5 * (p.h_min + p.h_max) : 0.0;
  const Eigen::Vector3d mid = Sinv * (v3(p.point) + hm * v3(p.direction).normalized());
  const double step = 2 * kPi / o.yaw_steps;
  for (const auto& m : r.cylinders) {
    if (m.vertical != vertical || std::fabs(p.radius - m.radius) > o.radius_tolerance * m.radius)
      continue;
    if (vertical) {
      for (int k = 0; k < o.yaw_steps; ++k)
        emitter.emit_over(r, k * step, m.mid, mid, "support+cylinder");
    } else {
      for (double turn : {0.0, kPi})
        emitter.emit_over(r, heading(a) - m.angle + turn, m.mid, mid, "support+cylinder");
    }
  }
}

// Seeds from one in-cluster scene primitive (world frame) for the rest `r`.
void primitive_seeds(SeedEmitter& emitter, const sdk::Primitive& p, const Eigen::Isometry3d& Sinv,
                     const Rest& r, const MatcherOptions& o) {
  const double cos_tol = std::cos(o.vertical_tolerance_deg * kPi / 180.0);
  const double sin_tol = std::sin(o.vertical_tolerance_deg * kPi / 180.0);
  const Eigen::Vector3d a = Sinv.linear() * v3(p.direction).normalized();
  const Eigen::Vector3d pt = Sinv * v3(p.point);
  if (p.kind == sdk::PrimitiveKind::Plane && std::fabs(a.z()) < sin_tol)
    side_plane_seeds(emitter, r, a, pt);
  else if (p.kind == sdk::PrimitiveKind::Plane && a.z() > cos_tol)
    top_plane_seeds(emitter, r, Sinv.linear() * v3(p.u), pt);
  else if (p.kind == sdk::PrimitiveKind::Cylinder)
    cylinder_seeds(emitter, r, p, Sinv, a, o);
}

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

  // The given "support" plane, else a fresh search on every call (frame numbers far apart: no
  // cache, no retry delay).
  std::optional<sdk::Primitive> find_support(const sdk::PointCloud& scene,
                                             const sdk::PrimitiveSet* prims) {
    std::optional<sdk::Primitive> support;
    if (prims)
      for (const auto& p : prims->items)
        if (p.name == "support" && p.kind == sdk::PrimitiveKind::Plane) support = p;
    if (support) return support;
    support_detector->reset_support();
    support_frame += 1000;
    support_detector->detect(scene, nullptr, support_frame);
    return support_detector->support();
  }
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
  thin_surface(model.surface, im.mp, im.mn);
  im.rests.clear();
  im.radius_xy = 0.0;
  for (const auto& [d, lift] : resting_faces(model, im.mp, notes_)) {
    im.rests.push_back(rest_on(d, lift, model, im.mp, options_.vertical_tolerance_deg));
    im.radius_xy = std::max(im.radius_xy, im.rests.back().reach_xy);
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
  if (scene.empty() || top_k <= 0) return {};
  const MatcherOptions& o = options_;

  // 1. The support plane.
  const auto ts = Clock::now();
  const std::optional<sdk::Primitive> support = im.find_support(scene, prims);
  stats_.ms_support = ms_since(ts);
  if (!support) return {};
  stats_.support_found = true;
  const Eigen::Isometry3d S = support_frame(*support, o.up);
  const Eigen::Isometry3d Sinv = S.inverse();

  // 2. Points above the support, clustered by a grid flood fill.
  const auto tc = Clock::now();
  const AboveSupport above =
      points_above_support(scene, Sinv, o.min_height, highest_rest(im.rests) + o.height_margin);
  std::vector<Cluster> clusters = grid_clusters(above.s_frame, o.cluster_tolerance);
  keep_plausible_clusters(clusters, above.s_frame, o, im.radius_xy);
  stats_.clusters = static_cast<int>(clusters.size());
  stats_.ms_clusters = ms_since(tc);
  if (clusters.empty()) {
    stats_.ms_total = ms_since(t0);
    return {};
  }

  // 3. Seeds.
  const auto tseed = Clock::now();
  std::vector<sdk::PoseHypothesis> cand;
  SeedEmitter emitter(S, Sinv * first_viewpoint(scene), im.mp, im.mn, cand);
  for (const auto& c : clusters) {
    yaw_sweep_seeds(emitter, im.rests, sweep_centres(c, above.s_frame, im.radius_xy), o.yaw_steps);
    if (!o.primitive_seeds) continue;
    const std::size_t before = cand.size();
    const sdk::PrimitiveSet found =
        im.cluster_detector->detect(cluster_cloud(scene, c, above.index), nullptr, 0);
    for (const auto& p : found.items)
      for (const auto& r : im.rests) primitive_seeds(emitter, p, Sinv, r, o);
    stats_.primitive_candidates += static_cast<int>(cand.size() - before);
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
