// Model files from fitted primitives; meshes sampled to points.
#include <pcl/filters/voxel_grid.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "tpsc/model/model.h"
#include "tpsc/sdk/pcl_interop.h"
#include "tpsc/sequence/cloud_io.h"
#include "tpsc/sequence/fit.h"

namespace tpsc::seq {
namespace fs = std::filesystem;

namespace {
std::string v3(const sdk::Vec3& v) {
  char b[128];
  std::snprintf(b, sizeof b, "[%.6f, %.6f, %.6f]", v[0], v[1], v[2]);
  return b;
}
}  // namespace

sdk::PointCloud downsample(const sdk::PointCloud& in, double leaf) {
  if (leaf <= 0 || in.empty()) return in;
  sdk::PclCloud::Ptr pc(new sdk::PclCloud);
  sdk::to_pcl(in, *pc);
  pcl::VoxelGrid<sdk::PclPoint> vg;
  vg.setInputCloud(pc);
  const float l = static_cast<float>(leaf);
  vg.setLeafSize(l, l, l);
  sdk::PclCloud down;
  vg.filter(down);
  sdk::PointCloud out;
  out.frame_id = in.frame_id;
  out.viewpoints = in.viewpoints;
  sdk::from_pcl(down, out, in.has_normals(), in.has_colors(), false);
  if (out.has_normals()) {
    for (std::size_t i = 0; i < out.size(); ++i) {
      float* n = &out.normal[3 * i];
      const float len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      if (len > 1e-6f)
        for (int k = 0; k < 3; ++k) n[k] /= len;
    }
  }
  return out;
}

bool fitted_symmetry_axis(const FitResult& fit, sdk::Vec3& axis, sdk::Vec3& point) {
  long long total = 0;
  const sdk::Primitive* best = nullptr;  // the largest cylinder
  for (const auto& p : fit.primitives) {
    total += p.inliers;
    if (p.kind == sdk::PrimitiveKind::Cylinder && (!best || p.inliers > best->inliers)) best = &p;
  }
  if (!best || 5 * best->inliers < total) return false;  // a spurious cylinder on a box is small
  axis = best->direction;
  const double n = std::sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
  if (!(n > 0)) return false;
  for (double& a : axis) a /= n;
  // What turns with the cylinder: itself, cylinders parallel to it (rims) and planes normal to it
  // (its caps, e.g. a tin's lid); they must hold at least half of all the inliers.
  long long symmetric = 0;
  for (const auto& p : fit.primitives) {
    const double c =
        std::fabs(p.direction[0] * axis[0] + p.direction[1] * axis[1] + p.direction[2] * axis[2]) /
        std::max(1e-12,
                 std::sqrt(p.direction[0] * p.direction[0] + p.direction[1] * p.direction[1] +
                           p.direction[2] * p.direction[2]));
    if (c > std::cos(10.0 * M_PI / 180.0)) symmetric += p.inliers;
  }
  if (2 * symmetric < total) return false;
  // Canonical sign (first non-zero component positive) and the axis point nearest the origin.
  for (int k = 0; k < 3; ++k)
    if (std::fabs(axis[k]) > 1e-9) {
      if (axis[k] < 0)
        for (double& a : axis) a = -a;
      break;
    }
  const double d = best->point[0] * axis[0] + best->point[1] * axis[1] + best->point[2] * axis[2];
  for (int k = 0; k < 3; ++k) point[k] = best->point[k] - d * axis[k];
  return true;
}

bool write_model_yaml(const std::string& path, const std::string& name, const std::string& source,
                      const FitResult& fit, const sdk::PointCloud& surface, std::string& error,
                      const std::vector<sdk::EnvironmentConstraint>& environment) {
  const fs::path yaml(path);
  const std::string surface_name = yaml.stem().string() + ".surface.pcd";
  const fs::path surface_path = yaml.parent_path() / surface_name;
  if (!yaml.parent_path().empty()) {
    std::error_code ec;
    fs::create_directories(yaml.parent_path(), ec);
  }
  if (!save_pcd(surface_path.string(), surface, error)) return false;
  std::ofstream f(path);
  if (!f) {
    error = path + ": cannot write";
    return false;
  }
  f << "# Fitted by `tpsc model fit` from " << source << " (" << fit.cloud.size()
    << " points after downsampling).\n"
    << "# Object frame = the frame of the input cloud. Primitives: planes (point = face centre,\n"
    << "# outward normal, half_size) and cylinders (axis, radius, height range along the axis "
       "from\n"
    << "# point), each with the RMS of its fit. Add primitives the scan never saw (e.g. a bottom\n"
    << "# face) under `primitives:` and environment constraints under `environment:` "
       "(docs/models.md).\n";
  f << "name: " << name << "\n";
  f << "description: \"fitted from " << fs::path(source).filename().string() << ": ";
  int planes = 0, cyls = 0;
  for (const auto& p : fit.primitives) (p.kind == sdk::PrimitiveKind::Plane ? planes : cyls)++;
  f << planes << " planes, " << cyls << " cylinders\"\n";
  f << "primitives:\n";
  for (std::size_t k = 0; k < fit.primitives.size(); ++k) {
    const sdk::Primitive& p = fit.primitives[k];
    double rgb[3] = {0, 0, 0};
    std::size_t n = 0;
    if (fit.cloud.has_colors()) {
      for (std::uint32_t i : p.inlier_indices) {
        for (int c = 0; c < 3; ++c) rgb[c] += fit.cloud.rgb[3 * i + c];
        ++n;
      }
    }
    char col[64] = "";
    if (n)
      std::snprintf(col, sizeof col, ", color: [%d, %d, %d]", static_cast<int>(rgb[0] / n + 0.5),
                    static_cast<int>(rgb[1] / n + 0.5), static_cast<int>(rgb[2] / n + 0.5));
    char b[512];
    if (p.kind == sdk::PrimitiveKind::Plane) {
      std::snprintf(
          b, sizeof b,
          "  - {name: %s, type: plane, point: %s, normal: %s, u: %s, half_size: [%.6f, %.6f]%s}",
          p.name.c_str(), v3(p.point).c_str(), v3(p.direction).c_str(), v3(p.u).c_str(),
          std::max(p.half_u, 1e-4), std::max(p.half_v, 1e-4), col);
    } else {
      std::snprintf(b, sizeof b,
                    "  - {name: %s, type: cylinder, point: %s, axis: %s, radius: %.6f, height: "
                    "[%.6f, %.6f]%s}",
                    p.name.c_str(), v3(p.point).c_str(), v3(p.direction).c_str(), p.radius, p.h_min,
                    std::max(p.h_max, p.h_min + 1e-4), col);
    }
    f << b << "  # " << p.inliers << " inliers, rms "
      << std::to_string(1e3 * p.fit_rms).substr(0, 5) << " mm\n";
  }
  f << "surface: {file: " << surface_name << "}  # " << surface.size()
    << " points with normals and colours\n";
  sdk::Vec3 axis, on_axis;
  if (fitted_symmetry_axis(fit, axis, on_axis)) {
    char b[256];
    std::snprintf(b, sizeof b,
                  "symmetry: [%s]  # axis of the dominant cylinder (through %s): rotation about "
                  "it is reported apart (texture not modelled); delete to count it\n",
                  v3(axis).c_str(), v3(on_axis).c_str());
    f << b;
  }
  if (environment.empty()) {
    f << "# environment:\n#   - {model: <a plane above, or one you add>, scene: support, type: "
         "coincident}\n";
  } else {
    f << "environment:\n";
    for (const auto& e : environment)
      f << "  - {model: " << e.model_primitive << ", scene: " << e.scene_primitive
        << ", type: " << e.type
        << (e.type == "distance" ? ", distance: " + std::to_string(e.distance) : std::string())
        << "}\n";
  }
  if (!f) {
    error = path + ": write failed";
    return false;
  }
  return true;
}

bool load_cloud_or_mesh(const std::string& path, double mesh_spacing, sdk::PointCloud& out,
                        std::string& error) {
  if (model::is_mesh_file(path)) return model::sample_mesh(path, mesh_spacing, out, error);
  LoadedCloud c;
  if (!load_cloud(path, c, error)) return false;
  out = std::move(c.cloud);
  out.frame_id = "object";
  return true;
}

}  // namespace tpsc::seq
