#include "tpsc/sequence/builder.h"

#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>

#include "tpsc/sequence/cloud_io.h"
#include "tpsc/sequence/fit.h"

namespace tpsc::seq {
namespace fs = std::filesystem;

namespace {
constexpr double kDeg = M_PI / 180.0;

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
}  // namespace

bool build_sequence(const BuildOptions& o, BuildResult& out, std::string& error) {
  if (o.format != "binary" && o.format != "binary_compressed") {
    error = "make-sequence: format '" + o.format + "': expected binary or binary_compressed";
    return false;
  }
  out = BuildResult{};
  LoadedCloud scene;
  LoadOptions scene_options;
  scene_options.require_color = true;
  scene_options.keep_normals = false;
  scene_options.keep_labels = true;
  if (!load_cloud(o.scene, scene, error, scene_options)) return false;
  if (!scene.organized()) {
    error = o.scene + ": the builder needs an organized scene (height > 1)";
    return false;
  }
  if (scene.label.empty()) {
    error = o.scene + ": no 'label' field: cannot cut an object out";
    return false;
  }
  if (!scene.intrinsics) {
    error = o.scene + ": cannot fit camera intrinsics to the organized cloud";
    return false;
  }
  const sdk::CameraIntrinsics K = *scene.intrinsics;
  const std::size_t n = scene.cloud.size();
  sdk::PointCloud object, table;
  std::vector<std::size_t> background;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t l = scene.label[i];
    if (l == o.label) {
      object.xyz.insert(object.xyz.end(), &scene.cloud.xyz[3 * i], &scene.cloud.xyz[3 * i + 3]);
      object.rgb.insert(object.rgb.end(), &scene.cloud.rgb[3 * i], &scene.cloud.rgb[3 * i + 3]);
    } else {
      background.push_back(i);
      if (l >= 1 && l <= o.table_label_max) {
        table.xyz.insert(table.xyz.end(), &scene.cloud.xyz[3 * i], &scene.cloud.xyz[3 * i + 3]);
      }
    }
  }
  if (object.size() < 100) {
    error = o.scene + ": label " + std::to_string(o.label) + " has " +
            std::to_string(object.size()) + " points (need >= 100)";
    return false;
  }
  if (table.size() < 1000) {
    error = o.scene + ": no table (labels 1.." + std::to_string(o.table_label_max) + ")";
    return false;
  }
  // The table plane, normal towards the camera.
  FitOptions fo;
  fo.cylinders = false;
  fo.max_primitives = 1;
  fo.leaf = 0.01;
  fo.viewpoint = std::array<float, 3>{0, 0, 0};
  FitResult tr;
  if (!fit_primitives(table, fo, tr, error)) {
    error = o.scene + ": table plane: " + error;
    return false;
  }
  const sdk::Primitive& tp = tr.primitives[0];
  out.table_rms = tp.fit_rms;
  const Eigen::Vector3d nz(tp.direction[0], tp.direction[1], tp.direction[2]);
  const Eigen::Vector3d p0(tp.point[0], tp.point[1], tp.point[2]);
  // Origin: the optical axis (0,0,1) meets the plane n·(x - p0) = 0.
  const double s = nz.dot(p0) / nz.z();
  const Eigen::Vector3d origin(0, 0, s);
  Eigen::Vector3d ex = Eigen::Vector3d::UnitX() - nz.x() * nz;
  ex.normalize();
  const Eigen::Vector3d ey = nz.cross(ex);
  Eigen::Isometry3d camera_from_world = Eigen::Isometry3d::Identity();
  camera_from_world.linear().col(0) = ex;
  camera_from_world.linear().col(1) = ey;
  camera_from_world.linear().col(2) = nz;
  camera_from_world.translation() = origin;
  const Eigen::Isometry3d world_from_camera = camera_from_world.inverse();
  out.world_from_camera = pose(world_from_camera);
  out.table = tp;
  {
    const Eigen::Vector3d pw = world_from_camera * p0, nw = world_from_camera.linear() * nz;
    out.table.point = {pw.x(), pw.y(), pw.z()};
    out.table.direction = {nw.x(), nw.y(), nw.z()};
  }

  // Object: normals (towards the sensor), then into the object frame.
  compute_normals(object, 20, std::array<float, 3>{0, 0, 0});
  Eigen::Vector3d cw = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> pw(object.size()), nw(object.size());
  for (std::size_t i = 0; i < object.size(); ++i) {
    pw[i] = world_from_camera *
            Eigen::Vector3d(object.xyz[3 * i], object.xyz[3 * i + 1], object.xyz[3 * i + 2]);
    nw[i] =
        world_from_camera.linear() *
        Eigen::Vector3d(object.normal[3 * i], object.normal[3 * i + 1], object.normal[3 * i + 2]);
    cw += pw[i];
  }
  cw /= static_cast<double>(object.size());
  // Object origin at the centre of its bounding box in the world (table) axes, as the model
  // library's shapes have it: half the object's height above the table.
  Eigen::Vector3d lo = pw[0], hi = pw[0];
  for (const auto& q : pw) {
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  Eigen::Vector3d rest_t(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()),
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
  FitResult mr;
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
  {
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
  }

  // Trajectory. Segment 1: from lifted, tilted and displaced to resting at `mid`, with a wobble;
  // segment 2: slides on the table from `mid` to `end`.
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
  for (std::size_t i = 0; i < traj.size(); ++i)
    out.groundtruth.push_back(TimedPose{static_cast<double>(i) / o.rate_hz, pose(traj[i])});

  if (o.out_dir.empty()) return true;
  std::error_code ec;
  fs::create_directories(fs::path(o.out_dir) / "frames", ec);
  if (ec) {
    error = o.out_dir + ": cannot create: " + ec.message();
    return false;
  }

  // Render every frame: background (the scene without the object) and the moved object, through
  // a z-buffer; background pixels next to object pixels and behind them are hidden (the object's
  // points are sparser than pixels once it comes closer).
  const int W = K.width, H = K.height;
  const float nanf = std::numeric_limits<float>::quiet_NaN();
  std::vector<float> bg_depth(static_cast<std::size_t>(W) * H,
                              std::numeric_limits<float>::infinity());
  std::vector<int> bg_index(static_cast<std::size_t>(W) * H, -1);
  for (std::size_t b : background) {
    const std::uint32_t pix = scene.pixel[b];
    if (pix >= bg_depth.size()) continue;
    bg_depth[pix] = scene.cloud.xyz[3 * b + 2];
    bg_index[pix] = static_cast<int>(b);
  }
  pcl::PCDWriter writer;
  const bool compressed = o.format == "binary_compressed";
  for (std::size_t f = 0; f < traj.size(); ++f) {
    const Eigen::Isometry3d cam_from_obj = camera_from_world * traj[f];
    std::vector<float> obj_depth(bg_depth.size(), std::numeric_limits<float>::infinity());
    std::vector<int> obj_index(bg_depth.size(), -1);
    std::vector<Eigen::Vector3f> moved(model.size());
    for (std::size_t i = 0; i < model.size(); ++i) {
      const Eigen::Vector3d q =
          cam_from_obj *
          Eigen::Vector3d(model.xyz[3 * i], model.xyz[3 * i + 1], model.xyz[3 * i + 2]);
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
    pcl::PointCloud<pcl::PointXYZRGB> img;
    img.width = static_cast<std::uint32_t>(W);
    img.height = static_cast<std::uint32_t>(H);
    img.is_dense = false;
    img.resize(static_cast<std::size_t>(W) * H);
    for (int v = 0; v < H; ++v) {
      for (int u = 0; u < W; ++u) {
        const std::size_t pix = static_cast<std::size_t>(v) * W + u;
        pcl::PointXYZRGB& p = img[pix];
        p.x = p.y = p.z = nanf;
        p.r = p.g = p.b = 0;
        // Nearest object depth in the 3x3 neighbourhood: hides background seen through gaps.
        float near = obj_depth[pix];
        for (int dv = -1; dv <= 1; ++dv)
          for (int du = -1; du <= 1; ++du) {
            const int uu = u + du, vv = v + dv;
            if (uu < 0 || vv < 0 || uu >= W || vv >= H) continue;
            near = std::min(near, obj_depth[static_cast<std::size_t>(vv) * W + uu]);
          }
        if (obj_index[pix] >= 0 && obj_depth[pix] <= bg_depth[pix]) {
          const int i = obj_index[pix];
          p.x = moved[i].x();
          p.y = moved[i].y();
          p.z = moved[i].z();
          p.r = model.rgb[3 * i];
          p.g = model.rgb[3 * i + 1];
          p.b = model.rgb[3 * i + 2];
        } else if (bg_index[pix] >= 0 && !(bg_depth[pix] > near + 0.02f)) {
          const int b = bg_index[pix];
          p.x = scene.cloud.xyz[3 * b];
          p.y = scene.cloud.xyz[3 * b + 1];
          p.z = scene.cloud.xyz[3 * b + 2];
          p.r = scene.cloud.rgb[3 * b];
          p.g = scene.cloud.rgb[3 * b + 1];
          p.b = scene.cloud.rgb[3 * b + 2];
        }
      }
    }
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
  if (!write_tum((fs::path(o.out_dir) / "groundtruth.txt").string(), out.groundtruth, error))
    return false;
  if (!save_pcd((fs::path(o.out_dir) / "model.pcd").string(), model, error)) return false;
  {
    // The model file: the fitted primitives, plus the unseen bottom face on the table and its
    // environment constraint.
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
    if (!write_model_yaml((fs::path(o.out_dir) / "model.yaml").string(),
                          "label" + std::to_string(o.label),
                          o.scene + " label " + std::to_string(o.label), mr, surface, error, {env}))
      return false;
  }
  {
    std::ofstream c(fs::path(o.out_dir) / "cameras.yaml");
    char buf[512];
    const auto& p = out.world_from_camera;
    std::snprintf(
        buf, sizeof buf,
        "# world_from_camera of the recording; world = the table's frame (z up)\n"
        "cameras:\n  - name: camera\n    pose: [%.9f, %.9f, %.9f, %.9f, %.9f, %.9f, %.9f]\n"
        "    path: frames\n",
        p.t[0], p.t[1], p.t[2], p.q[0], p.q[1], p.q[2], p.q[3]);
    c << buf;
    std::ofstream info(fs::path(o.out_dir) / "sequence.txt");
    std::snprintf(
        buf, sizeof buf,
        "scene %s\nlabel %u\nframes %zu (free %d, slide %d)\nrate_hz %.3f\n"
        "intrinsics fx %.2f fy %.2f cx %.2f cy %.2f\ntable_rms_mm %.3f\nmodel_points %zu\n",
        o.scene.c_str(), o.label, traj.size(), n1, n2, o.rate_hz, K.fx, K.fy, K.cx, K.cy,
        1e3 * out.table_rms, model.size());
    info << buf;
    std::snprintf(buf, sizeof buf, "camera_pose %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", p.t[0],
                  p.t[1], p.t[2], p.q[0], p.q[1], p.q[2], p.q[3]);
    info << buf;
  }
  return true;
}

}  // namespace tpsc::seq
