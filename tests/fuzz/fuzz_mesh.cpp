// Fuzz target: the mesh readers of the model plugin (plugins/model/src/mesh_formats.cpp: PLY with
// faces, OBJ, STL; tpsc's own parsers) and the sampling of a mesh into a model surface,
// tpsc::model::sample_mesh().
//
// Input: a format byte ('P' PLY, 'S' STL, anything else OBJ), then the file's bytes.
// A read must either fail with a one-line error or give a consistent mesh, and its sampling a
// finite surface with unit normals.
#include <cmath>
#include <cstdint>
#include <string>

#include "fuzz_util.h"
#include "tpsc/model/mesh_formats.h"
#include "tpsc/model/model.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const char* name = data[0] == 'P' ? "mesh.ply" : data[0] == 'S' ? "mesh.stl" : "mesh.obj";
  const std::string path = tpsc::fuzz::write_temp(name, data + 1, size - 1);

  tpsc::model::PolygonMesh mesh;
  std::string why;
  if (!tpsc::model::read_mesh(path, mesh, why)) {
    TPSC_FUZZ_REQUIRE_ONE_LINE(why);
    return 0;
  }
  TPSC_FUZZ_REQUIRE(mesh.xyz.size() % 3 == 0 && mesh.faces() > 0);
  TPSC_FUZZ_REQUIRE(mesh.rgb.empty() || mesh.rgb.size() == mesh.xyz.size());
  TPSC_FUZZ_REQUIRE(mesh.face_start.back() == mesh.face_vertex.size());
  for (std::size_t f = 0; f < mesh.faces(); ++f)
    TPSC_FUZZ_REQUIRE(mesh.face_start[f] <= mesh.face_start[f + 1]);
  for (const std::uint32_t v : mesh.face_vertex) TPSC_FUZZ_REQUIRE(v < mesh.vertices());

  // Sampled as a model surface would be, at a spacing that keeps a run fast.
  tpsc::sdk::PointCloud surface;
  std::string error;
  if (!tpsc::model::sample_mesh(path, 0.01, surface, error, 1000)) {
    TPSC_FUZZ_REQUIRE_ONE_LINE(error);
    return 0;
  }
  TPSC_FUZZ_REQUIRE(surface.size() > 0 && surface.normal.size() == surface.xyz.size());
  TPSC_FUZZ_REQUIRE(surface.rgb.empty() || surface.rgb.size() == surface.xyz.size());
  for (std::size_t i = 0; i < surface.size(); ++i) {
    const float* p = &surface.xyz[3 * i];
    const float* n = &surface.normal[3 * i];
    TPSC_FUZZ_REQUIRE(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]));
    TPSC_FUZZ_REQUIRE(std::fabs(n[0] * n[0] + n[1] * n[1] + n[2] * n[2] - 1.0f) < 1e-3f);
  }
  return 0;
}
