// Readers of the PLY, OBJ and STL formats, for clouds (PLY) and triangle meshes (PLY, OBJ, STL).
// tpsc reads these itself rather than through PCL/VTK: fuzzing found PCL's PLY reader aborting
// (asserts) and never returning on malformed headers (docs/reliability.md). Every size a file
// claims is checked against the file's own size before anything is allocated, and every failure
// is a one-line reason (the caller prefixes the file name).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace tpsc::model {

// Value types of a PLY property; the numbers are PCL's pcl::PCLPointField datatypes.
enum class PlyType : std::uint8_t {
  Int8 = 1,
  Uint8 = 2,
  Int16 = 3,
  Uint16 = 4,
  Int32 = 5,
  Uint32 = 6,
  Float32 = 7,
  Float64 = 8
};
int ply_type_size(PlyType t);

struct PlyProperty {
  std::string name;  // nx ny nz are named normal_x normal_y normal_z; diffuse_red etc. red...
  PlyType type = PlyType::Float32;
  std::uint32_t offset = 0;  // in a vertex's record of PlyData::vertex_data
};

// The vertex element of a PLY file (its scalar properties, one record per vertex, little-endian
// as on this machine) and its faces (the `face` element's vertex_indices lists).
struct PlyData {
  std::uint32_t vertices = 0;
  std::uint32_t stride = 0;  // bytes per vertex record
  std::vector<PlyProperty> properties;
  std::vector<std::uint8_t> vertex_data;  // vertices * stride bytes
  // Faces: face_start[f] .. face_start[f + 1] index face_vertex (face_start has faces + 1 entries
  // when faces were read).
  std::vector<std::uint32_t> face_start;
  std::vector<std::uint32_t> face_vertex;
  // `obj_info num_cols C` / `num_rows R` (an organized cloud, as PCL writes it); 0 when absent.
  std::uint32_t cols = 0, rows = 0;
  const PlyProperty* find(const std::string& name) const;
  double value(const PlyProperty& p, std::size_t vertex) const;
};

// Reads a PLY file: ascii, binary_little_endian or binary_big_endian. Vertex list properties are
// refused; other elements are skipped (faces too unless read_faces). False with `why` on error.
bool read_ply(const std::string& path, PlyData& out, std::string& why, bool read_faces);

// A polygon mesh: vertex positions (x y z per vertex), optional vertex colours (r g b, 0-255),
// and faces as index lists (start offsets with one entry more than faces).
struct PolygonMesh {
  std::vector<float> xyz;
  std::vector<std::uint8_t> rgb;  // empty, or 3 per vertex
  std::vector<std::uint32_t> face_start{0};
  std::vector<std::uint32_t> face_vertex;
  std::size_t vertices() const { return xyz.size() / 3; }
  std::size_t faces() const { return face_start.size() - 1; }
};

// Reads a mesh by extension: .ply (faces required), .obj (v / f lines; `v x y z r g b` colours in
// [0, 1]; negative indices count from the end), .stl (ascii or binary). Every face index is
// checked against the vertex count. False with `why` on error, or when the file has no face.
bool read_mesh(const std::string& path, PolygonMesh& out, std::string& why);

}  // namespace tpsc::model
