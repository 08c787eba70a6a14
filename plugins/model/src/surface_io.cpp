// Model surfaces from files (PCL io): clouds here, meshes sampled in mesh_io.cpp (the translation
// units of tpsc_model_core that include PCL).
#include <pcl/PCLPointCloud2.h>
#include <pcl/common/io.h>
#include <pcl/console/print.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>

#include "tpsc/model/model.h"

namespace tpsc::model {
namespace {

bool has_field(const pcl::PCLPointCloud2& c, const std::string& name) {
  return std::any_of(c.fields.begin(), c.fields.end(),
                     [&](const pcl::PCLPointField& f) { return f.name == name; });
}

}  // namespace

sdk::PointCloud load_surface_cloud(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw ModelError(path + ": surface file not found");
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  pcl::PCLPointCloud2 blob;
  int rc = -1;
  if (ext == ".pcd") {
    pcl::PCDReader reader;
    rc = reader.read(path, blob);
  } else if (ext == ".ply") {
    pcl::PLYReader reader;
    rc = reader.read(path, blob);
  } else {
    throw ModelError(path + ": unsupported surface file type '" + ext +
                     "' (use .pcd or .ply clouds, .ply/.obj/.stl meshes)");
  }
  if (rc < 0) throw ModelError(path + ": cannot read surface file (malformed or truncated)");
  const bool normals =
      has_field(blob, "normal_x") && has_field(blob, "normal_y") && has_field(blob, "normal_z");
  const bool colors =
      has_field(blob, "rgb") || has_field(blob, "rgba") ||
      (has_field(blob, "red") && has_field(blob, "green") && has_field(blob, "blue"));
  pcl::PointCloud<pcl::PointXYZRGBNormal> cloud;
  {
    // Missing optional fields are expected; keep PCL from printing about each.
    const pcl::console::VERBOSITY_LEVEL level = pcl::console::getVerbosityLevel();
    pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
    pcl::fromPCLPointCloud2(blob, cloud);
    pcl::console::setVerbosityLevel(level);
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
