// Triangle meshes (PLY with faces, OBJ, STL; PCL/VTK io) sampled to surface points with normals
// and colours. One implementation for the model node (surface.file), `tpsc model fit` and the
// real-data sequence builder.
#include <pcl/PolygonMesh.h>
#include <pcl/console/print.h>
#include <pcl/conversions.h>
#include <pcl/io/ply_io.h>
#include <pcl/io/vtk_lib_io.h>
#include <pcl/point_types.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "tpsc/model/model.h"

namespace tpsc::model {
namespace fs = std::filesystem;

namespace {
std::string lower_ext(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  return ext;
}
}  // namespace

bool is_mesh_file(const std::string& path) {
  const std::string ext = lower_ext(path);
  if (ext == ".obj" || ext == ".stl") return true;
  if (ext != ".ply") return false;
  // A PLY with faces is a mesh; without, a cloud.
  std::ifstream in(path, std::ios::binary);
  std::string line;
  for (int i = 0; i < 64 && std::getline(in, line); ++i) {
    if (line.rfind("element face", 0) == 0) {
      std::istringstream ss(line.substr(12));
      long long n = 0;
      ss >> n;
      if (n > 0) return true;
    }
    if (line.rfind("end_header", 0) == 0) break;
  }
  return false;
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
      // PLY through PCL's own parser (VTK's PLY reader crashes on truncated files); OBJ and STL
      // through VTK.
      if (lower_ext(path) == ".ply") {
        pcl::PLYReader reader;
        ok = reader.read(path, mesh) < 0 ? 0 : 1;
      } else {
        ok = pcl::io::loadPolygonFile(path, mesh);
      }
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

}  // namespace tpsc::model
