// tpsc's own PLY / OBJ / STL readers: the same values as PCL's reader on the files PCL writes,
// both byte orders and every value type, and a one-line reason for each malformed file.
#include <gtest/gtest.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "tpsc/model/mesh_formats.h"

namespace fs = std::filesystem;
using namespace tpsc;

namespace {

struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() / ("tpsc_mesh_formats_" + std::to_string(::getpid()));
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string write(const std::string& name, const std::string& bytes) const {
    const std::string p = (path / name).string();
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  }
};

pcl::PointCloud<pcl::PointXYZRGBNormal> random_cloud(std::size_t n) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> U(-1.0f, 1.0f);
  pcl::PointCloud<pcl::PointXYZRGBNormal> c;
  c.resize(n);
  for (auto& p : c) {
    p.x = U(rng);
    p.y = U(rng);
    p.z = U(rng);
    p.normal_x = U(rng);
    p.normal_y = U(rng);
    p.normal_z = U(rng);
    p.r = static_cast<std::uint8_t>(rng() & 0xff);
    p.g = static_cast<std::uint8_t>(rng() & 0xff);
    p.b = static_cast<std::uint8_t>(rng() & 0xff);
  }
  return c;
}

}  // namespace

TEST(PlyReader, ReadsWhatPclWritesAsPclReadsIt) {
  TempDir tmp;
  const auto cloud = random_cloud(57);
  pcl::PLYWriter writer;
  for (const bool binary : {false, true}) {
    SCOPED_TRACE(binary ? "binary" : "ascii");
    const std::string path = (tmp.path / (binary ? "b.ply" : "a.ply")).string();
    ASSERT_EQ(writer.write(path, cloud, binary, false), 0);
    pcl::PointCloud<pcl::PointXYZRGBNormal> by_pcl;
    ASSERT_EQ(pcl::io::loadPLYFile(path, by_pcl), 0);
    model::PlyData ply;
    std::string why;
    ASSERT_TRUE(model::read_ply(path, ply, why, false)) << why;
    ASSERT_EQ(ply.vertices, by_pcl.size());
    const char* names[] = {"x",        "y",   "z",     "normal_x", "normal_y",
                           "normal_z", "red", "green", "blue"};
    for (const char* name : names) ASSERT_NE(ply.find(name), nullptr) << name;
    for (std::size_t i = 0; i < by_pcl.size(); ++i) {
      const auto& p = by_pcl[i];
      const double want[] = {p.x,
                             p.y,
                             p.z,
                             p.normal_x,
                             p.normal_y,
                             p.normal_z,
                             static_cast<double>(p.r),
                             static_cast<double>(p.g),
                             static_cast<double>(p.b)};
      for (int k = 0; k < 9; ++k)
        EXPECT_EQ(static_cast<float>(ply.value(*ply.find(names[k]), i)),
                  static_cast<float>(want[k]))
            << names[k] << " of vertex " << i;
    }
  }
}

TEST(PlyReader, BigEndianFilesGiveEveryValueTypeExactly) {
  TempDir tmp;
  std::string text =
      "ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty char a\nproperty uchar b\n"
      "property short c\nproperty ushort d\nproperty int e\nproperty uint f\nproperty float x\n"
      "property double y\nend_header\n";
  auto put_be = [&](auto v) {
    char raw[sizeof v];
    std::memcpy(raw, &v, sizeof v);
    for (std::size_t k = sizeof v; k-- > 0;) text.push_back(raw[k]);
  };
  put_be(std::int8_t{-5});
  put_be(std::uint8_t{250});
  put_be(std::int16_t{-30000});
  put_be(std::uint16_t{60000});
  put_be(std::int32_t{-2000000000});
  put_be(std::uint32_t{4000000000u});
  put_be(1.25f);
  put_be(-3.0e-300);
  model::PlyData ply;
  std::string why;
  ASSERT_TRUE(model::read_ply(tmp.write("be.ply", text), ply, why, false)) << why;
  ASSERT_EQ(ply.vertices, 1u);
  const std::pair<const char*, double> want[] = {
      {"a", -5},          {"b", 250},          {"c", -30000}, {"d", 60000},
      {"e", -2000000000}, {"f", 4000000000.0}, {"x", 1.25},   {"y", -3.0e-300}};
  for (const auto& [name, value] : want) EXPECT_EQ(ply.value(*ply.find(name), 0), value) << name;
}

TEST(PlyReader, ObjInfoColumnsAndRowsMakeAnOrganizedCloud) {
  TempDir tmp;
  const std::string head =
      "ply\nformat ascii 1.0\nobj_info num_cols 2\nobj_info num_rows 3\nelement vertex 6\n"
      "property float x\nproperty float y\nproperty float z\nend_header\n";
  std::string body;
  for (int i = 0; i < 6; ++i) body += std::to_string(i) + " 0 1\n";
  model::PlyData ply;
  std::string why;
  ASSERT_TRUE(model::read_ply(tmp.write("org.ply", head + body), ply, why, false)) << why;
  EXPECT_EQ(ply.cols, 2u);
  EXPECT_EQ(ply.rows, 3u);
  EXPECT_EQ(ply.value(*ply.find("x"), 5), 5.0);
}

TEST(PlyReader, FacesAreReadAfterTheirVerticesAndOtherElementsSkipped) {
  TempDir tmp;
  const std::string text =
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
      "property float z\nelement edge 1\nproperty int a\nproperty list uchar int b\n"
      "element face 2\nproperty uchar flags\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n1 1 0\n0 1 0\n7 2 1 2\n9 3 0 1 2\n9 4 0 1 2 3\n";
  model::PlyData ply;
  std::string why;
  ASSERT_TRUE(model::read_ply(tmp.write("faces.ply", text), ply, why, true)) << why;
  EXPECT_EQ(ply.face_start, (std::vector<std::uint32_t>{0, 3, 7}));
  EXPECT_EQ(ply.face_vertex, (std::vector<std::uint32_t>{0, 1, 2, 0, 1, 2, 3}));
}

TEST(PlyReader, MalformedFilesAreRefusedWithTheirReason) {
  TempDir tmp;
  const std::string xyz = "property float x\nproperty float y\nproperty float z\n";
  const std::pair<std::string, std::string> cases[] = {
      {"plx\nformat ascii 1.0\n", "not a PLY file"},
      {"ply\nformat ascii 1.0\nelement vertex 1\n" + xyz, "no end_header"},
      {"ply\nformat ascii 1.0\nelement vertex -6\n" + xyz + "end_header\n0 0 0\n", "count '-6'"},
      {"ply\nformat ascii 1.0\nelement vertex 40\n" + xyz + "end_header\n0 0 0\n",
       "cannot hold 40 vertices"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar float x\nend_header\n1 0\n",
       "vertex list property 'x'"},
      {"ply\nformat binary_little_endian 1.0\nelement vertex 2\n" + xyz + "end_header\n" +
           std::string(20, '\0'),
       "truncated"},
      {"ply\nformat ascii 1.0\nelement vertex 1\n" + xyz + "end_header\n0 zero 0\n",
       "vertex 0 'y': malformed: 'zero' is not a number"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty uchar x\nend_header\n300\n",
       "out of its integer type"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n1\n",
       "unknown property type 'quad'"},
      {"ply\nformat ascii 1.0\nelement vertex 3\n" + xyz +
           "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n"
           "0 1 0\n3 0 1 3\n",
       "face 0: vertex index 3 of 3 vertices"},
      {"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float x\nend_header\n"
       "1 2\n",
       "vertex property 'x' twice"},
      {"ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\n"
       "end_header\n3 0 1 2\n",
       "no vertex element"},
  };
  int i = 0;
  for (const auto& [text, reason] : cases) {
    SCOPED_TRACE(text);
    model::PlyData ply;
    std::string why;
    EXPECT_FALSE(
        model::read_ply(tmp.write("bad" + std::to_string(i++) + ".ply", text), ply, why, true));
    EXPECT_NE(why.find(reason), std::string::npos) << why;
    EXPECT_EQ(why.find('\n'), std::string::npos) << why;
  }
}

TEST(MeshReader, ObjNegativeIndicesCountFromTheEndAndColoursAreKept) {
  TempDir tmp;
  const std::string path =
      tmp.write("t.obj",
                "# a quad\nv 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nv 0 1 0 1 1 1\nvn 0 0 1\n"
                "f 1//1 2//1 3//1\nf -4/1 -2 -1\n");
  model::PolygonMesh mesh;
  std::string why;
  ASSERT_TRUE(model::read_mesh(path, mesh, why)) << why;
  EXPECT_EQ(mesh.faces(), 2u);
  EXPECT_EQ(mesh.face_vertex, (std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3}));
  ASSERT_EQ(mesh.rgb.size(), 12u);
  EXPECT_EQ(mesh.rgb[0], 255);
  EXPECT_EQ(mesh.rgb[4], 255);
  EXPECT_FALSE(model::read_mesh(tmp.write("bad.obj", "v 0 0 0\nf 1 2 3\n"), mesh, why));
  EXPECT_NE(why.find("line 2: face vertex '2' is not one of the 1 vertices"), std::string::npos)
      << why;
}

TEST(MeshReader, BinaryAndAsciiStlGiveTheSameTriangles) {
  TempDir tmp;
  const float tri[2][9] = {{0, 0, 0, 1, 0, 0, 0, 1, 0}, {0, 0, 1, 1, 0, 1, 0, 1, 1}};
  std::string binary = "solid but binary" + std::string(64, ' ');  // 80-byte header
  const std::uint32_t n = 2;
  binary.append(reinterpret_cast<const char*>(&n), 4);
  std::string ascii = "solid t\n";
  for (const auto& t : tri) {
    const float normal[3] = {0, 0, 1};
    binary.append(reinterpret_cast<const char*>(normal), 12);
    binary.append(reinterpret_cast<const char*>(t), 36);
    binary.append(2, '\0');
    ascii += "facet normal 0 0 1\nouter loop\n";
    for (int k = 0; k < 3; ++k)
      ascii += "vertex " + std::to_string(t[3 * k]) + " " + std::to_string(t[3 * k + 1]) + " " +
               std::to_string(t[3 * k + 2]) + "\n";
    ascii += "endloop\nendfacet\n";
  }
  model::PolygonMesh a, b;
  std::string why;
  ASSERT_TRUE(model::read_mesh(tmp.write("b.stl", binary), b, why)) << why;
  ASSERT_TRUE(model::read_mesh(tmp.write("a.stl", ascii + "endsolid t\n"), a, why)) << why;
  EXPECT_EQ(a.xyz, b.xyz);
  EXPECT_EQ(a.face_vertex, b.face_vertex);
  EXPECT_EQ(b.faces(), 2u);
  EXPECT_FALSE(model::read_mesh(tmp.write("noise.stl", "not a mesh"), a, why));
  EXPECT_NE(why.find("not an STL file"), std::string::npos) << why;
}
