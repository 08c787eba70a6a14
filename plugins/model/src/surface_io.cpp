// Model surfaces from files: clouds here (PCD through PCL, PLY by mesh_formats.cpp), meshes sampled
// in mesh_io.cpp (the translation units of tpsc_model_core that include PCL).
#include <pcl/PCLPointCloud2.h>
#include <pcl/common/io.h>
#include <pcl/console/print.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>

#include "tpsc/model/mesh_formats.h"
#include "tpsc/model/model.h"

namespace tpsc::model {
namespace {

bool has_field(const pcl::PCLPointCloud2& c, const std::string& name) {
  return std::any_of(c.fields.begin(), c.fields.end(),
                     [&](const pcl::PCLPointField& f) { return f.name == name; });
}

// The PLY's vertices as PCL points; none when it has no x y z.
pcl::PointCloud<pcl::PointXYZRGBNormal> cloud_of(const PlyData& ply, bool& normals, bool& colors) {
  pcl::PointCloud<pcl::PointXYZRGBNormal> cloud;
  const PlyProperty* xyz[3] = {ply.find("x"), ply.find("y"), ply.find("z")};
  const PlyProperty* n[3] = {ply.find("normal_x"), ply.find("normal_y"), ply.find("normal_z")};
  const PlyProperty* c[3] = {ply.find("red"), ply.find("green"), ply.find("blue")};
  if (!xyz[0] || !xyz[1] || !xyz[2]) return cloud;
  normals = n[0] && n[1] && n[2];
  colors = c[0] && c[1] && c[2];
  auto f = [&](const PlyProperty* p, std::size_t v) {
    const double x = ply.value(*p, v);
    return std::fabs(x) <= std::numeric_limits<float>::max() ? static_cast<float>(x)
                                                             : std::nanf("");
  };
  auto channel = [&](const PlyProperty* p, std::size_t v) {
    const double x = ply.value(*p, v);
    return static_cast<std::uint8_t>(x > 0 ? std::min(x, 255.0) : 0.0);
  };
  cloud.resize(ply.vertices);
  for (std::size_t v = 0; v < ply.vertices; ++v) {
    auto& p = cloud[v];
    p.x = f(xyz[0], v);
    p.y = f(xyz[1], v);
    p.z = f(xyz[2], v);
    if (normals) {
      p.normal_x = f(n[0], v);
      p.normal_y = f(n[1], v);
      p.normal_z = f(n[2], v);
    }
    if (colors) {
      p.r = channel(c[0], v);
      p.g = channel(c[1], v);
      p.b = channel(c[2], v);
    }
  }
  return cloud;
}

}  // namespace

sdk::PointCloud load_surface_cloud(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw ModelError(path + ": surface file not found");
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  pcl::PointCloud<pcl::PointXYZRGBNormal> cloud;
  bool normals = false, colors = false;
  if (ext == ".pcd") {
    pcl::PCLPointCloud2 blob;
    pcl::PCDReader reader;
    if (reader.read(path, blob) < 0)
      throw ModelError(path + ": cannot read surface file (malformed or truncated)");
    normals =
        has_field(blob, "normal_x") && has_field(blob, "normal_y") && has_field(blob, "normal_z");
    colors = has_field(blob, "rgb") || has_field(blob, "rgba");
    // Missing optional fields are expected; keep PCL from printing about each.
    const pcl::console::VERBOSITY_LEVEL level = pcl::console::getVerbosityLevel();
    pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
    pcl::fromPCLPointCloud2(blob, cloud);
    pcl::console::setVerbosityLevel(level);
  } else if (ext == ".ply") {
    std::string why;
    PlyData ply;
    if (!read_ply(path, ply, why, false))
      throw ModelError(path + ": cannot read surface file: " + why);
    cloud = cloud_of(ply, normals, colors);
    if (cloud.empty()) throw ModelError(path + ": surface file has no x y z vertex properties");
  } else {
    throw ModelError(path + ": unsupported surface file type '" + ext +
                     "' (use .pcd or .ply clouds, .ply/.obj/.stl meshes)");
  }
  sdk::PointCloud out;
  out.frame_id = "object";
  out.reserve(cloud.size(), true, true);
  for (const auto& p : cloud) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;
    out.xyz.insert(out.xyz.end(), {p.x, p.y, p.z});
    float nx = normals ? p.normal_x : 0.f, ny = normals ? p.normal_y : 0.f,
          nz = normals ? p.normal_z : 0.f;
    const float l = std::sqrt(nx * nx + ny * ny + nz * nz);
    if (!(l > 1e-6f)) {
      // No usable normal: point it away from the cloud's origin (a convex-object guess).
      const float r = std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z);
      nx = r > 0 ? p.x / r : 0.f;
      ny = r > 0 ? p.y / r : 0.f;
      nz = r > 0 ? p.z / r : 1.f;
    } else {
      nx /= l;
      ny /= l;
      nz /= l;
    }
    out.normal.insert(out.normal.end(), {nx, ny, nz});
    if (colors)
      out.rgb.insert(out.rgb.end(), {p.r, p.g, p.b});
    else
      out.rgb.insert(out.rgb.end(), {200, 200, 200});
  }
  if (out.empty()) throw ModelError(path + ": surface file has no finite points");
  return out;
}

sdk::PointCloud load_surface_file(const std::string& path, double mesh_spacing, int target_points) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw ModelError(path + ": surface file not found");
  sdk::PointCloud out;
  if (is_mesh_file(path)) {
    std::string error;
    if (!sample_mesh(path, mesh_spacing, out, error)) throw ModelError(error);
  } else {
    out = load_surface_cloud(path);
  }
  return thin_surface(out, target_points);
}

}  // namespace tpsc::model
