#include "tpsc/sequence/builder.h"

#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <set>
#include <sstream>

#include "tpsc/sdk/random.h"
#include "tpsc/sequence/cloud_io.h"
#include "tpsc/sequence/fit.h"

namespace tpsc::seq {
namespace fs = std::filesystem;

namespace {
constexpr double kDeg = M_PI / 180.0;
constexpr float kInf = std::numeric_limits<float>::infinity();

sdk::Pose pose(const Eigen::Isometry3d& T) {
  Eigen::Quaterniond q(T.linear());
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  sdk::Pose p;
  p.t = {T.translation().x(), T.translation().y(), T.translation().z()};
  p.q = {q.x(), q.y(), q.z(), q.w()};
  return p;
}
Eigen::Matrix3d rpy(double r, double p, double y) {
  return (Eigen::AngleAxisd(y, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(p, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(r, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}
double smooth(double tau) { return 0.5 - 0.5 * std::cos(M_PI * tau); }

// ------------------------------------------------------------------ the scene and its parts
struct ScenePart {
  LoadedCloud scene;
  sdk::CameraIntrinsics K;
  sdk::PointCloud object, table;
  std::vector<std::size_t> background;
  std::vector<std::uint32_t> pixel;  // per scene point: its pixel (organized) or projection
};

// Pixels of an unorganized scene: its points projected with the default Kinect intrinsics.
void project_unorganized(ScenePart& s) {
  s.K = sdk::CameraIntrinsics{};
  s.K.width = 640;
  s.K.height = 480;
  s.K.fx = s.K.fy = 525.0;
  s.K.cx = 319.5;
  s.K.cy = 239.5;
  const std::size_t n = s.scene.cloud.size();
  s.pixel.assign(n, UINT32_MAX);
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = &s.scene.cloud.xyz[3 * i];
    if (!(p[2] > 0.05f)) continue;
    const long u = std::lround(s.K.fx * p[0] / p[2] + s.K.cx);
    const long v = std::lround(s.K.fy * p[1] / p[2] + s.K.cy);
    if (u < 0 || v < 0 || u >= s.K.width || v >= s.K.height) continue;
    s.pixel[i] = static_cast<std::uint32_t>(v * s.K.width + u);
  }
}

bool load_scene(const BuildOptions& o, ScenePart& s, std::string& note, std::string& error) {
  LoadOptions scene_options;
  scene_options.require_color = true;
  scene_options.keep_normals = false;
  scene_options.keep_labels = true;
  if (!load_cloud(o.scene, s.scene, error, scene_options)) return false;
  if (s.scene.label.empty()) {
    error = o.scene + ": no 'label' field: cannot cut an object out";
    return false;
  }
  if (s.scene.organized()) {
    if (!s.scene.intrinsics) {
      error = o.scene + ": cannot fit camera intrinsics to the organized cloud";
      return false;
    }
    s.K = *s.scene.intrinsics;
    s.pixel = s.scene.pixel;
  } else {
    project_unorganized(s);
    note = o.scene +
           ": not organized: rendered with the default Kinect intrinsics (fx=fy=525, cx=319.5, "
           "cy=239.5, 640x480)";
  }
  const std::size_t n = s.scene.cloud.size();
  const auto& xyz = s.scene.cloud.xyz;
  const auto& rgb = s.scene.cloud.rgb;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t l = s.scene.label[i];
    if (l == o.label) {
      s.object.xyz.insert(s.object.xyz.end(), &xyz[3 * i], &xyz[3 * i + 3]);
      s.object.rgb.insert(s.object.rgb.end(), &rgb[3 * i], &rgb[3 * i + 3]);
    } else {
      s.background.push_back(i);
      if (l >= 1 && l <= o.table_label_max)
        s.table.xyz.insert(s.table.xyz.end(), &xyz[3 * i], &xyz[3 * i + 3]);
    }
  }
  if (s.object.size() < 100) {
    error = o.scene + ": label " + std::to_string(o.label) + " has " +
            std::to_string(s.object.size()) + " points (need >= 100)";
    return false;
  }
  if (s.table.size() < 1000) {
    error = o.scene + ": no table (labels 1.." + std::to_string(o.table_label_max) + ")";
    return false;
  }
  return true;
}

// The world frame from the table plane (normal towards the camera): fills out.table,
// out.table_rms, out.world_from_camera.
bool fit_world(const BuildOptions& o, const ScenePart& s, BuildResult& out,
               Eigen::Isometry3d& camera_from_world, std::string& error) {
  FitOptions fo;
  fo.cylinders = false;
  fo.max_primitives = 1;
  fo.leaf = 0.01;
  fo.viewpoint = std::array<float, 3>{0, 0, 0};
  FitResult tr;
  if (!fit_primitives(s.table, fo, tr, error)) {
    error = o.scene + ": table plane: " + error;
    return false;
  }
  const sdk::Primitive& tp = tr.primitives[0];
  out.table_rms = tp.fit_rms;
  const Eigen::Vector3d nz(tp.direction[0], tp.direction[1], tp.direction[2]);
  const Eigen::Vector3d p0(tp.point[0], tp.point[1], tp.point[2]);
  // Origin: the optical axis (0,0,1) meets the plane n·(x - p0) = 0.
  const double sz = nz.dot(p0) / nz.z();
  const Eigen::Vector3d origin(0, 0, sz);
  Eigen::Vector3d ex = Eigen::Vector3d::UnitX() - nz.x() * nz;
  ex.normalize();
  const Eigen::Vector3d ey = nz.cross(ex);
  camera_from_world = Eigen::Isometry3d::Identity();
  camera_from_world.linear().col(0) = ex;
  camera_from_world.linear().col(1) = ey;
  camera_from_world.linear().col(2) = nz;
  camera_from_world.translation() = origin;
  const Eigen::Isometry3d world_from_camera = camera_from_world.inverse();
  out.world_from_camera = pose(world_from_camera);
  out.table = tp;
  const Eigen::Vector3d pw = world_from_camera * p0, nw = world_from_camera.linear() * nz;
  out.table.point = {pw.x(), pw.y(), pw.z()};
  out.table.direction = {nw.x(), nw.y(), nw.z()};
  return true;
}

// The object's points in the object frame (out.model), its rest translation, its primitives.
bool make_model(const BuildOptions& o, ScenePart& s, const Eigen::Isometry3d& world_from_camera,
                BuildResult& out, Eigen::Vector3d& rest_t, FitResult& mr, std::string& error) {
  sdk::PointCloud& object = s.object;
  compute_normals(object, 20, std::array<float, 3>{0, 0, 0});
  std::vector<Eigen::Vector3d> pw(object.size()), nw(object.size());
  for (std::size_t i = 0; i < object.size(); ++i) {
    pw[i] = world_from_camera *
            Eigen::Vector3d(object.xyz[3 * i], object.xyz[3 * i + 1], object.xyz[3 * i + 2]);
    nw[i] =
        world_from_camera.linear() *
        Eigen::Vector3d(object.normal[3 * i], object.normal[3 * i + 1], object.normal[3 * i + 2]);
  }
  // Object origin at the centre of its bounding box in the world (table) axes, as the model
  // library's shapes have it: half the object's height above the table.
  Eigen::Vector3d lo = pw[0], hi = pw[0];
  for (const auto& q : pw) {
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  rest_t = Eigen::Vector3d(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()),
                           0.5 * std::max(hi.z(), 0.0));
  sdk::PointCloud& model = out.model;
  model.frame_id = "object";
  model.rgb = object.rgb;
  for (std::size_t i = 0; i < object.size(); ++i) {
    const Eigen::Vector3d q = pw[i] - rest_t;
    for (int k = 0; k < 3; ++k) {
      model.xyz.push_back(static_cast<float>(q[k]));
      model.normal.push_back(static_cast<float>(nw[i][k]));
    }
  }
  // The object's primitives (normals towards the camera's position in the object frame at rest).
  {
    const Eigen::Vector3d cam_in_obj = -rest_t + world_from_camera.translation();
    FitOptions mo;
    mo.viewpoint =
        std::array<float, 3>{static_cast<float>(cam_in_obj.x()), static_cast<float>(cam_in_obj.y()),
                             static_cast<float>(cam_in_obj.z())};
    if (!fit_primitives(model, mo, mr, error)) {
      error = o.scene + ": label " + std::to_string(o.label) + ": " + error;
      return false;
    }
  }
  // An upright cylinder-dominated object (a can): origin on its axis instead of the centre of the
  // single view's bounding box (which lies off the axis, towards the camera), so that rotation
  // about the object's z is rotation about its own axis (its symmetry, docs/real-data.md).
  sdk::Vec3 axis, on_axis;
  if (fitted_symmetry_axis(mr, axis, on_axis) && std::fabs(axis[2]) > 0.9) {
    const Eigen::Vector3d shift(on_axis[0], on_axis[1], 0.0);
    rest_t += shift;
    auto move = [&](sdk::PointCloud& c) {
      for (std::size_t i = 0; i < c.size(); ++i)
        for (int k = 0; k < 2; ++k) c.xyz[3 * i + k] -= static_cast<float>(shift[k]);
    };
    move(model);
    move(mr.cloud);
    for (auto& p : mr.primitives)
      for (int k = 0; k < 2; ++k) p.point[k] -= shift[k];
  }
  return true;
}

// ------------------------------------------------------------------ trajectories
// Segment 1: from lifted, tilted and displaced to resting at `mid`, with a wobble; segment 2:
// slides on the table from `mid` to `end`.
std::vector<Eigen::Isometry3d> two_segment_trajectory(const BuildOptions& o,
                                                      const Eigen::Vector3d& rest_t) {
  const int n1 = std::max(2, o.frames_free), n2 = std::max(0, o.frames_slide);
  const double tilt = o.tilt_deg * kDeg, yaw = o.yaw_deg * kDeg, wob = o.wobble_deg * kDeg;
  const Eigen::Vector3d start_t =
      rest_t + Eigen::Vector3d(-0.5 * o.travel, -0.5 * o.travel, o.lift);
  const Eigen::Vector3d mid_t = rest_t + Eigen::Vector3d(0.0, -0.5 * o.travel, 0.0);
  const Eigen::Vector3d end_t = rest_t + Eigen::Vector3d(0.5 * o.travel, 0.3 * o.travel, 0.0);
  const Eigen::Quaterniond q_start(rpy(tilt, -0.5 * tilt, -0.5 * yaw));
  const Eigen::Quaterniond q_mid(rpy(0, 0, 0));
  std::vector<Eigen::Isometry3d> traj;
  for (int i = 0; i < n1; ++i) {
    const double tau = static_cast<double>(i) / (n1 - 1);
    const double a = smooth(tau);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    Eigen::Quaterniond q = q_start.slerp(a, q_mid);
    const double w = std::sin(M_PI * tau);
    q = q * Eigen::Quaterniond(
                rpy(wob * w * std::sin(3 * M_PI * tau), wob * w * std::cos(2 * M_PI * tau), 0));
    T.linear() = q.normalized().toRotationMatrix();
    T.translation() = start_t + a * (mid_t - start_t) + Eigen::Vector3d(0, 0.01 * w, 0);
    traj.push_back(T);
  }
  for (int i = 1; i <= n2; ++i) {
    const double tau = static_cast<double>(i) / n2;
    const double a = smooth(tau);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = rpy(0, 0, a * yaw);
    T.translation() =
        mid_t + a * (end_t - mid_t) + Eigen::Vector3d(0, 0.015 * std::sin(M_PI * tau), 0);
    traj.push_back(T);
  }
  return traj;
}

// Where the object's origin may go in path mode: the table's extent in the world (the 3rd..97th
// percentiles of its inliers, robust to stray points), shrunk by the object's radius, and every
// corner of the object's box seen by the camera with a margin. The other objects' footprints
// (1 cm cells of their points above the table) are obstacles a run should not pass through.
struct TableArea {
  double x0 = 0, x1 = 0, y0 = 0, y1 = 0;
  double radius = 0, height = 0;  // the object's horizontal radius and its height
  Eigen::Isometry3d camera_from_world;
  sdk::CameraIntrinsics K;
  std::vector<Eigen::Vector2d> obstacles;

  // Whether the object's disc, moved from a to b, stays clear of the other objects.
  bool clear(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const {
    const double len = (b - a).norm(), r2 = (radius + 0.005) * (radius + 0.005);
    const int n = 1 + static_cast<int>(len / 0.01);
    for (int i = 0; i <= n; ++i) {
      const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(i) / n);
      for (const auto& q : obstacles)
        if ((q - p).squaredNorm() < r2) return false;
    }
    return true;
  }

  bool contains(const Eigen::Vector2d& p, double lift) const {
    if (p.x() < x0 || p.x() > x1 || p.y() < y0 || p.y() > y1) return false;
    const double margin = 8.0;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d w(p.x() + ((c & 1) ? radius : -radius),
                              p.y() + ((c & 2) ? radius : -radius), (c & 4) ? height + lift : 0.0);
      const Eigen::Vector3d q = camera_from_world * w;
      if (q.z() <= 0.1) return false;
      const double u = K.fx * q.x() / q.z() + K.cx, v = K.fy * q.y() / q.z() + K.cy;
      if (u < margin || v < margin || u > K.width - 1 - margin || v > K.height - 1 - margin)
        return false;
    }
    return true;
  }
};

bool table_area(const BuildOptions& o, const ScenePart& s, const sdk::PointCloud& model,
                double rest_z, const Eigen::Isometry3d& camera_from_world, TableArea& area,
                std::string& error) {
  const Eigen::Isometry3d world_from_camera = camera_from_world.inverse();
  {
    std::set<std::pair<long, long>> cells;
    const auto& xyz = s.scene.cloud.xyz;
    for (std::size_t b : s.background) {
      if (s.scene.label[b] <= o.table_label_max) continue;
      const Eigen::Vector3d w =
          world_from_camera * Eigen::Vector3d(xyz[3 * b], xyz[3 * b + 1], xyz[3 * b + 2]);
      if (w.z() < 0.01) continue;
      cells.insert({std::lround(std::floor(w.x() / 0.01)), std::lround(std::floor(w.y() / 0.01))});
    }
    for (const auto& [cx, cy] : cells)
      area.obstacles.emplace_back(0.01 * (static_cast<double>(cx) + 0.5),
                                  0.01 * (static_cast<double>(cy) + 0.5));
  }
  std::vector<double> xs, ys;
  for (std::size_t i = 0; i < s.table.size(); ++i) {
    const Eigen::Vector3d w =
        world_from_camera *
        Eigen::Vector3d(s.table.xyz[3 * i], s.table.xyz[3 * i + 1], s.table.xyz[3 * i + 2]);
    if (std::fabs(w.z()) > 0.01) continue;
    xs.push_back(w.x());
    ys.push_back(w.y());
  }
  if (xs.size() < 1000) {
    error = "path: the table has " + std::to_string(xs.size()) + " inliers (need >= 1000)";
    return false;
  }
  auto pct = [](std::vector<double>& v, double f) {
    const std::size_t k = static_cast<std::size_t>(f * static_cast<double>(v.size() - 1));
    std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
    return v[k];
  };
  for (std::size_t i = 0; i < model.size(); ++i)
    area.radius = std::max(area.radius, std::hypot(static_cast<double>(model.xyz[3 * i]),
                                                   static_cast<double>(model.xyz[3 * i + 1])));
  area.height = 2.0 * rest_z;
  area.x0 = pct(xs, 0.03) + area.radius;
  area.x1 = pct(xs, 0.97) - area.radius;
  area.y0 = pct(ys, 0.03) + area.radius;
  area.y1 = pct(ys, 0.97) - area.radius;
  area.camera_from_world = camera_from_world;
  area.K = s.K;
  if (area.x1 - area.x0 < 0.02 || area.y1 - area.y0 < 0.02) {
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "path: the table (%.2f x %.2f m) is too small for an object of radius %.2f m",
                  area.x1 - area.x0 + 2 * area.radius, area.y1 - area.y0 + 2 * area.radius,
                  area.radius);
    error = buf;
    return false;
  }
  return true;
}

// The path: runs between waypoints, each a straight line with a smooth (cosine) speed profile from
// rest to rest, turning about z as it goes; holds at every second stop; the run that holds the
// middle frame lifted; jumps shift the rest of the current run (and so the path) sideways.
class PathGenerator {
 public:
  PathGenerator(const BuildOptions& o, const TableArea& area, const Eigen::Vector3d& rest_t)
      : o_(o), area_(area), rest_z_(rest_t.z()), cur_(rest_t.x(), rest_t.y()) {}

  bool run(std::vector<Eigen::Isometry3d>& traj, SequenceEvents& ev, std::string& error) {
    const int n_total = o_.frames;
    const double step = 1e-3 * o_.speed_mm;
    traj.clear();
    if (!start_inside(error)) return false;
    traj.push_back(at(cur_, yaw_, 0.0, 0.0, 0.0));
    int stops = 0;
    while (static_cast<int>(traj.size()) < n_total) {
      const int left = n_total - static_cast<int>(traj.size());
      Eigen::Vector2d target;
      int n = 0;
      // A run that may hold the middle frame is long enough to show a lift-off.
      const int first = static_cast<int>(traj.size());
      const bool may_lift = o_.lift_off > 0 && !lift_done_ && first + nmax(left) > n_total / 2;
      if (!next_waypoint(left, step, may_lift ? lift_frames(left, step) : 1, target, n)) {
        error = "path: no waypoint on the table's extent reachable from (" +
                std::to_string(cur_.x()) + ", " + std::to_string(cur_.y()) + ")";
        return false;
      }
      const double sign = uniform(turns_++, 1) < 0.5 ? -1.0 : 1.0;
      const double dyaw = sign * o_.speed_deg * kDeg * n;
      const bool lifted = o_.lift_off > 0 && !lift_done_ && first + n > n_total / 2;
      if (!roll_out(traj, target, dyaw, n, lifted, ev, error)) return false;
      if (lifted) lift_done_ = true;
      if (o_.hold > 0 && stops++ % 2 == 0) {
        const int h = std::min(o_.hold, n_total - static_cast<int>(traj.size()));
        if (h > 0) {
          const int f0 = static_cast<int>(traj.size());
          for (int i = 0; i < h; ++i) {
            if (!apply_jump(f0 + i, cur_, cur_, ev, error)) return false;
            traj.push_back(at(cur_, yaw_, 0.0, 0.0, 0.0));
          }
          ev.holds.push_back({f0, f0 + h - 1});
        }
      }
    }
    // A hold that a jump broke is not a hold from there on.
    std::vector<SequenceEvents::Hold> holds;
    for (const auto& h : ev.holds) {
      int last = h.last;
      for (const auto& j : ev.jumps)
        if (j.frame >= h.first && j.frame <= last) last = j.frame - 1;
      if (last >= h.first) holds.push_back({h.first, last});
    }
    ev.holds = holds;
    return true;
  }

 private:
  // Draws of the path seed: stream 0 waypoints, 1 turning directions, 2 jump directions.
  float uniform(std::uint32_t i, std::uint32_t stream = 0) const {
    return sdk::rng::uniform(o_.path_seed, 0x70617468u + stream, i);
  }
  Eigen::Isometry3d at(const Eigen::Vector2d& xy, double yaw, double z, double roll,
                       double pitch) const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = rpy(roll, pitch, yaw);
    T.translation() = Eigen::Vector3d(xy.x(), xy.y(), rest_z_ + z);
    return T;
  }

  // A random waypoint at least a few steps away, the run at most a third of the sequence (so
  // that there are stops) and no longer than the frames left.
  // The path starts where the object stood, or, where that is too close to the table's edge or the
  // image border for the path's rules, at the nearest place that is not (1 cm grid).
  bool start_inside(std::string& error) {
    if (area_.contains(cur_, 0.0)) return true;
    double best = 1e9;
    Eigen::Vector2d start = cur_;
    for (double x = area_.x0; x <= area_.x1; x += 0.01)
      for (double y = area_.y0; y <= area_.y1; y += 0.01) {
        const Eigen::Vector2d p(x, y);
        const double d = (p - cur_).squaredNorm();
        if (d < best && area_.contains(p, 0.0) && area_.clear(p, p)) {
          best = d;
          start = p;
        }
      }
    if (best == 1e9) {
      error = "path: no place on the table's extent keeps the object in view";
      return false;
    }
    cur_ = start;
    return true;
  }
  int nmax(int left) const { return std::min(left, std::max(6, o_.frames / 3)); }
  // The lift run: long enough that lifting and putting down (each 30 % of it) go at most 1.5x the
  // path's speed, at least 12 frames, at most half the sequence.
  int lift_frames(int left, double step) const {
    const int by_speed = static_cast<int>(std::ceil(o_.lift_off / (0.3 * 1.5 * step)));
    return std::min(left, std::max(12, std::min(o_.frames / 2, by_speed)));
  }
  bool next_waypoint(int left, double step, int min_n, Eigen::Vector2d& target, int& n) {
    const double lmin = std::max({0.03, 4.0 * step, min_n * step});
    const int nmax = std::max(this->nmax(left), std::min(left, min_n));
    for (int attempt = 0; attempt < 400; ++attempt) {
      const Eigen::Vector2d w(area_.x0 + (area_.x1 - area_.x0) * uniform(draws_),
                              area_.y0 + (area_.y1 - area_.y0) * uniform(draws_ + 1));
      draws_ += 2;
      Eigen::Vector2d d = w - cur_;
      double len = d.norm();
      if (len < std::min(lmin, step * left) || len < 1e-6) continue;
      if (len > step * nmax) {
        d *= step * nmax / len;
        len = step * nmax;
      }
      const Eigen::Vector2d cand = cur_ + d;
      if (!area_.contains(cand, 0.0)) continue;
      // Clear of the other objects, unless the table is too crowded for that.
      if (attempt < 300 && !area_.clear(cur_, cand)) continue;
      target = cand;
      n = std::max(1, static_cast<int>(std::lround(len / step)));
      n = std::min(n, left);
      return true;
    }
    return false;
  }

  // Rolls out the run from cur_ to target over n frames (appended to traj).
  bool roll_out(std::vector<Eigen::Isometry3d>& traj, Eigen::Vector2d target, double dyaw, int n,
                bool lifted, SequenceEvents& ev, std::string& error) {
    Eigen::Vector2d a = cur_;
    double yaw_a = yaw_;
    const double ramp = 0.3;  // share of the run spent lifting / putting down
    for (int i = 1; i <= n; ++i) {
      const int f = static_cast<int>(traj.size());
      const double tau = static_cast<double>(i) / n;
      const double s = smooth(tau);
      Eigen::Vector2d xy = a + s * (target - a);
      if (!apply_jump(f, xy, a, ev, error, &target, &yaw_a)) return false;
      xy = a + s * (target - a);
      double z = 0, roll = 0, pitch = 0;
      if (lifted && i < n) {
        const double up =
            tau < ramp ? smooth(tau / ramp) : (tau > 1 - ramp ? smooth((1 - tau) / ramp) : 1.0);
        z = o_.lift_off * up;
        roll = 5.0 * kDeg * up * std::sin(M_PI * tau);
        pitch = -3.0 * kDeg * up * std::sin(2 * M_PI * tau);
        if (z > 0) {
          if (ev.lift_first < 0) ev.lift_first = f;
          ev.lift_last = f;
        }
      }
      traj.push_back(at(xy, yaw_a + s * dyaw, z, roll, pitch));
    }
    cur_ = target;
    yaw_ = yaw_a + dyaw;
    return true;
  }

  // At a jump frame: shift the run (start a, end *target) by the jump, in the first of 16
  // directions (from a random one) that keeps the object on the table (and, where one does, clear
  // of the other objects), and turn it.
  bool apply_jump(int f, const Eigen::Vector2d& now, Eigen::Vector2d& a, SequenceEvents& ev,
                  std::string& error, Eigen::Vector2d* target = nullptr, double* yaw_a = nullptr) {
    for (const auto& j : o_.jumps) {
      if (j.frame != f) continue;
      const double len = 0.01 * j.cm, base = 2 * M_PI * uniform(static_cast<std::uint32_t>(f), 2);
      bool ok = false;
      for (int k = 0; k < 32 && !ok; ++k) {
        const double th = base + k * (2 * M_PI / 16);
        const Eigen::Vector2d d(len * std::cos(th), len * std::sin(th));
        const Eigen::Vector2d end = target ? *target : now;
        if (!area_.contains(now + d, 0.0) || !area_.contains(end + d, 0.0)) continue;
        if (k < 16 && !area_.clear(now + d, end + d)) continue;
        a += d;
        if (target) *target += d;
        ok = true;
      }
      if (!ok) {
        char buf[96];
        std::snprintf(buf, sizeof buf, "path: jump at frame %d: no room on the table for %g cm", f,
                      j.cm);
        error = buf;
        return false;
      }
      if (yaw_a)
        *yaw_a += j.deg * kDeg;
      else
        yaw_ += j.deg * kDeg;
      ev.jumps.push_back({f, j.cm, j.deg});
    }
    return true;
  }

  const BuildOptions& o_;
  const TableArea& area_;
  double rest_z_;
  Eigen::Vector2d cur_;
  double yaw_ = 0.0;
  std::uint32_t draws_ = 0, turns_ = 0;
  bool lift_done_ = false;
};

// Per-frame speed of the recorded trajectory, jump frames and held frames left out.
void trajectory_speed(const std::vector<Eigen::Isometry3d>& traj, SequenceEvents& ev) {
  double sum_mm = 0, sum_deg = 0;
  int n = 0;
  for (std::size_t f = 1; f < traj.size(); ++f) {
    const int fi = static_cast<int>(f);
    bool skip = false;
    for (const auto& j : ev.jumps) skip = skip || j.frame == fi;
    for (const auto& h : ev.holds) skip = skip || (fi >= h.first && fi <= h.last);
    if (skip) continue;
    const double mm = 1e3 * (traj[f].translation() - traj[f - 1].translation()).norm();
    const double deg =
        Eigen::AngleAxisd(traj[f - 1].linear().transpose() * traj[f].linear()).angle() / kDeg;
    sum_mm += mm;
    sum_deg += deg;
    ev.max_mm = std::max(ev.max_mm, mm);
    ev.max_deg = std::max(ev.max_deg, deg);
    ++n;
  }
  if (n > 0) {
    ev.mean_mm = sum_mm / n;
    ev.mean_deg = sum_deg / n;
  }
}

bool check_options(const BuildOptions& o, std::string& error) {
  if (o.format != "binary" && o.format != "binary_compressed") {
    error = "make-sequence: format '" + o.format + "': expected binary or binary_compressed";
    return false;
  }
  const bool path = o.frames > 0;
  if (!path && (o.hold > 0 || o.lift_off > 0 || !o.jumps.empty())) {
    error = "make-sequence: --hold, --lift-off and --jump need path mode (--frames N)";
    return false;
  }
  if (path && !(o.speed_mm > 0)) {
    error = "make-sequence: --speed-mm must be > 0";
    return false;
  }
  if (path && (o.frames < 2 || o.hold < 0 || o.lift_off < 0 || o.lift_off > 0.5)) {
    error = "make-sequence: path mode needs --frames >= 2, --hold >= 0, 0 <= --lift-off <= 0.5";
    return false;
  }
  const int n = path ? o.frames : std::max(2, o.frames_free) + std::max(0, o.frames_slide);
  for (const auto& j : o.jumps)
    if (j.frame < 1 || j.frame >= n) {
      error = "make-sequence: --jump frame " + std::to_string(j.frame) + " outside 1.." +
              std::to_string(n - 1);
      return false;
    }
  for (int d : o.drop)
    if (d < 1 || d >= n) {
      error = "make-sequence: --drop frame " + std::to_string(d) + " outside 1.." +
              std::to_string(n - 1) + " (frame 0 is always written)";
      return false;
    }
  if (o.occluder_first >= 0 && (o.occluder_last < o.occluder_first || o.occluder_last >= n)) {
    error = "make-sequence: --occluder " + std::to_string(o.occluder_first) + ":" +
            std::to_string(o.occluder_last) + " outside 0.." + std::to_string(n - 1);
    return false;
  }
  return true;
}

// ------------------------------------------------------------------ rendering
// A flat board (uniform colour, ±1 mm depth noise) 20 cm in front of the object on the camera's
// line of sight to it, long side across the sweep; it crosses the object's silhouette from one
// side to the other over the occlusion frames, covering most of it at the middle one.
struct Board {
  Eigen::Vector3d center, normal, across, along;  // camera frame; across = the sweep direction
  double half_across = 0, half_along = 0;
};

Board place_board(const Eigen::Vector3d& obj, double radius, double tau) {
  const double dist = 0.20;
  Board b;
  const Eigen::Vector3d ray = obj.normalized();
  const double range = obj.norm();
  const double k = (range - dist) / range;  // object sizes seen at the board's distance
  b.normal = ray;
  b.across = (Eigen::Vector3d::UnitX() - ray.x() * ray).normalized();
  b.along = ray.cross(b.across);
  b.half_across = 0.5 * std::max(0.06, 1.6 * radius * k);
  b.half_along = 0.20;
  const double sweep = radius * k + b.half_across + 0.02;
  b.center = obj - dist * ray + (2.0 * tau - 1.0) * sweep * b.across;
  return b;
}

struct RenderContext {
  const ScenePart* scene = nullptr;
  const sdk::PointCloud* model = nullptr;
  Eigen::Isometry3d camera_from_world;
  std::vector<float> bg_depth;
  std::vector<int> bg_index;
  double radius = 0;
  std::uint64_t seed = 1;
  bool fill_holes = false;  // path mode: fill gaps inside the object's surface
};

void init_background(RenderContext& c) {
  const sdk::CameraIntrinsics& K = c.scene->K;
  const std::size_t npix = static_cast<std::size_t>(K.width) * K.height;
  c.bg_depth.assign(npix, kInf);
  c.bg_index.assign(npix, -1);
  const auto& xyz = c.scene->scene.cloud.xyz;
  for (std::size_t b : c.scene->background) {
    const std::uint32_t pix = c.scene->pixel[b];
    if (pix >= npix) continue;
    // Organized: one point per pixel; projected: the nearest wins.
    if (c.scene->scene.organized() || xyz[3 * b + 2] < c.bg_depth[pix]) {
      c.bg_depth[pix] = xyz[3 * b + 2];
      c.bg_index[pix] = static_cast<int>(b);
    }
  }
}

// Rasterises the board into depth/colour buffers (kInf where it is not).
void render_board(const RenderContext& c, const Board& b, int frame, std::vector<float>& depth,
                  std::vector<Eigen::Vector3f>& point) {
  const sdk::CameraIntrinsics& K = c.scene->K;
  const int W = K.width, H = K.height;
  double umin = W, umax = -1, vmin = H, vmax = -1;
  for (int s = 0; s < 4; ++s) {
    const Eigen::Vector3d q = b.center + ((s & 1) ? b.half_across : -b.half_across) * b.across +
                              ((s & 2) ? b.half_along : -b.half_along) * b.along;
    if (q.z() <= 0.05) return;
    const double u = K.fx * q.x() / q.z() + K.cx, v = K.fy * q.y() / q.z() + K.cy;
    umin = std::min(umin, u);
    umax = std::max(umax, u);
    vmin = std::min(vmin, v);
    vmax = std::max(vmax, v);
  }
  const int u0 = std::max(0, static_cast<int>(std::floor(umin)));
  const int u1 = std::min(W - 1, static_cast<int>(std::ceil(umax)));
  const int v0 = std::max(0, static_cast<int>(std::floor(vmin)));
  const int v1 = std::min(H - 1, static_cast<int>(std::ceil(vmax)));
  const double nb = b.normal.dot(b.center);
  for (int v = v0; v <= v1; ++v)
    for (int u = u0; u <= u1; ++u) {
      const Eigen::Vector3d ray((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
      const double t = nb / b.normal.dot(ray);
      const Eigen::Vector3d p = t * ray, r = p - b.center;
      if (std::fabs(r.dot(b.across)) > b.half_across || std::fabs(r.dot(b.along)) > b.half_along)
        continue;
      const std::size_t pix = static_cast<std::size_t>(v) * W + u;
      const double noise =
          2e-3 * (sdk::rng::uniform(c.seed, 0x626f6172u + static_cast<std::uint32_t>(frame),
                                    static_cast<std::uint32_t>(pix)) -
                  0.5);
      const double z = p.z() + noise;
      depth[pix] = static_cast<float>(z);
      point[pix] = (p * (z / p.z())).cast<float>();
    }
}

// One frame: the background (the scene without the object), the moved object and the board,
// through a z-buffer; background pixels next to object pixels and behind them are hidden (the
// object's points are sparser than pixels once it comes closer). Returns the object's pixels.
int render_frame(const RenderContext& c, const Eigen::Isometry3d& world_from_object,
                 const Board* board, int frame, pcl::PointCloud<pcl::PointXYZRGB>& img) {
  const sdk::CameraIntrinsics& K = c.scene->K;
  const sdk::PointCloud& model = *c.model;
  const auto& sxyz = c.scene->scene.cloud.xyz;
  const auto& srgb = c.scene->scene.cloud.rgb;
  const int W = K.width, H = K.height;
  const float nanf = std::numeric_limits<float>::quiet_NaN();
  const Eigen::Isometry3d cam_from_obj = c.camera_from_world * world_from_object;
  std::vector<float> obj_depth(c.bg_depth.size(), kInf);
  std::vector<int> obj_index(c.bg_depth.size(), -1);
  std::vector<Eigen::Vector3f> moved(model.size());
  for (std::size_t i = 0; i < model.size(); ++i) {
    const Eigen::Vector3d q = cam_from_obj * Eigen::Vector3d(model.xyz[3 * i], model.xyz[3 * i + 1],
                                                             model.xyz[3 * i + 2]);
    moved[i] = q.cast<float>();
    if (q.z() <= 0.05) continue;
    const int u = static_cast<int>(std::lround(K.fx * q.x() / q.z() + K.cx));
    const int v = static_cast<int>(std::lround(K.fy * q.y() / q.z() + K.cy));
    if (u < 0 || v < 0 || u >= W || v >= H) continue;
    const std::size_t pix = static_cast<std::size_t>(v) * W + u;
    if (q.z() < obj_depth[pix]) {
      obj_depth[pix] = static_cast<float>(q.z());
      obj_index[pix] = static_cast<int>(i);
    }
  }
  std::vector<float> board_depth;
  std::vector<Eigen::Vector3f> board_point;
  if (board) {
    board_depth.assign(c.bg_depth.size(), kInf);
    board_point.resize(c.bg_depth.size());
    render_board(c, *board, frame, board_depth, board_point);
  }
  img.width = static_cast<std::uint32_t>(W);
  img.height = static_cast<std::uint32_t>(H);
  img.is_dense = false;
  img.resize(static_cast<std::size_t>(W) * H);
  int object_pixels = 0;
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const std::size_t pix = static_cast<std::size_t>(v) * W + u;
      pcl::PointXYZRGB& p = img[pix];
      p.x = p.y = p.z = nanf;
      p.r = p.g = p.b = 0;
      // Nearest object depth in the 3x3 neighbourhood: hides background seen through gaps.
      float near = obj_depth[pix];
      int near_index = -1, neighbours = 0;
      for (int dv = -1; dv <= 1; ++dv)
        for (int du = -1; du <= 1; ++du) {
          const int uu = u + du, vv = v + dv;
          if (uu < 0 || vv < 0 || uu >= W || vv >= H) continue;
          const std::size_t q = static_cast<std::size_t>(vv) * W + uu;
          if (obj_index[q] < 0) continue;
          ++neighbours;
          if (obj_depth[q] <= near) {
            near = obj_depth[q];
            near_index = obj_index[q];
          }
        }
      if (board && board_depth[pix] < std::min(near, c.bg_depth[pix])) {
        p.x = board_point[pix].x();
        p.y = board_point[pix].y();
        p.z = board_point[pix].z();
        p.r = 70;
        p.g = 110;
        p.b = 160;
      } else if (obj_index[pix] >= 0 && obj_depth[pix] <= c.bg_depth[pix]) {
        const int i = obj_index[pix];
        p.x = moved[i].x();
        p.y = moved[i].y();
        p.z = moved[i].z();
        p.r = model.rgb[3 * i];
        p.g = model.rgb[3 * i + 1];
        p.b = model.rgb[3 * i + 2];
        ++object_pixels;
      } else if (c.fill_holes && neighbours >= 4 && near <= c.bg_depth[pix]) {
        // A gap inside the object's surface (its points sparser than pixels, e.g. a face seen
        // more frontally than in the scan): the nearest neighbour's depth and colour on this
        // pixel's ray. Four of eight neighbours: pixels just outside a straight edge have three.
        const double x = (u - K.cx) / K.fx, y = (v - K.cy) / K.fy;
        p.x = static_cast<float>(x * near);
        p.y = static_cast<float>(y * near);
        p.z = near;
        p.r = model.rgb[3 * near_index];
        p.g = model.rgb[3 * near_index + 1];
        p.b = model.rgb[3 * near_index + 2];
        ++object_pixels;
      } else if (c.bg_index[pix] >= 0 && !(c.bg_depth[pix] > near + 0.02f)) {
        const int b = c.bg_index[pix];
        p.x = sxyz[3 * b];
        p.y = sxyz[3 * b + 1];
        p.z = sxyz[3 * b + 2];
        p.r = srgb[3 * b];
        p.g = srgb[3 * b + 1];
        p.b = srgb[3 * b + 2];
      }
    }
  }
  return object_pixels;
}

// ------------------------------------------------------------------ writing
bool write_frames(const BuildOptions& o, const RenderContext& c,
                  const std::vector<Eigen::Isometry3d>& traj, BuildResult& out,
                  std::string& error) {
  pcl::PCDWriter writer;
  const bool compressed = o.format == "binary_compressed";
  const bool occluded = o.occluder_first >= 0;
  for (std::size_t f = 0; f < traj.size(); ++f) {
    const int fi = static_cast<int>(f);
    if (std::find(o.drop.begin(), o.drop.end(), fi) != o.drop.end()) continue;
    std::optional<Board> board;
    if (occluded && fi >= o.occluder_first && fi <= o.occluder_last) {
      const int span = o.occluder_last - o.occluder_first;
      const double tau = span > 0 ? static_cast<double>(fi - o.occluder_first) / span : 0.5;
      board = place_board((c.camera_from_world * traj[f]).translation(), c.radius, tau);
    }
    pcl::PointCloud<pcl::PointXYZRGB> img;
    out.object_pixels.push_back(render_frame(c, traj[f], board ? &*board : nullptr, fi, img));
    char name[32];
    std::snprintf(name, sizeof name, "cloud%04zu.pcd", f);
    const std::string path = (fs::path(o.out_dir) / "frames" / name).string();
    const int rc =
        compressed ? writer.writeBinaryCompressed(path, img) : writer.writeBinary(path, img);
    if (rc < 0) {
      error = path + ": cannot write";
      return false;
    }
    out.frames.push_back(path);
  }
  return true;
}

// The model file: the fitted primitives, plus the unseen bottom face on the table and its
// environment constraint.
bool write_model(const BuildOptions& o, const Eigen::Vector3d& rest_t, FitResult& mr,
                 BuildResult& out, std::string& error) {
  const sdk::PointCloud& model = out.model;
  if (!save_pcd((fs::path(o.out_dir) / "model.pcd").string(), model, error)) return false;
  double xmin = 1e9, xmax = -1e9, ymin = 1e9, ymax = -1e9;
  for (std::size_t i = 0; i < model.size(); ++i) {
    xmin = std::min(xmin, static_cast<double>(model.xyz[3 * i]));
    xmax = std::max(xmax, static_cast<double>(model.xyz[3 * i]));
    ymin = std::min(ymin, static_cast<double>(model.xyz[3 * i + 1]));
    ymax = std::max(ymax, static_cast<double>(model.xyz[3 * i + 1]));
  }
  sdk::Primitive bottom;
  bottom.kind = sdk::PrimitiveKind::Plane;
  bottom.name = "bottom";
  bottom.point = {0.5 * (xmin + xmax), 0.5 * (ymin + ymax), -rest_t.z()};
  bottom.direction = {0, 0, -1};
  bottom.u = {1, 0, 0};
  bottom.v = {0, -1, 0};
  bottom.half_u = 0.5 * (xmax - xmin);
  bottom.half_v = 0.5 * (ymax - ymin);
  mr.primitives.push_back(bottom);
  out.model_primitives = mr.primitives;
  sdk::EnvironmentConstraint env;
  env.model_primitive = "bottom";
  env.scene_primitive = "support";
  const sdk::PointCloud surface = downsample(mr.cloud, 0.005);
  return write_model_yaml((fs::path(o.out_dir) / "model.yaml").string(),
                          "label" + std::to_string(o.label),
                          o.scene + " label " + std::to_string(o.label), mr, surface, error, {env});
}

// cameras.yaml (its path: the frames directory, or frames.txt when frames were dropped, so that
// the source reads the real stamps), frames.txt and sequence.txt.
void write_cameras(const BuildOptions& o, const BuildResult& out, std::size_t recorded,
                   const sdk::CameraIntrinsics& K) {
  const bool dropped = !o.drop.empty();
  char buf[512];
  const auto& p = out.world_from_camera;
  {
    std::ofstream c(fs::path(o.out_dir) / "cameras.yaml");
    std::snprintf(
        buf, sizeof buf,
        "# world_from_camera of the recording; world = the table's frame (z up)\n"
        "cameras:\n  - name: camera\n    pose: [%.9f, %.9f, %.9f, %.9f, %.9f, %.9f, %.9f]\n"
        "    path: %s\n",
        p.t[0], p.t[1], p.t[2], p.q[0], p.q[1], p.q[2], p.q[3], dropped ? "frames.txt" : "frames");
    c << buf;
  }
  {
    std::ofstream l(fs::path(o.out_dir) / "frames.txt");
    l << "# stamp file (written frames; dropped ones are missing)\n";
    for (std::size_t i = 0; i < out.frames.size(); ++i) {
      std::snprintf(buf, sizeof buf, "%.6f frames/%s\n", out.groundtruth[i].stamp,
                    fs::path(out.frames[i]).filename().string().c_str());
      l << buf;
    }
  }
  std::ofstream info(fs::path(o.out_dir) / "sequence.txt");
  if (o.frames > 0)
    std::snprintf(
        buf, sizeof buf,
        "scene %s\nlabel %u\nframes %zu (path, seed %llu, %.2f mm %.2f deg per frame, "
        "%zu written)\nrate_hz %.3f\n"
        "intrinsics fx %.2f fy %.2f cx %.2f cy %.2f\ntable_rms_mm %.3f\nmodel_points %zu\n",
        o.scene.c_str(), o.label, recorded, static_cast<unsigned long long>(o.path_seed),
        o.speed_mm, o.speed_deg, out.frames.size(), o.rate_hz, K.fx, K.fy, K.cx, K.cy,
        1e3 * out.table_rms, out.model.size());
  else
    std::snprintf(
        buf, sizeof buf,
        "scene %s\nlabel %u\nframes %zu (free %d, slide %d)\nrate_hz %.3f\n"
        "intrinsics fx %.2f fy %.2f cx %.2f cy %.2f\ntable_rms_mm %.3f\nmodel_points %zu\n",
        o.scene.c_str(), o.label, recorded, std::max(2, o.frames_free), std::max(0, o.frames_slide),
        o.rate_hz, K.fx, K.fy, K.cx, K.cy, 1e3 * out.table_rms, out.model.size());
  info << buf;
  std::snprintf(buf, sizeof buf, "camera_pose %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", p.t[0], p.t[1],
                p.t[2], p.q[0], p.q[1], p.q[2], p.q[3]);
  info << buf;
}

bool write_events(const std::string& dir, const SequenceEvents& ev, std::string& error) {
  const std::string path = (fs::path(dir) / "events.yaml").string();
  std::ofstream e(path);
  if (!e) {
    error = path + ": cannot write";
    return false;
  }
  char buf[256];
  e << "# What happens when (frames are recorded frames: frame = round(stamp * rate_hz)).\n";
  std::snprintf(buf, sizeof buf, "rate_hz: %.6g\nframes: %d\nwritten: %d\n", ev.rate_hz, ev.frames,
                ev.frames - static_cast<int>(ev.drops.size()));
  e << buf << "jumps: [";
  for (std::size_t i = 0; i < ev.jumps.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%s{frame: %d, cm: %.6g, deg: %.6g}", i ? ", " : "",
                  ev.jumps[i].frame, ev.jumps[i].cm, ev.jumps[i].deg);
    e << buf;
  }
  e << "]\n";
  if (ev.lift_first >= 0) {
    std::snprintf(buf, sizeof buf, "lift: {first: %d, last: %d, height: %.6g}\n", ev.lift_first,
                  ev.lift_last, ev.lift_height);
    e << buf;
  }
  if (ev.occlusion_first >= 0) {
    std::snprintf(buf, sizeof buf, "occlusion: {first: %d, last: %d}\n", ev.occlusion_first,
                  ev.occlusion_last);
    e << buf;
  }
  e << "drops: [";
  for (std::size_t i = 0; i < ev.drops.size(); ++i) e << (i ? ", " : "") << ev.drops[i];
  e << "]\nholds: [";
  for (std::size_t i = 0; i < ev.holds.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%s{first: %d, last: %d}", i ? ", " : "", ev.holds[i].first,
                  ev.holds[i].last);
    e << buf;
  }
  e << "]\n# the ground truth per recorded frame, jump and held frames left out\n";
  std::snprintf(buf, sizeof buf, "mean_mm: %.4f\nmax_mm: %.4f\nmean_deg: %.4f\nmax_deg: %.4f\n",
                ev.mean_mm, ev.max_mm, ev.mean_deg, ev.max_deg);
  e << buf;
  if (!e) {
    error = path + ": cannot write";
    return false;
  }
  return true;
}

bool parse_int(const std::string& s, int& v) {
  char* end = nullptr;
  const long x = std::strtol(s.c_str(), &end, 10);
  if (s.empty() || *end != '\0') return false;
  v = static_cast<int>(x);
  return true;
}
bool parse_double(const std::string& s, double& v) {
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  return !s.empty() && *end == '\0' && std::isfinite(v);
}
std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string t;
  std::istringstream ss(s);
  while (std::getline(ss, t, sep)) out.push_back(t);
  if (!s.empty() && s.back() == sep) out.emplace_back();
  return out;
}
}  // namespace

bool parse_jump(const std::string& text, BuildOptions::Jump& out, std::string& error) {
  const auto p = split(text, ':');
  if (p.size() != 3 || !parse_int(p[0], out.frame) || !parse_double(p[1], out.cm) ||
      !parse_double(p[2], out.deg)) {
    error = "jump '" + text + "': expected FRAME:CM:DEG (e.g. 40:5:15)";
    return false;
  }
  return true;
}

bool parse_frame_list(const std::string& text, std::vector<int>& out, std::string& error) {
  out.clear();
  for (const auto& t : split(text, ',')) {
    int v = 0;
    if (!parse_int(t, v)) {
      error = "frame list '" + text + "': expected F1,F2,... (integers)";
      return false;
    }
    out.push_back(v);
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return true;
}

bool parse_frame_range(const std::string& text, int& first, int& last, std::string& error) {
  const auto p = split(text, ':');
  if (p.size() != 2 || !parse_int(p[0], first) || !parse_int(p[1], last) || first < 0 ||
      last < first) {
    error = "frame range '" + text + "': expected FROM:TO with 0 <= FROM <= TO";
    return false;
  }
  return true;
}

namespace {

// The object's trajectory (a path over the table, or the two built-in segments), its events, and
// the ground truth of the frames recorded (all but the dropped ones).
bool plan_trajectory(const BuildOptions& o, const ScenePart& s,
                     const Eigen::Isometry3d& camera_from_world, const Eigen::Vector3d& rest_t,
                     BuildResult& out, std::vector<Eigen::Isometry3d>& traj, TableArea& area,
                     std::string& error) {
  SequenceEvents& ev = out.events;
  // The two segments need no table extent (the occluder only the object's radius, set first).
  std::string area_error;
  if (!table_area(o, s, out.model, rest_t.z(), camera_from_world, area, area_error) &&
      o.frames > 0) {
    error = o.scene + ": " + area_error;
    return false;
  }
  if (o.frames > 0) {
    PathGenerator gen(o, area, rest_t);
    if (!gen.run(traj, ev, error)) {
      error = o.scene + ": label " + std::to_string(o.label) + ": " + error;
      return false;
    }
    if (ev.lift_first >= 0) ev.lift_height = o.lift_off;
  } else {
    traj = two_segment_trajectory(o, rest_t);
  }
  ev.rate_hz = o.rate_hz;
  ev.frames = static_cast<int>(traj.size());
  ev.drops = o.drop;
  if (o.occluder_first >= 0) {
    ev.occlusion_first = o.occluder_first;
    ev.occlusion_last = o.occluder_last;
  }
  trajectory_speed(traj, ev);
  for (std::size_t i = 0; i < traj.size(); ++i) {
    if (std::find(o.drop.begin(), o.drop.end(), static_cast<int>(i)) != o.drop.end()) continue;
    out.groundtruth.push_back(TimedPose{static_cast<double>(i) / o.rate_hz, pose(traj[i])});
    out.recorded.push_back(static_cast<int>(i));
  }
  return true;
}

// The sequence folder: frames, ground truth, model, cameras and events.
bool write_sequence(const BuildOptions& o, const ScenePart& s,
                    const Eigen::Isometry3d& camera_from_world, const Eigen::Vector3d& rest_t,
                    FitResult& mr, const std::vector<Eigen::Isometry3d>& traj,
                    const TableArea& area, BuildResult& out, std::string& error) {
  std::error_code ec;
  fs::create_directories(fs::path(o.out_dir) / "frames", ec);
  if (ec) {
    error = o.out_dir + ": cannot create: " + ec.message();
    return false;
  }
  RenderContext rc;
  rc.scene = &s;
  rc.model = &out.model;
  rc.camera_from_world = camera_from_world;
  rc.radius = area.radius;
  rc.seed = o.path_seed;
  rc.fill_holes = o.frames > 0;
  init_background(rc);
  if (!write_frames(o, rc, traj, out, error)) return false;
  if (!write_tum((fs::path(o.out_dir) / "groundtruth.txt").string(), out.groundtruth, error))
    return false;
  if (!write_model(o, rest_t, mr, out, error)) return false;
  write_cameras(o, out, traj.size(), s.K);
  return write_events(o.out_dir, out.events, error);
}

}  // namespace

bool build_sequence(const BuildOptions& o, BuildResult& out, std::string& error) {
  if (!check_options(o, error)) return false;
  out = BuildResult{};
  ScenePart s;
  if (!load_scene(o, s, out.note, error)) return false;
  Eigen::Isometry3d camera_from_world;
  if (!fit_world(o, s, out, camera_from_world, error)) return false;
  const Eigen::Isometry3d world_from_camera = camera_from_world.inverse();
  Eigen::Vector3d rest_t;
  FitResult mr;
  if (!make_model(o, s, world_from_camera, out, rest_t, mr, error)) return false;
  std::vector<Eigen::Isometry3d> traj;
  TableArea area;
  if (!plan_trajectory(o, s, camera_from_world, rest_t, out, traj, area, error)) return false;
  if (o.out_dir.empty()) return true;
  return write_sequence(o, s, camera_from_world, rest_t, mr, traj, area, out, error);
}

}  // namespace tpsc::seq
