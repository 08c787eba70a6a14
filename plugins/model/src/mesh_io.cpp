// Triangle meshes (PLY with faces, OBJ, STL; read by mesh_formats.cpp) sampled to surface points
// with normals and colours. One implementation for the model node (surface.file), `tpsc model fit`
// and the real-data sequence builder.

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "tpsc/model/mesh_formats.h"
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

bool sample_mesh(const std::string& path, double spacing, sdk::PointCloud& out, std::string& error,
                 double max_points) {
  out = sdk::PointCloud{};
  out.frame_id = "object";
  if (!fs::exists(path)) {
    error = path + ": no such file";
    return false;
  }
  PolygonMesh mesh;
  std::string why;
  if (!read_mesh(path, mesh, why)) {
    error = path + ": not a readable triangle mesh: " + why;
    return false;
  }
  const bool colors = !mesh.rgb.empty();
  auto vertex = [&](std::uint32_t i) {
    return Eigen::Vector3d(mesh.xyz[3 * i], mesh.xyz[3 * i + 1], mesh.xyz[3 * i + 2]);
  };
  const double cell = spacing * spacing;
  // The points a sampling would make, bounded before any is made (a mesh of a huge area, or a
  // tiny spacing, would otherwise fill the memory).
  double total_area = 0;
  for (std::size_t f = 0; f < mesh.faces(); ++f) {
    const std::uint32_t* idx = mesh.face_vertex.data() + mesh.face_start[f];
    const std::size_t corners = mesh.face_start[f + 1] - mesh.face_start[f];
    for (std::size_t k = 1; k + 1 < corners; ++k) {
      const double area =
          0.5 * (vertex(idx[k]) - vertex(idx[0])).cross(vertex(idx[k + 1]) - vertex(idx[0])).norm();
      if (area > 0) total_area += area;
    }
  }
  if (!(total_area / cell <= max_points)) {
    error = path + ": the mesh's area (" + std::to_string(total_area) + " m^2) at spacing " +
            std::to_string(spacing) + " m gives more than " + std::to_string(static_cast<long long>(max_points)) +
            " points";
    return false;
  }
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (std::size_t f = 0; f < mesh.faces(); ++f) {
    const std::uint32_t* idx = mesh.face_vertex.data() + mesh.face_start[f];
    const std::size_t corners = mesh.face_start[f + 1] - mesh.face_start[f];
    for (std::size_t k = 1; k + 1 < corners; ++k) {  // fan triangulation
      const std::uint32_t ia = idx[0], ib = idx[k], ic = idx[k + 1];
      const Eigen::Vector3d a = vertex(ia), b = vertex(ib), c = vertex(ic);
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
          const double w0 = 1 - r1 - r2;
          for (int j = 0; j < 3; ++j)
            out.rgb.push_back(static_cast<std::uint8_t>(w0 * mesh.rgb[3 * ia + j] +
                                                        r1 * mesh.rgb[3 * ib + j] +
                                                        r2 * mesh.rgb[3 * ic + j] + 0.5));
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
