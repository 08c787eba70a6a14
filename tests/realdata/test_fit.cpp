// Primitive fitting (the logic of `tpsc model fit`) on labelled real objects of the mOSD scenes.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "realdata_common.h"
#include "tpsc/sequence/cloud_io.h"
#include "tpsc/sequence/fit.h"

namespace fs = std::filesystem;
using namespace tpsc;

namespace {
// The points of one label of a labelled mOSD scene, in the camera frame, with their colours.
bool cut_label(const std::string& file, std::uint32_t label, sdk::PointCloud& out) {
  seq::LoadedCloud c;
  std::string err;
  if (!seq::load_cloud(file, c, err)) return false;
  out = sdk::PointCloud{};
  out.frame_id = "camera";
  for (std::size_t i = 0; i < c.cloud.size(); ++i) {
    if (c.label[i] != label) continue;
    out.xyz.insert(out.xyz.end(), &c.cloud.xyz[3 * i], &c.cloud.xyz[3 * i + 3]);
    out.rgb.insert(out.rgb.end(), &c.cloud.rgb[3 * i], &c.cloud.rgb[3 * i + 3]);
  }
  out.viewpoints = {{0, 0, 0}};
  return !out.empty();
}
double dot(const sdk::Vec3& a, const sdk::Vec3& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
}  // namespace

TEST(RealFit, BoxLabelOfMosdTest0GivesOrthogonalPlanes) {
  const std::string file = realdata::dir() + "/mosd/test0.pcd";
  if (!fs::exists(file)) GTEST_SKIP() << "real data not found at " << file;
  for (std::uint32_t label : {20u, 30u}) {
    sdk::PointCloud box;
    ASSERT_TRUE(cut_label(file, label, box));
    seq::FitOptions o;
    o.viewpoint = std::array<float, 3>{0, 0, 0};
    seq::FitResult r;
    std::string err;
    ASSERT_TRUE(seq::fit_primitives(box, o, r, err)) << err;
    sdk::Vec3 ax, on_axis;
    EXPECT_FALSE(seq::fitted_symmetry_axis(r, ax, on_axis)) << "a box has no symmetry axis";
    std::vector<const sdk::Primitive*> planes;
    std::size_t explained = 0;
    for (const auto& p : r.primitives) {
      std::printf(
          "label %u: %s %s inliers %d rms %.2f mm n=(%.2f %.2f %.2f) half %.3f x %.3f r %.3f\n",
          label, p.name.c_str(), sdk::to_string(p.kind), p.inliers, 1e3 * p.fit_rms, p.direction[0],
          p.direction[1], p.direction[2], p.half_u, p.half_v, p.radius);
      if (p.kind == sdk::PrimitiveKind::Plane) planes.push_back(&p);
      explained += static_cast<std::size_t>(p.inliers);
    }
    ASSERT_GE(planes.size(), 2u) << "label " << label;
    // The largest face and the largest face perpendicular to it (two sides of the box) face the
    // camera and fit to a few mm.
    const sdk::Primitive* side = nullptr;
    for (std::size_t k = 1; k < planes.size() && !side; ++k)
      if (std::fabs(dot(planes[0]->direction, planes[k]->direction)) < 0.2) side = planes[k];
    ASSERT_NE(side, nullptr) << "label " << label << ": no face perpendicular to the first";
    for (const auto* p : {planes[0], side}) {
      EXPECT_LT(dot(p->direction, p->point), 0.0) << "outward normals face the sensor";
      EXPECT_LT(p->fit_rms, 0.004);
      EXPECT_GT(std::max(p->half_u, p->half_v), 0.02);
      EXPECT_LT(std::max(p->half_u, p->half_v), 0.3);
    }
    EXPECT_GT(static_cast<double>(explained), 0.6 * static_cast<double>(r.cloud.size()))
        << "label " << label;
  }
}

TEST(RealFit, CylinderLabelsOfMosdTest31GiveUprightCylindersOfPlausibleRadius) {
  const std::string file = realdata::dir() + "/mosd/test31.pcd";
  if (!fs::exists(file)) GTEST_SKIP() << "real data not found at " << file;
  // The table (label 1) gives the up direction.
  sdk::PointCloud table;
  ASSERT_TRUE(cut_label(file, 1, table));
  seq::FitOptions to;
  to.cylinders = false;
  to.max_primitives = 1;
  to.leaf = 0.01;
  to.viewpoint = std::array<float, 3>{0, 0, 0};
  seq::FitResult tr;
  std::string err;
  ASSERT_TRUE(seq::fit_primitives(table, to, tr, err)) << err;
  const sdk::Vec3 up = tr.primitives[0].direction;
  EXPECT_GT(tr.primitives[0].inliers, static_cast<int>(0.8 * static_cast<double>(tr.cloud.size())));
  // Labels 30 and 40 are a can and a tube standing on it.
  for (std::uint32_t label : {30u, 40u}) {
    sdk::PointCloud obj;
    ASSERT_TRUE(cut_label(file, label, obj));
    seq::FitOptions o;
    o.viewpoint = std::array<float, 3>{0, 0, 0};
    seq::FitResult r;
    ASSERT_TRUE(seq::fit_primitives(obj, o, r, err)) << err;
    for (const auto& p : r.primitives)
      std::printf("label %u: %s inliers %d rms %.2f mm dir=(%.2f %.2f %.2f) r %.4f h %.3f..%.3f\n",
                  label, p.name.c_str(), p.inliers, 1e3 * p.fit_rms, p.direction[0], p.direction[1],
                  p.direction[2], p.radius, p.h_min, p.h_max);
    ASSERT_FALSE(r.primitives.empty());
    const sdk::Primitive& c = r.primitives[0];
    ASSERT_EQ(c.kind, sdk::PrimitiveKind::Cylinder) << "label " << label;
    EXPECT_GT(c.radius, 0.02) << "label " << label;
    EXPECT_LT(c.radius, 0.08) << "label " << label;
    EXPECT_GT(std::fabs(dot(c.direction, up)), 0.95) << "label " << label << ": axis not upright";
    EXPECT_LT(c.fit_rms, 0.003);
    EXPECT_GT(c.h_max - c.h_min, 0.1) << "label " << label;
    EXPECT_GT(c.inliers, static_cast<int>(0.4 * static_cast<double>(r.cloud.size())));
    // Cylinder-dominated: its axis is the model's symmetry axis (model.yaml `symmetry:`), through
    // the mantle's axis.
    sdk::Vec3 axis, on_axis;
    ASSERT_TRUE(seq::fitted_symmetry_axis(r, axis, on_axis)) << "label " << label;
    EXPECT_GT(std::fabs(dot(axis, c.direction)), 0.9999) << "label " << label;
    const sdk::Vec3 d{on_axis[0] - c.point[0], on_axis[1] - c.point[1], on_axis[2] - c.point[2]};
    const double along = dot(d, c.direction);
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(d[k], along * c.direction[k], 1e-6) << "label " << label;
  }
}

TEST(RealFit, ObjMeshIsSampledWithOutwardNormalsAndFitsIntoSixFaces) {
  realdata::TempDir tmp("mesh");
  // A 0.1 m cube wound inside out (every face normal inward): the sampler turns them outward.
  std::ofstream f(tmp.path / "cube.obj");
  f << "v 0 0 0\nv 0.1 0 0\nv 0.1 0.1 0\nv 0 0.1 0\nv 0 0 0.1\nv 0.1 0 0.1\nv 0.1 0.1 0.1\nv 0 0.1 "
       "0.1\n"
       "f 2 3 4 1\nf 8 7 6 5\nf 5 6 2 1\nf 6 7 3 2\nf 7 8 4 3\nf 8 5 1 4\n";
  f.close();
  sdk::PointCloud c;
  std::string err;
  ASSERT_TRUE(seq::load_cloud_or_mesh((tmp.path / "cube.obj").string(), 0.004, c, err)) << err;
  EXPECT_NEAR(static_cast<double>(c.size()), 0.06 / (0.004 * 0.004), 200.0);
  ASSERT_TRUE(c.has_normals());
  std::size_t outward = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    double d = 0;
    for (int k = 0; k < 3; ++k) d += (c.xyz[3 * i + k] - 0.05) * c.normal[3 * i + k];
    outward += d > 0;
  }
  EXPECT_GT(static_cast<double>(outward), 0.99 * static_cast<double>(c.size()));
  seq::FitOptions o;
  o.cylinders = false;
  o.min_inliers = 100;
  seq::FitResult r;
  ASSERT_TRUE(seq::fit_primitives(c, o, r, err)) << err;
  EXPECT_EQ(r.primitives.size(), 6u);
  for (const auto& p : r.primitives) {
    EXPECT_NEAR(std::max(p.half_u, p.half_v), 0.05, 0.006) << p.name;
    // Outward: the face centre minus the cube centre points along the normal.
    double d = 0;
    for (int k = 0; k < 3; ++k) d += (p.point[k] - 0.05) * p.direction[k];
    EXPECT_NEAR(d, 0.05, 0.005) << p.name;
  }
}

TEST(RealFit, AFlatTinWhoseLidHoldsMostPointsIsSymmetricAboutItsAxis) {
  // test31 label 20: a tin 20 cm across and 7 cm high; its lid (a plane normal to the axis) has
  // more inliers than its rim (the cylinder), and turning it about its axis changes nothing.
  const std::string file = realdata::dir() + "/mosd/test31.pcd";
  if (!fs::exists(file)) GTEST_SKIP() << "real data not found at " << file;
  sdk::PointCloud obj;
  ASSERT_TRUE(cut_label(file, 20, obj));
  seq::FitOptions o;
  o.viewpoint = std::array<float, 3>{0, 0, 0};
  seq::FitResult r;
  std::string err;
  ASSERT_TRUE(seq::fit_primitives(obj, o, r, err)) << err;
  ASSERT_NE(r.primitives[0].kind, sdk::PrimitiveKind::Cylinder) << "the lid is the largest";
  sdk::Vec3 axis, on_axis;
  ASSERT_TRUE(seq::fitted_symmetry_axis(r, axis, on_axis));
  for (const auto& p : r.primitives) {
    if (p.kind == sdk::PrimitiveKind::Plane && p.inliers > 500) {
      EXPECT_GT(std::fabs(dot(axis, p.direction)), 0.98) << "the lid is normal to the axis";
    }
  }
}
