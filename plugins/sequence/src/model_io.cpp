// Model files from fitted primitives; meshes sampled to points.
#include <pcl/PolygonMesh.h>
#include <pcl/console/print.h>
#include <pcl/conversions.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/vtk_lib_io.h>

#include <Eigen/Geometry>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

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
std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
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

bool sample_mesh(const std::string& path, double spacing, sdk::PointCloud& out,
                 std::string& error) {
  out = sdk::PointCloud{};
  out.frame_id = "object";
  if (!fs::exists(path)) {
    error = path + ": no such file";
    return false;
  }
  pcl::PolygonMesh mesh;
  {
    const auto old = pcl::console::getVerbosityLevel();
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
    int ok = 0;
    try {
      ok = pcl::io::loadPolygonFile(path, mesh);
    } catch (const std::exception& e) {
      ok = 0;
    }
    pcl::console::setVerbosityLevel(old);
    if (ok <= 0 || mesh.polygons.empty()) {
      error = path + ": not a readable triangle mesh (PLY, OBJ or STL with faces)";
      return false;
    }
  }
  pcl::PointCloud<pcl::PointXYZRGB> v;
  bool colors = false;
  for (const auto& fl : mesh.cloud.fields)
    if (fl.name == "rgb" || fl.name == "rgba") colors = true;
  if (colors) {
    pcl::fromPCLPointCloud2(mesh.cloud, v);
  } else {
    pcl::PointCloud<pcl::PointXYZ> xyz;
    pcl::fromPCLPointCloud2(mesh.cloud, xyz);
    v.resize(xyz.size());
    for (std::size_t i = 0; i < xyz.size(); ++i) {
      v[i].x = xyz[i].x;
      v[i].y = xyz[i].y;
      v[i].z = xyz[i].z;
    }
  }
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const double cell = spacing * spacing;
  for (const auto& poly : mesh.polygons) {
    const auto& idx = poly.vertices;
    for (std::size_t k = 1; k + 1 < idx.size(); ++k) {  // fan triangulation
      const std::uint32_t ia = idx[0], ib = idx[k], ic = idx[k + 1];
      if (ia >= v.size() || ib >= v.size() || ic >= v.size()) continue;
      const Eigen::Vector3d a = v[ia].getVector3fMap().cast<double>();
      const Eigen::Vector3d b = v[ib].getVector3fMap().cast<double>();
      const Eigen::Vector3d c = v[ic].getVector3fMap().cast<double>();
      const Eigen::Vector3d cr = (b - a).cross(c - a);
      const double area = 0.5 * cr.norm();
      if (!(area > 0)) continue;
      const Eigen::Vector3d n = cr.normalized();
      // Expected count area / cell; the fractional part by a draw (unbiased, deterministic).
      const double expect = area / cell;
      int count = static_cast<int>(expect);
      if (U(rng) < expect - count) ++count;
      for (int s = 0; s < count; ++s) {
        double r1 = U(rng), r2 = U(rng);
        if (r1 + r2 > 1) {
          r1 = 1 - r1;
          r2 = 1 - r2;
        }
        const Eigen::Vector3d p = a + r1 * (b - a) + r2 * (c - a);
        for (int j = 0; j < 3; ++j) {
          out.xyz.push_back(static_cast<float>(p[j]));
          out.normal.push_back(static_cast<float>(n[j]));
        }
        if (colors) {
          const auto& va = v[ia];
          const auto& vb = v[ib];
          const auto& vc = v[ic];
          const double w0 = 1 - r1 - r2;
          out.rgb.push_back(static_cast<std::uint8_t>(w0 * va.r + r1 * vb.r + r2 * vc.r + 0.5));
          out.rgb.push_back(static_cast<std::uint8_t>(w0 * va.g + r1 * vb.g + r2 * vc.g + 0.5));
          out.rgb.push_back(static_cast<std::uint8_t>(w0 * va.b + r1 * vb.b + r2 * vc.b + 0.5));
        }
      }
    }
  }
  if (out.empty()) {
    error = path + ": the mesh has no area to sample at spacing " + std::to_string(spacing) + " m";
    return false;
  }
  // Outward normals for closed meshes whose winding is inconsistent: orient away from the centroid.
  Eigen::Vector3d cen = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < out.size(); ++i)
    cen += Eigen::Vector3d(out.xyz[3 * i], out.xyz[3 * i + 1], out.xyz[3 * i + 2]);
  cen /= static_cast<double>(out.size());
  std::size_t inward = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const Eigen::Vector3d p(out.xyz[3 * i], out.xyz[3 * i + 1], out.xyz[3 * i + 2]);
    const Eigen::Vector3d n(out.normal[3 * i], out.normal[3 * i + 1], out.normal[3 * i + 2]);
    if (n.dot(p - cen) < 0) ++inward;
  }
  if (inward * 2 > out.size())  // wound inside out
    for (float& x : out.normal) x = -x;
  return true;
}

bool load_cloud_or_mesh(const std::string& path, double mesh_spacing, sdk::PointCloud& out,
                        std::string& error) {
  const std::string ext = lower(fs::path(path).extension().string());
  if (ext == ".obj" || ext == ".stl") return sample_mesh(path, mesh_spacing, out, error);
  if (ext == ".ply") {
    // A PLY with faces is a mesh; without, a cloud.
    std::ifstream in(path, std::ios::binary);
    std::string line;
    bool faces = false;
    for (int i = 0; i < 64 && std::getline(in, line); ++i) {
      if (line.rfind("element face", 0) == 0) {
        std::istringstream ss(line.substr(12));
        long long n = 0;
        ss >> n;
        faces = n > 0;
      }
      if (line.rfind("end_header", 0) == 0) break;
    }
    if (faces) return sample_mesh(path, mesh_spacing, out, error);
  }
  LoadedCloud c;
  if (!load_cloud(path, c, error)) return false;
  out = std::move(c.cloud);
  out.frame_id = "object";
  return true;
}

}  // namespace tpsc::seq
