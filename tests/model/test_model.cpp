// Object models: YAML parsing and its errors, shorthands, surface sampling, symmetry analysis,
// built-in lookup and the tpsc.source.model node.
#include <dlfcn.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>

#include "tpsc/model/model.h"
#include "tpsc/sdk/sdk.h"

namespace tpsc::model::detail {
// The copies of models/*.yaml embedded at build time (generated builtin_models.cpp).
const std::vector<std::pair<const char*, const char*>>& embedded_models();
}  // namespace tpsc::model::detail

namespace fs = std::filesystem;
using namespace tpsc;

namespace {

const std::vector<std::string> kBuiltins = {"box",      "juice", "milk",   "kinectbox",
                                            "soda_can", "ball",  "woodbox"};

fs::path temp_dir() {
  const fs::path d =
      fs::temp_directory_path() / ("tpsc_model_test_" + std::to_string(::getpid()) + "_" +
                                   ::testing::UnitTest::GetInstance()->current_test_info()->name());
  fs::create_directories(d);
  return d;
}

std::string write(const fs::path& p, const std::string& text) {
  std::ofstream(p) << text;
  return p.string();
}

std::string error_of(const std::string& yaml, const std::string& name = "bad.yaml") {
  const std::string path = write(temp_dir() / name, yaml);
  try {
    model::load_model_file(path);
  } catch (const model::ModelError& e) {
    return e.what();
  }
  return "";
}

double dot(const sdk::Vec3& a, const sdk::Vec3& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

// Distance of p from the bounded surface of a primitive.
double distance_to(const sdk::Primitive& pr, const double p[3]) {
  const sdk::Vec3 d{p[0] - pr.point[0], p[1] - pr.point[1], p[2] - pr.point[2]};
  const double h = dot(d, pr.direction);
  switch (pr.kind) {
    case sdk::PrimitiveKind::Plane: {
      const double a = dot(d, pr.u), b = dot(d, pr.v);
      double out = 0;
      if (pr.radius > 0) {
        out = std::max(0.0, std::hypot(a, b) - pr.radius);
      } else {
        const double da = std::max(0.0, std::fabs(a) - pr.half_u);
        const double db = std::max(0.0, std::fabs(b) - pr.half_v);
        out = std::hypot(da, db);
      }
      return std::hypot(h, out);
    }
    case sdk::PrimitiveKind::Cylinder: {
      const sdk::Vec3 perp{d[0] - h * pr.direction[0], d[1] - h * pr.direction[1],
                           d[2] - h * pr.direction[2]};
      const double radial = std::sqrt(dot(perp, perp)) - pr.radius;
      const double along = std::max({0.0, pr.h_min - h, h - pr.h_max});
      return std::hypot(radial, along);
    }
    case sdk::PrimitiveKind::Sphere:
      return std::fabs(std::sqrt(dot(d, d)) - pr.radius);
    default:
      return 1e9;
  }
}

}  // namespace

TEST(ModelBuiltins, EveryBuiltinLoadsWithASurfaceOf500To1500Points) {
  for (const auto& name : kBuiltins) {
    SCOPED_TRACE(name);
    const model::Model m = model::load_model(name);
    EXPECT_EQ(m.object.name, name);
    EXPECT_FALSE(m.object.primitives.empty());
    EXPECT_GE(m.object.surface.size(), 500u);
    EXPECT_LE(m.object.surface.size(), 1500u);
    EXPECT_TRUE(m.object.surface.has_normals());
    EXPECT_TRUE(m.object.surface.has_colors());
    EXPECT_EQ(m.appearance.size(), m.object.primitives.size());
  }
}

TEST(ModelBuiltins, BoxesAndCanRestOnTheirBottomFaceTheBallKeepsItsCentreARadiusAbove) {
  for (const auto& name : kBuiltins) {
    SCOPED_TRACE(name);
    const model::Model m = model::load_model(name);
    if (name == "ball") {
      ASSERT_EQ(m.object.environment.size(), 1u);
      EXPECT_EQ(m.object.environment[0].model_primitive, "sphere");
      EXPECT_EQ(m.object.environment[0].scene_primitive, "support");
      EXPECT_EQ(m.object.environment[0].type, "distance");
      EXPECT_NEAR(m.object.environment[0].distance, 0.055, 1e-12);
      continue;
    }
    ASSERT_EQ(m.object.environment.size(), 1u);
    EXPECT_EQ(m.object.environment[0].model_primitive, "bottom");
    EXPECT_EQ(m.object.environment[0].scene_primitive, "support");
    EXPECT_EQ(m.object.environment[0].type, "coincident");
  }
}

TEST(ModelBuiltins, SizesMatchTheRealObjects) {
  const model::Model can = model::load_model("soda_can");
  EXPECT_NEAR(can.object.half_extent[0], 0.033, 1e-9);
  EXPECT_NEAR(can.object.half_extent[2], 0.061, 1e-9);
  const model::Model juice = model::load_model("juice");
  EXPECT_NEAR(juice.object.half_extent[0], 0.032, 1e-9);
  EXPECT_NEAR(juice.object.half_extent[1], 0.0475, 1e-9);
  EXPECT_NEAR(juice.object.half_extent[2], 0.0975, 1e-9);
  const model::Model wood = model::load_model("woodbox");
  EXPECT_NEAR(wood.object.half_extent[0], 0.20, 1e-9);
  EXPECT_NEAR(model::load_model("ball").object.half_extent[1], 0.055, 1e-9);
}

TEST(ModelShorthand, BoxExpandsIntoSixNamedFacesWithOutwardNormals) {
  const auto faces = model::box_faces({0.2, 0.1, 0.3});
  ASSERT_EQ(faces.size(), 6u);
  const std::set<std::string> names = {"top", "bottom", "front", "back", "left", "right"};
  std::set<std::string> got;
  for (const auto& f : faces) {
    got.insert(f.name);
    EXPECT_EQ(f.kind, sdk::PrimitiveKind::Plane);
    EXPECT_GT(dot(f.point, f.direction), 0.0) << f.name;  // centre at the origin: outward
    // u x v = n
    const sdk::Vec3 c{f.u[1] * f.v[2] - f.u[2] * f.v[1], f.u[2] * f.v[0] - f.u[0] * f.v[2],
                      f.u[0] * f.v[1] - f.u[1] * f.v[0]};
    EXPECT_NEAR(dot(c, f.direction), 1.0, 1e-12) << f.name;
  }
  EXPECT_EQ(got, names);
  EXPECT_NEAR(faces[0].point[2], 0.15, 1e-12);  // top
  EXPECT_NEAR(faces[2].point[0], 0.10, 1e-12);  // front
  EXPECT_NEAR(faces[4].point[1], 0.05, 1e-12);  // left
}

TEST(ModelShorthand, CylinderExpandsIntoMantleTopAndBottomDiscs) {
  const auto f = model::cylinder_faces(0.033, 0.122);
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[0].name, "mantle");
  EXPECT_EQ(f[0].kind, sdk::PrimitiveKind::Cylinder);
  EXPECT_NEAR(f[0].h_max - f[0].h_min, 0.122, 1e-12);
  EXPECT_EQ(f[1].name, "top");
  EXPECT_EQ(f[2].name, "bottom");
  EXPECT_NEAR(f[1].radius, 0.033, 1e-12);
  EXPECT_NEAR(f[2].direction[2], -1.0, 1e-12);
}

TEST(ModelShorthand, PerFaceColoursAndTexturesReachTheSurfaceSample) {
  const std::string path = write(temp_dir() / "c.yaml", R"(name: coloured
box:
  size: [0.1, 0.1, 0.1]
  color: [10, 20, 30]
  faces:
    top: [200, 0, 0]
    front: {color: [0, 200, 0], texture: {type: stripes, axis: u, period: 0.02, color: [0, 0, 200]}}
)");
  const model::Model m = model::load_model_file(path);
  const auto& s = m.object.surface;
  int red = 0, green = 0, blue = 0, base = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const int r = s.rgb[3 * i], g = s.rgb[3 * i + 1], b = s.rgb[3 * i + 2];
    const float z = s.xyz[3 * i + 2], x = s.xyz[3 * i];
    if (r == 200) {
      ++red;
      EXPECT_NEAR(z, 0.05f, 1e-6f);
    } else if (g == 200 || b == 200) {
      EXPECT_NEAR(x, 0.05f, 1e-6f);
      (g == 200 ? green : blue)++;
    } else {
      EXPECT_EQ(r, 10);
      ++base;
    }
  }
  EXPECT_GT(red, 10);
  EXPECT_GT(green, 10);
  EXPECT_GT(blue, 10);
  EXPECT_GT(base, 40);
}

TEST(ModelYamlErrors, UnknownKeyNamesFileLineAndColumn) {
  const std::string e = error_of("name: x\nbox:\n  size: [0.1, 0.1, 0.1]\n  colour: [1, 2, 3]\n");
  EXPECT_NE(e.find("bad.yaml:4:3: unknown key 'colour' in box"), std::string::npos) << e;
}

TEST(ModelYamlErrors, UnknownTopLevelKeyNamesLine) {
  const std::string e = error_of("name: x\nsphere: {radius: 0.1}\nsurfaces: {points: 10}\n");
  EXPECT_NE(e.find("bad.yaml:3:1: unknown key 'surfaces'"), std::string::npos) << e;
}

TEST(ModelYamlErrors, BadValueNamesFileAndLine) {
  const std::string e = error_of("name: x\ncylinder:\n  radius: -0.03\n  height: 0.1\n");
  EXPECT_NE(e.find("bad.yaml:3:11: radius must be > 0"), std::string::npos) << e;
  const std::string e2 = error_of("name: x\nbox:\n  size: [0.1, abc, 0.1]\n");
  EXPECT_NE(e2.find("bad.yaml:3:15: box size must be a number, got 'abc'"), std::string::npos)
      << e2;
  const std::string e3 = error_of("box:\n  size: [0.1, 0.1]\n");
  EXPECT_NE(e3.find("bad.yaml:2:9: box size must be a list of 3 numbers"), std::string::npos) << e3;
}

TEST(ModelYamlErrors, BadColourTextureAndFaceAreRejectedWithTheirLine) {
  EXPECT_NE(error_of("box:\n  size: [1, 1, 1]\n  color: [300, 0, 0]\n").find("bad.yaml:3:10:"),
            std::string::npos);
  const std::string e = error_of("box:\n  size: [1, 1, 1]\n  faces:\n    roof: [1, 2, 3]\n");
  EXPECT_NE(e.find("bad.yaml:4:5: unknown face 'roof'"), std::string::npos) << e;
  const std::string t = error_of("sphere:\n  radius: 1\n  texture: {type: plaid}\n");
  EXPECT_NE(t.find("bad.yaml:3:19: unknown texture type 'plaid'"), std::string::npos) << t;
}

TEST(ModelYamlErrors, EnvironmentMustNameAModelPrimitive) {
  const std::string e =
      error_of("box: {size: [1, 1, 1]}\nenvironment:\n  - {model: base, scene: support}\n");
  EXPECT_NE(e.find("bad.yaml:3:13: unknown model primitive 'base'"), std::string::npos) << e;
  const std::string t = error_of(
      "box: {size: [1, 1, 1]}\nenvironment:\n  - {model: bottom, scene: support, type: glued}\n");
  EXPECT_NE(t.find("bad.yaml:3:43: constraint type must be"), std::string::npos) << t;
}

TEST(ModelYamlErrors, SyntaxErrorAndMissingFileAreOneLine) {
  const std::string e = error_of("box: {size: [1, 1, 1]\nname: x\n");
  EXPECT_EQ(e.rfind(temp_dir().string() + "/bad.yaml:", 0), 0u) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  try {
    model::load_model_file("/nonexistent/m.yaml");
    FAIL();
  } catch (const model::ModelError& ex) {
    EXPECT_NE(std::string(ex.what()).find("/nonexistent/m.yaml: cannot open"), std::string::npos);
  }
  try {
    model::load_model("no_such_object");
    FAIL();
  } catch (const model::ModelError& ex) {
    EXPECT_NE(std::string(ex.what()).find("unknown object model 'no_such_object'"),
              std::string::npos);
    EXPECT_NE(std::string(ex.what()).find("juice"), std::string::npos);
  }
}

TEST(ModelYamlErrors, DuplicatePrimitiveNamesAreRejected) {
  const std::string e =
      error_of("box: {size: [1, 1, 1]}\nprimitives:\n  - {name: top, type: sphere, radius: 0.1}\n");
  EXPECT_NE(e.find("bad.yaml:3:12: duplicate primitive name 'top'"), std::string::npos) << e;
}

TEST(ModelPrimitives, ExplicitPrimitivesParseIntoTheirFields) {
  const std::string path = write(temp_dir() / "p.yaml", R"(name: mix
primitives:
  - {name: lid, type: plane, point: [0, 0, 0.1], normal: [0, 0, 2], radius: 0.04}
  - {name: body, type: cylinder, axis: [0, 0, 1], radius: 0.04, height: [-0.1, 0.1]}
  - {name: plate, type: plane, point: [0, 0, -0.1], normal: [0, 0, -1], u: [1, 0, 0], half_size: [0.05, 0.06]}
  - {name: knob, type: sphere, center: [0, 0, 0.12], radius: 0.02}
surface: {spacing: 0.005}
environment:
  - {model: plate, scene: support, type: distance, distance: 0.01}
)");
  const model::Model m = model::load_model_file(path);
  ASSERT_EQ(m.object.primitives.size(), 4u);
  EXPECT_NEAR(m.object.primitives[0].direction[2], 1.0, 1e-12);
  EXPECT_NEAR(m.object.primitives[0].radius, 0.04, 1e-12);
  EXPECT_NEAR(m.object.primitives[1].h_min, -0.1, 1e-12);
  EXPECT_NEAR(m.object.primitives[2].half_v, 0.06, 1e-12);
  EXPECT_NEAR(m.object.primitives[3].point[2], 0.12, 1e-12);
  EXPECT_EQ(m.object.environment[0].type, "distance");
  EXPECT_NEAR(m.object.environment[0].distance, 0.01, 1e-12);
  // The plate (a rectangle) breaks the rotation symmetry about z.
  EXPECT_TRUE(m.object.symmetry_rotation_axes.empty());
  EXPECT_NEAR(m.object.half_extent[2], 0.14, 1e-12);
}

TEST(ModelSymmetry, CanHasOneAxisAlongItsAxis) {
  const model::Model m = model::load_model("soda_can");
  ASSERT_EQ(m.object.symmetry_rotation_axes.size(), 1u);
  EXPECT_NEAR(m.object.symmetry_rotation_axes[0][2], 1.0, 1e-9);
}

TEST(ModelSymmetry, BallHasThreeAxes) {
  const model::Model m = model::load_model("ball");
  EXPECT_EQ(m.object.symmetry_rotation_axes.size(), 3u);
}

TEST(ModelSymmetry, BoxesHaveNone) {
  for (const char* n : {"box", "juice", "milk", "kinectbox", "woodbox"})
    EXPECT_TRUE(model::load_model(n).object.symmetry_rotation_axes.empty()) << n;
  // Even a uniformly coloured cube: rectangles have only discrete symmetries.
  EXPECT_TRUE(model::analyse_symmetry(model::box_faces({1, 1, 1}), {}).empty());
}

TEST(ModelSymmetry, TiltedCylinderAxisIsFound) {
  std::vector<sdk::Primitive> p = model::cylinder_faces(0.05, 0.2);
  sdk::Pose pose;
  const double s = std::sqrt(0.5);
  pose.q = {s, 0, 0, s};  // 90 deg about x: the axis becomes -y
  for (auto& x : p) x = model::transform(x, pose);
  const auto axes = model::analyse_symmetry(p, {});
  ASSERT_EQ(axes.size(), 1u);
  EXPECT_NEAR(std::fabs(axes[0][1]), 1.0, 1e-9);
}

TEST(ModelSymmetry, AppearanceAroundTheAxisBreaksItUnlessTheRuleIsShape) {
  const std::string yaml = R"(cylinder:
  radius: 0.03
  height: 0.1
  faces:
    mantle: {texture: {type: stripes, axis: u, period: 0.02, color: [0, 0, 0]}}
)";
  EXPECT_TRUE(model::parse_model(yaml, "s.yaml").object.symmetry_rotation_axes.empty());
  EXPECT_EQ(
      model::parse_model(yaml + "symmetry: shape\n", "s.yaml").object.symmetry_rotation_axes.size(),
      1u);
  EXPECT_EQ(model::parse_model(yaml + "symmetry: [[0, 0, 1]]\n", "s.yaml")
                .object.symmetry_rotation_axes.size(),
            1u);
  // A band in height keeps it.
  const std::string band = R"(cylinder:
  radius: 0.03
  height: 0.1
  faces:
    mantle: {texture: {type: band, axis: v, from: 0, to: 0.02, color: [0, 0, 0]}}
)";
  EXPECT_EQ(model::parse_model(band, "b.yaml").object.symmetry_rotation_axes.size(), 1u);
  // The same band on the caps (texture for all faces) is not invariant on a disc.
  const std::string all =
      "cylinder:\n  radius: 0.03\n  height: 0.1\n  texture: {type: band, axis: v, from: 0, to: "
      "0.02}\n";
  EXPECT_TRUE(model::parse_model(all, "a.yaml").object.symmetry_rotation_axes.empty());
}

TEST(ModelSymmetry, CylinderOffTheOriginGivesNoAxis) {
  std::vector<sdk::Primitive> p = model::cylinder_faces(0.05, 0.2);
  sdk::Pose pose;
  pose.t = {0.1, 0, 0};
  for (auto& x : p) x = model::transform(x, pose);
  EXPECT_TRUE(model::analyse_symmetry(p, {}).empty());
}

TEST(ModelSurface, SampledNormalsAreUnitAndOutwardAndPointsLieOnTheSurface) {
  for (const auto& name : kBuiltins) {
    SCOPED_TRACE(name);
    const model::Model m = model::load_model(name);
    const auto& s = m.object.surface;
    for (std::size_t i = 0; i < s.size(); ++i) {
      const double p[3] = {s.xyz[3 * i], s.xyz[3 * i + 1], s.xyz[3 * i + 2]};
      const double n[3] = {s.normal[3 * i], s.normal[3 * i + 1], s.normal[3 * i + 2]};
      ASSERT_NEAR(std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]), 1.0, 1e-5);
      // Convex, origin inside: outward means n·p > 0.
      ASSERT_GT(n[0] * p[0] + n[1] * p[1] + n[2] * p[2], 0.0);
      double dmin = 1e9;
      for (const auto& pr : m.object.primitives) dmin = std::min(dmin, distance_to(pr, p));
      ASSERT_LT(dmin, 1e-6);
    }
  }
}

TEST(ModelSurface, SamplingIsDeterministicAndSpacingControlsDensity) {
  const auto prims = model::box_faces({0.2, 0.2, 0.2});
  const auto a = model::sample_surface(prims, {}, 0.01);
  const auto b = model::sample_surface(prims, {}, 0.01);
  EXPECT_EQ(a.xyz, b.xyz);
  EXPECT_EQ(a.size(), 6u * 20 * 20);
  const auto c = model::sample_surface(prims, {}, 0.02);
  EXPECT_EQ(c.size(), 6u * 10 * 10);
  const model::Model m =
      model::parse_model("sphere: {radius: 0.1}\nsurface: {points: 3000}\n", "p");
  EXPECT_NEAR(static_cast<double>(m.object.surface.size()), 3000.0, 150.0);
}

TEST(ModelSurface, LoadsAModelCloudFromPcd) {
  const fs::path d = temp_dir();
  write(d / "cloud.pcd",
        "VERSION 0.7\nFIELDS x y z normal_x normal_y normal_z\nSIZE 4 4 4 4 4 4\n"
        "TYPE F F F F F F\nCOUNT 1 1 1 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n"
        "POINTS 3\nDATA ascii\n0 0 0.1 0 0 2\n0.1 0 0 1 0 0\n0 -0.1 0 0 -1 0\n");
  const std::string path = write(d / "scan.yaml", "name: scan\nsurface: {file: cloud.pcd}\n");
  const model::Model m = model::load_model_file(path);
  ASSERT_EQ(m.object.surface.size(), 3u);
  EXPECT_FLOAT_EQ(m.object.surface.normal[2], 1.0f);  // normalised
  EXPECT_NEAR(m.object.half_extent[0], 0.1, 1e-6);
  const std::string e = error_of("surface: {file: missing.pcd}\n");
  EXPECT_NE(e.find("bad.yaml:1:17:"), std::string::npos) << e;
  EXPECT_NE(e.find("missing.pcd: surface file not found"), std::string::npos) << e;
}

// A closed 0.1 m cube as a mesh: 8 vertices, 12 triangles.
namespace {
const double kCubeV[8][3] = {{-.05, -.05, -.05}, {.05, -.05, -.05}, {.05, .05, -.05},
                             {-.05, .05, -.05},  {-.05, -.05, .05}, {.05, -.05, .05},
                             {.05, .05, .05},    {-.05, .05, .05}};
const int kCubeF[12][3] = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                           {2, 3, 7}, {2, 7, 6}, {1, 2, 6}, {1, 6, 5}, {0, 4, 7}, {0, 7, 3}};

std::string cube_ply_with_colors() {
  std::string s =
      "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\n"
      "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
      "element face 12\nproperty list uchar int vertex_indices\nend_header\n";
  for (const auto& v : kCubeV)
    s += std::to_string(v[0]) + " " + std::to_string(v[1]) + " " + std::to_string(v[2]) +
         " 200 40 10\n";
  for (const auto& f : kCubeF)
    s += "3 " + std::to_string(f[0]) + " " + std::to_string(f[1]) + " " + std::to_string(f[2]) +
         "\n";
  return s;
}
std::string cube_obj() {
  std::string s;
  for (const auto& v : kCubeV)
    s += "v " + std::to_string(v[0]) + " " + std::to_string(v[1]) + " " + std::to_string(v[2]) +
         "\n";
  for (const auto& f : kCubeF)  // OBJ indices start at 1
    s += "f " + std::to_string(f[0] + 1) + " " + std::to_string(f[1] + 1) + " " +
         std::to_string(f[2] + 1) + "\n";
  return s;
}
std::string cube_stl() {
  std::string s = "solid cube\n";
  for (const auto& f : kCubeF) {
    s += " facet normal 0 0 0\n  outer loop\n";
    for (int k = 0; k < 3; ++k) {
      const auto& v = kCubeV[f[k]];
      s += "   vertex " + std::to_string(v[0]) + " " + std::to_string(v[1]) + " " +
           std::to_string(v[2]) + "\n";
    }
    s += "  endloop\n endfacet\n";
  }
  return s + "endsolid cube\n";
}

// Every point on the cube's surface, its normal the face's outward normal.
void expect_cube_surface(const sdk::PointCloud& c) {
  ASSERT_TRUE(c.has_normals());
  for (std::size_t i = 0; i < c.size(); ++i) {
    const float* p = &c.xyz[3 * i];
    const float* n = &c.normal[3 * i];
    int face = -1;  // the axis of the (axis-aligned, unit) normal
    for (int k = 0; k < 3; ++k)
      if (std::fabs(std::fabs(n[k]) - 1.0f) < 1e-3f) face = k;
    ASSERT_GE(face, 0) << "point " << i << ": normal not along an axis";
    EXPECT_NEAR(std::fabs(p[face]), 0.05f, 1e-4f) << "point " << i << " is not on its face";
    EXPECT_GT(n[face] * p[face], 0.0f) << "point " << i << ": normal not outward";
  }
}
}  // namespace

TEST(ModelSurface, SurfaceFileSamplesPlyObjAndStlMeshes) {
  const fs::path d = temp_dir();
  write(d / "cube.ply", cube_ply_with_colors());
  write(d / "cube.obj", cube_obj());
  write(d / "cube.stl", cube_stl());
  for (const char* f : {"cube.ply", "cube.obj", "cube.stl"}) {
    SCOPED_TRACE(f);
    const std::string path =
        write(d / "mesh.yaml", std::string("name: cube\nsurface: {file: ") + f + "}\n");
    const model::Model m = model::load_model_file(path);
    // 0.06 m^2 sampled at 2 mm (~15000 points), thinned to the default 1000.
    EXPECT_GE(m.object.surface.size(), 700u);
    EXPECT_LE(m.object.surface.size(), 1000u);
    expect_cube_surface(m.object.surface);
    EXPECT_NEAR(m.object.half_extent[0], 0.05, 1e-3);
    EXPECT_NEAR(m.object.half_extent[2], 0.05, 1e-3);
    if (std::string(f) == "cube.ply") {  // vertex colours carried over
      ASSERT_TRUE(m.object.surface.has_colors());
      EXPECT_EQ(m.object.surface.rgb[0], 200);
      EXPECT_EQ(m.object.surface.rgb[1], 40);
    }
  }
  // spacing: the mesh sampled at that spacing, not thinned (~0.06 / 0.005^2 = 2400 points).
  const std::string path =
      write(d / "mesh.yaml", "name: cube\nsurface: {file: cube.obj, spacing: 0.005}\n");
  const model::Model m = model::load_model_file(path);
  EXPECT_NEAR(static_cast<double>(m.object.surface.size()), 2400.0, 250.0);
  expect_cube_surface(m.object.surface);
  // Deterministic.
  EXPECT_EQ(model::load_model_file(path).object.surface.xyz, m.object.surface.xyz);
}

TEST(ModelSurface, LargeSurfaceCloudsAreThinnedToThePointTarget) {
  sdk::PointCloud big;
  for (int i = 0; i < 100; ++i)
    for (int j = 0; j < 100; ++j) {
      big.xyz.insert(big.xyz.end(), {0.001f * i, 0.001f * j, 0.0f});
      big.normal.insert(big.normal.end(), {0.0f, 0.0f, 1.0f});
      big.rgb.insert(big.rgb.end(), {static_cast<std::uint8_t>(i), 0, 0});
    }
  const sdk::PointCloud t = model::thin_surface(big, 1000);
  EXPECT_LE(t.size(), 1000u);
  EXPECT_GE(t.size(), 600u);
  ASSERT_TRUE(t.has_normals() && t.has_colors());
  // Spread over the whole square, not one corner: points in each quadrant.
  int q[4] = {0, 0, 0, 0};
  for (std::size_t i = 0; i < t.size(); ++i)
    ++q[(t.xyz[3 * i] > 0.05f ? 1 : 0) + (t.xyz[3 * i + 1] > 0.05f ? 2 : 0)];
  for (int k = 0; k < 4; ++k) EXPECT_GT(q[k], 100) << "quadrant " << k;
  EXPECT_EQ(model::thin_surface(big, 20000).size(), big.size());  // fewer than target: all
}

TEST(ModelSurface, UnreadableMeshFilesAreOneLineErrors) {
  const fs::path d = temp_dir();
  // A PLY that declares faces but ends early; an OBJ without faces; an STL that is text noise.
  write(d / "trunc.ply",
        "ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\n"
        "property float z\nelement face 12\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0\n1 0 0\n");
  write(d / "nofaces.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
  write(d / "noise.stl", "this is not a mesh\n");
  for (const char* f : {"trunc.ply", "nofaces.obj", "noise.stl"}) {
    SCOPED_TRACE(f);
    const std::string path =
        write(d / "bad_mesh.yaml", std::string("name: x\nsurface: {file: ") + f + "}\n");
    std::string e;
    try {
      model::load_model_file(path);
    } catch (const model::ModelError& ex) {
      e = ex.what();
    }
    ASSERT_FALSE(e.empty()) << "no error for " << f;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
    EXPECT_NE(e.find(f), std::string::npos) << e;  // names the file
  }
}

TEST(ModelLookup, FindModelSearchesTheDataPathFirst) {
  const fs::path d = temp_dir();
  fs::create_directories(d / "models");
  write(d / "models" / "juice.yaml", "name: my_juice\nbox: {size: [0.1, 0.1, 0.1]}\n");
  EXPECT_EQ(model::find_model("juice", {d.string()}), (d / "models" / "juice.yaml").string());
  EXPECT_EQ(model::load_model("juice", {d.string()}).object.name, "my_juice");
  // Without it, the repository's models/.
  EXPECT_EQ(fs::path(model::find_model("juice", {})).filename(), "juice.yaml");
  EXPECT_EQ(model::find_model("nope", {d.string()}), "");
  EXPECT_EQ(model::load_model(std::string(TPSC_TEST_MODELS_DIR) + "/ball.yaml").object.name,
            "ball");
}

TEST(ModelLookup, EmbeddedCopiesMatchTheFiles) {
  const auto names = model::builtin_model_names();
  for (const auto& n : kBuiltins)
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  for (const auto& e : tpsc::model::detail::embedded_models()) {
    std::ifstream in(std::string(TPSC_TEST_MODELS_DIR) + "/" + e.first + ".yaml");
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_EQ(text, e.second) << e.first << ": rebuild to refresh the embedded copy";
  }
}

TEST(ModelGeometry, SupportGivesTheLowestPointOfARotatedBox) {
  const auto p = model::box_faces({0.2, 0.1, 0.3});
  const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  EXPECT_NEAR(model::support(p, I, {0, 0, -1}), 0.15, 1e-12);
  // 90 deg about x: z_world = y_object.
  const double Rx[9] = {1, 0, 0, 0, 0, -1, 0, 1, 0};
  EXPECT_NEAR(model::support(p, Rx, {0, 0, -1}), 0.05, 1e-12);
  const auto c = model::cylinder_faces(0.03, 0.1);
  EXPECT_NEAR(model::support(c, Rx, {0, 0, -1}), 0.03, 1e-12);
}

// ---- the plugin node, loaded as the host loads it --------------------------------------------

namespace {
struct Loaded {
  void* handle = nullptr;
  const sdk::PluginDescriptor* desc = nullptr;
};
Loaded load_plugin(const std::string& file) {
  const char* env = std::getenv("TPSC_PLUGIN_PATH");
  const std::string dir = env ? env : TPSC_TEST_PLUGIN_DIR;
  Loaded l;
  l.handle = dlopen((dir + "/" + file).c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!l.handle) return l;
  using Fn = const sdk::PluginDescriptor* (*)();
  auto fn = reinterpret_cast<Fn>(dlsym(l.handle, TPSC_PLUGIN_ENTRY_SYMBOL));
  if (fn) l.desc = fn();
  return l;
}
sdk::Params defaults(const sdk::ComponentInfo& info) {
  sdk::Params p;
  for (const auto& s : info.params)
    if (s.default_value) p.set(s.key, *s.default_value);
  return p;
}
}  // namespace

TEST(ModelNode, EmitsTheSameModelPointerEveryFrameAndIsNeverExhausted) {
  Loaded l = load_plugin("tpsc_model.so");
  if (!l.handle) GTEST_SKIP() << "plugin not built: " << dlerror();
  ASSERT_NE(l.desc, nullptr);
  ASSERT_EQ(l.desc->error, nullptr);
  const sdk::ComponentInfo* info = nullptr;
  for (const auto& c : l.desc->registry->components())
    if (c.type == "tpsc.source.model") info = &c;
  ASSERT_NE(info, nullptr);
  EXPECT_EQ(info->kind, sdk::ComponentKind::Source);
  auto comp = info->factory();
  auto* node = dynamic_cast<sdk::Node*>(comp.get());
  ASSERT_NE(node, nullptr);
  sdk::Config cfg;
  cfg.name = "model";
  cfg.params = defaults(*info);
  cfg.params.set("object", std::string("soda_can"));
  node->configure(cfg);
  std::shared_ptr<const sdk::ObjectModel> first;
  for (int f = 0; f < 5; ++f) {
    sdk::FrameIO io;
    io.index = f;
    EXPECT_TRUE(node->process(io));
    auto m = std::static_pointer_cast<const sdk::ObjectModel>(io.outputs().at("model").data);
    EXPECT_EQ(io.outputs().at("model").type, "ObjectModel");
    if (!first) first = m;
    EXPECT_EQ(m.get(), first.get());
  }
  EXPECT_EQ(first->name, "soda_can");
  EXPECT_EQ(first->symmetry_rotation_axes.size(), 1u);
  sdk::Config bad = cfg;
  bad.params.set("object", std::string("unicorn"));
  auto comp2 = info->factory();
  EXPECT_THROW(comp2->configure(bad), std::runtime_error);
}
