// Primitive detection on real Kinect data (mOSD, tests/data/real): the table plane against a
// plane fitted to the table-labelled points, box faces on the box labels (test0), cylinders on
// the cylindrical objects (test31); plus synthetic checks of the fit quality and the timing.
#include <gtest/gtest.h>
#include <pcl/features/integral_image_normal.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <Eigen/Core>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>
#include <set>

#include "tpsc/primitives/detector.h"
#include "tpsc/sdk/pcl_interop.h"

using namespace tpsc;
using tpsc::primitives::DetectorOptions;
using tpsc::primitives::PrimitiveDetector;

namespace {

const double kDeg = M_PI / 180.0;

std::string data_file(const std::string& rel) { return std::string(TPSC_REALDATA_DIR) + "/" + rel; }

// A real scene as the detector sees it: camera-frame points with normals (integral images,
// oriented towards the camera at the origin), every `stride`-th pixel, plus each point's label.
struct Scene {
  sdk::PointCloud cloud;
  std::vector<std::uint32_t> label;
};

bool load_scene(const std::string& rel, Scene& s, int stride = 2) {
  const std::string path = data_file(rel);
  if (!std::filesystem::exists(path)) return false;
  pcl::PointCloud<pcl::PointXYZRGBL>::Ptr raw(new pcl::PointCloud<pcl::PointXYZRGBL>);
  if (pcl::io::loadPCDFile(path, *raw) != 0 || raw->height <= 1) return false;
  pcl::PointCloud<pcl::Normal> normals;
  pcl::IntegralImageNormalEstimation<pcl::PointXYZRGBL, pcl::Normal> ne;
  ne.setNormalEstimationMethod(ne.COVARIANCE_MATRIX);
  ne.setMaxDepthChangeFactor(0.02f);
  ne.setNormalSmoothingSize(10.0f);
  ne.setInputCloud(raw);
  ne.compute(normals);
  s.cloud = sdk::PointCloud{};
  s.cloud.frame_id = "camera";
  s.cloud.viewpoints = {{0.f, 0.f, 0.f}};
  s.label.clear();
  for (std::uint32_t r = 0; r < raw->height; r += static_cast<std::uint32_t>(stride))
    for (std::uint32_t c = 0; c < raw->width; c += static_cast<std::uint32_t>(stride)) {
      const auto& p = (*raw)(c, r);
      const auto& n = normals(c, r);
      if (!std::isfinite(p.x) || !std::isfinite(n.normal_x) || !std::isfinite(n.normal_y) ||
          !std::isfinite(n.normal_z))
        continue;
      float nx = n.normal_x, ny = n.normal_y, nz = n.normal_z;
      if (nx * p.x + ny * p.y + nz * p.z > 0) nx = -nx, ny = -ny, nz = -nz;  // towards camera
      s.cloud.xyz.insert(s.cloud.xyz.end(), {p.x, p.y, p.z});
      s.cloud.normal.insert(s.cloud.normal.end(), {nx, ny, nz});
      s.cloud.rgb.insert(s.cloud.rgb.end(), {p.r, p.g, p.b});
      s.label.push_back(p.label);
    }
  return !s.cloud.empty();
}

bool is_table(std::uint32_t l) { return l >= 1 && l <= 9; }

Eigen::Vector3d vec(const sdk::Vec3& v) { return Eigen::Vector3d(v[0], v[1], v[2]); }

// Object labels with at least `min_points` points, and their centroids.
std::map<std::uint32_t, Eigen::Vector3d> objects(const Scene& s, std::size_t min_points) {
  std::map<std::uint32_t, std::pair<Eigen::Vector3d, std::size_t>> acc;
  for (std::size_t i = 0; i < s.label.size(); ++i) {
    if (s.label[i] == 0 || is_table(s.label[i])) continue;
    auto& a = acc[s.label[i]];
    if (a.second == 0) a.first.setZero();
    a.first += Eigen::Vector3d(s.cloud.xyz[3 * i], s.cloud.xyz[3 * i + 1], s.cloud.xyz[3 * i + 2]);
    ++a.second;
  }
  std::map<std::uint32_t, Eigen::Vector3d> out;
  for (auto& [l, a] : acc)
    if (a.second >= min_points) out[l] = a.first / static_cast<double>(a.second);
  return out;
}

double label_share(const Scene& s, const sdk::Primitive& p, std::uint32_t label) {
  if (p.inlier_indices.empty()) return 0.0;
  std::size_t k = 0;
  for (auto i : p.inlier_indices) k += s.label[i] == label;
  return static_cast<double>(k) / static_cast<double>(p.inlier_indices.size());
}

// Real-data options: camera frame, so no "up"; the largest plane of the scene is the table.
DetectorOptions real_options() {
  DetectorOptions o;
  o.up = {0, 0, 0};
  o.region_radius = 0.2;
  o.max_primitives = 6;
  o.distance_threshold = 0.006;  // Kinect noise at ~1 m
  return o;
}

#define LOAD_OR_SKIP(file, scene)                                                      \
  if (!load_scene(file, scene)) {                                                      \
    GTEST_SKIP() << "real data not found: " << data_file(file) << " (shared/ absent)"; \
  }

}  // namespace

TEST(RealData, TablePlaneOfTest0MatchesThePlaneFittedToTheTableLabels) {
  Scene s;
  LOAD_OR_SKIP("mosd/test0.pcd", s);
  std::vector<std::uint32_t> table;
  for (std::uint32_t i = 0; i < s.label.size(); ++i)
    if (is_table(s.label[i])) table.push_back(i);
  ASSERT_GT(table.size(), 1000u);
  std::array<double, 3> n_ref, c_ref;
  double rms_ref = 0;
  ASSERT_TRUE(primitives::fit_plane(s.cloud.xyz, table, n_ref, c_ref, rms_ref));

  PrimitiveDetector det(real_options());
  const auto set = det.detect(s.cloud, nullptr, 0);
  ASSERT_TRUE(det.support().has_value());
  const sdk::Primitive& sp = set.items.front();
  EXPECT_EQ(sp.name, "support");
  const Eigen::Vector3d n = vec(sp.direction), nr = vec(n_ref);
  const double angle = std::acos(std::min(1.0, std::fabs(n.dot(nr))));
  const double offset = std::fabs(nr.dot(vec(sp.point) - vec(c_ref)));
  std::printf("table: angle %.2f deg, offset %.1f mm, rms %.1f mm, %d inliers, %.1f x %.1f cm\n",
              angle / kDeg, offset * 1e3, sp.fit_rms * 1e3, sp.inliers, 200 * sp.half_u,
              200 * sp.half_v);
  EXPECT_LT(angle, 2.0 * kDeg);
  EXPECT_LT(offset, 0.01);
  EXPECT_LT(sp.fit_rms, 0.01);
  // The normal faces the camera (the camera is above the table).
  EXPECT_GT(n.dot(-vec(sp.point)), 0.0);
  // Most of its inliers are table points.
  std::size_t on_table = 0;
  for (auto i : sp.inlier_indices) on_table += is_table(s.label[i]);
  EXPECT_GT(static_cast<double>(on_table) / static_cast<double>(sp.inlier_indices.size()), 0.9);
}

TEST(RealData, BoxFacesOfTest0AreFoundOnTheBoxLabels) {
  Scene s;
  LOAD_OR_SKIP("mosd/test0.pcd", s);
  PrimitiveDetector det(real_options());
  det.detect(s.cloud, nullptr, 0);  // caches the table
  ASSERT_TRUE(det.support().has_value());
  const auto objs = objects(s, 400);
  ASSERT_GE(objs.size(), 2u);
  int frame = 1;
  for (const auto& [label, centre] : objs) {
    const std::array<double, 3> c{centre.x(), centre.y(), centre.z()};
    const auto set = det.detect(s.cloud, &c, frame++);
    int faces = 0;
    for (const auto& p : set.items)
      if (p.kind == sdk::PrimitiveKind::Plane && p.name != "support" &&
          label_share(s, p, label) > 0.8) {
        ++faces;
        EXPECT_LT(p.fit_rms, 0.006);
        EXPECT_GT(p.half_u, 0.01);
        EXPECT_LT(p.half_u, 0.3);
      }
    std::printf("label %u: %zu primitives, %d faces on the label, %.2f ms\n", label,
                set.items.size(), faces, det.stats().ms_total);
    EXPECT_GE(faces, 1) << "no face found on box label " << label;
  }
}

TEST(RealData, CylindersOfTest31HavePlausibleRadiusAndStandUpright) {
  Scene s;
  LOAD_OR_SKIP("mosd/test31.pcd", s);
  PrimitiveDetector det(real_options());
  det.detect(s.cloud, nullptr, 0);
  ASSERT_TRUE(det.support().has_value());
  const Eigen::Vector3d up = vec(det.support()->direction);
  const auto objs = objects(s, 400);
  ASSERT_GE(objs.size(), 1u);
  int frame = 1, with_cylinder = 0;
  for (const auto& [label, centre] : objs) {
    const std::array<double, 3> c{centre.x(), centre.y(), centre.z()};
    const auto set = det.detect(s.cloud, &c, frame++);
    bool found = false;
    for (const auto& p : set.items) {
      if (p.kind != sdk::PrimitiveKind::Cylinder || label_share(s, p, label) < 0.7) continue;
      const double tilt = std::acos(std::min(1.0, std::fabs(vec(p.direction).dot(up))));
      std::printf("label %u: cylinder r = %.1f mm, tilt %.1f deg, rms %.1f mm, h %.1f cm, %d in\n",
                  label, p.radius * 1e3, tilt / kDeg, p.fit_rms * 1e3, 100 * (p.h_max - p.h_min),
                  p.inliers);
      EXPECT_GT(p.radius, 0.015);
      EXPECT_LT(p.radius, 0.10);
      EXPECT_LT(tilt, 20 * kDeg);
      found = true;
    }
    with_cylinder += found;
  }
  std::printf("%d of %zu objects with a cylinder\n", with_cylinder, objs.size());
  EXPECT_GE(with_cylinder, static_cast<int>((objs.size() + 1) / 2));
}

TEST(RealData, DetectionOnACroppedVoxelizedNeighbourhoodTakesAboutAMillisecond) {
  Scene s;
  LOAD_OR_SKIP("mosd/test0.pcd", s);
  PrimitiveDetector det(real_options());
  det.detect(s.cloud, nullptr, 0);
  const auto objs = objects(s, 400);
  ASSERT_FALSE(objs.empty());
  const Eigen::Vector3d centre = objs.begin()->second;
  // The crop + voxel grid stages' output: 0.25 m around the object, 5 mm voxels.
  sdk::PclCloud full, cropped, voxel;
  sdk::to_pcl(s.cloud, full);
  for (const auto& p : full)
    if ((p.getVector3fMap().cast<double>() - centre).norm() < 0.25) cropped.push_back(p);
  pcl::VoxelGrid<sdk::PclPoint> vg;
  vg.setLeafSize(0.005f, 0.005f, 0.005f);
  vg.setInputCloud(cropped.makeShared());
  vg.filter(voxel);
  sdk::PointCloud in;
  sdk::from_pcl(voxel, in, true, true, false);
  for (std::size_t i = 0; i < in.size(); ++i) {  // voxel means of normals: renormalize
    Eigen::Map<Eigen::Vector3f> n(&in.normal[3 * i]);
    n.normalize();
  }
  const std::array<double, 3> c{centre.x(), centre.y(), centre.z()};
  det.detect(in, &c, 1);  // warm-up
  const int runs = 50;
  double total = 0, worst = 0, wall = 0;
  std::size_t prims = 0;
  for (int k = 0; k < runs; ++k) {
    const auto set = det.detect(in, &c, 2 + k);
    total += det.stats().cpu_ms_total;
    wall += det.stats().ms_total;
    worst = std::max(worst, det.stats().cpu_ms_total);
    prims = set.items.size();
  }
  std::printf(
      "detect: %zu points in, %d in the region, %zu primitives, CPU %.3f ms mean, %.3f max "
      "(wall %.3f ms mean)\n",
      in.size(), det.stats().region_points, prims, total / runs, worst, wall / runs);
  EXPECT_GE(prims, 2u);
  EXPECT_LT(total / runs, 10.0);  // generous bound for a loaded CI machine; the target is ~1 ms
}

TEST(Detector, SyntheticPlaneAndCylinderAreRecoveredWithTheirExtents) {
  // A table (z = 0) and a vertical can of radius 4 cm standing on it, with 1 mm noise.
  std::mt19937 g(5);
  std::normal_distribution<float> noise(0.f, 0.001f);
  sdk::PointCloud cloud;
  auto add = [&](float x, float y, float z, float nx, float ny, float nz) {
    cloud.xyz.insert(cloud.xyz.end(), {x + noise(g), y + noise(g), z + noise(g)});
    cloud.normal.insert(cloud.normal.end(), {nx, ny, nz});
  };
  for (float x = -0.3f; x <= 0.3f; x += 0.005f)
    for (float y = -0.2f; y <= 0.2f; y += 0.005f) add(x, y, 0.f, 0, 0, 1);
  const float r = 0.04f;
  for (float a = -2.0f; a <= 2.0f; a += 0.06f)  // the half facing a camera at -y... ±115°
    for (float z = 0.005f; z <= 0.12f; z += 0.005f)
      add(0.1f + r * std::sin(a), 0.05f - r * std::cos(a), z, std::sin(a), -std::cos(a), 0);
  cloud.viewpoints = {{0.f, -1.f, 1.f}};
  DetectorOptions o;
  o.min_inliers = 40;
  PrimitiveDetector det(o);
  const std::array<double, 3> c{0.1, 0.05, 0.06};
  const auto set = det.detect(cloud, &c, 0);
  ASSERT_TRUE(det.support().has_value());
  EXPECT_NEAR(det.support()->direction[2], 1.0, 1e-3);
  EXPECT_NEAR(det.support()->point[2], 0.0, 1e-3);
  EXPECT_NEAR(det.support()->half_u, 0.3, 0.01);
  EXPECT_NEAR(det.support()->half_v, 0.2, 0.01);
  EXPECT_NEAR(det.support()->fit_rms, 0.001, 0.0005);
  const sdk::Primitive* cyl = nullptr;
  for (const auto& p : set.items)
    if (p.kind == sdk::PrimitiveKind::Cylinder) cyl = &p;
  ASSERT_NE(cyl, nullptr);
  EXPECT_NEAR(cyl->radius, 0.04, 0.003);
  EXPECT_NEAR(std::fabs(cyl->direction[2]), 1.0, 0.01);
  EXPECT_NEAR(cyl->point[0], 0.1, 0.003);
  EXPECT_NEAR(cyl->point[1], 0.05, 0.003);
  EXPECT_NEAR(cyl->point[2], 0.0625, 0.01);
  EXPECT_NEAR(cyl->h_max - cyl->h_min, 0.115, 0.015);
  EXPECT_LT(cyl->fit_rms, 0.002);
  // The mantle is not cut into planar strips.
  for (const auto& p : set.items)
    if (p.kind == sdk::PrimitiveKind::Plane && p.name != "support") {
      EXPECT_LT(p.inliers, 200);
    }
}

TEST(Detector, SupportIsCachedAndRefreshedEveryNFrames) {
  sdk::PointCloud cloud;
  for (float x = -0.3f; x <= 0.3f; x += 0.01f)
    for (float y = -0.2f; y <= 0.2f; y += 0.01f) {
      cloud.xyz.insert(cloud.xyz.end(), {x, y, 0.5f});
      cloud.normal.insert(cloud.normal.end(), {0, 0, 1});
    }
  DetectorOptions o;
  o.support_refresh = 5;
  PrimitiveDetector det(o);
  int refreshed = 0;
  for (int f = 0; f < 12; ++f) {
    const auto set = det.detect(cloud, nullptr, f);
    ASSERT_FALSE(set.items.empty());
    EXPECT_EQ(set.items.front().name, "support");
    refreshed += det.stats().support_refreshed;
    EXPECT_EQ(set.items.front().inlier_indices.empty(), !det.stats().support_refreshed);
  }
  EXPECT_EQ(refreshed, 3);  // frames 0, 5, 10
  // Without any plane in view the cached support stays.
  sdk::PointCloud empty;
  const auto set = det.detect(empty, nullptr, 20);
  ASSERT_EQ(set.items.size(), 1u);
  EXPECT_NEAR(set.items[0].point[2], 0.5, 1e-6);
}

TEST(Detector, EmptyAndNonFiniteInputGiveNoPrimitives) {
  PrimitiveDetector det;
  sdk::PointCloud cloud;
  EXPECT_TRUE(det.detect(cloud, nullptr, 0).items.empty());
  const float nan = std::nanf("");
  for (int i = 0; i < 500; ++i) {
    cloud.xyz.insert(cloud.xyz.end(), {nan, 0.f, 1.f});
    cloud.normal.insert(cloud.normal.end(), {0.f, 0.f, 1.f});
  }
  EXPECT_TRUE(det.detect(cloud, nullptr, 1).items.empty());
}

TEST(Detector, AHorizontalObjectFaceIsNotTakenForTheSupport) {
  // The top of a 20 x 15 cm box in the air (the crop around a lifted object holds no table).
  sdk::PointCloud cloud;
  for (float x = -0.1f; x <= 0.1f; x += 0.005f)
    for (float y = -0.075f; y <= 0.075f; y += 0.005f) {
      cloud.xyz.insert(cloud.xyz.end(), {x, y, 1.05f});
      cloud.normal.insert(cloud.normal.end(), {0, 0, 1});
    }
  PrimitiveDetector det;
  const auto set = det.detect(cloud, nullptr, 0);
  EXPECT_FALSE(det.support().has_value());
  ASSERT_EQ(set.items.size(), 1u);  // found as an object plane instead
  EXPECT_EQ(set.items[0].name, "plane0");
}

TEST(Detector, ALargeTopFaceAboveThePredictedCentreIsNotTheSupport) {
  // A lifted 40 x 30 cm crate: its top face is large enough for a table, but lies above the
  // predicted centre of the object.
  sdk::PointCloud cloud;
  for (float x = -0.2f; x <= 0.2f; x += 0.005f)
    for (float y = -0.15f; y <= 0.15f; y += 0.005f) {
      cloud.xyz.insert(cloud.xyz.end(), {x, y, 1.125f});
      cloud.normal.insert(cloud.normal.end(), {0, 0, 1});
    }
  PrimitiveDetector det;
  const std::array<double, 3> centre{0.0, 0.0, 1.0};
  det.detect(cloud, &centre, 0);
  EXPECT_FALSE(det.support().has_value());
  const std::array<double, 3> under{0.0, 0.0, 1.3};  // an object standing on it
  det.detect(cloud, &under, 1);  // no search: the next one is due support_retry frames later
  EXPECT_FALSE(det.support().has_value());
  EXPECT_FALSE(det.stats().support_refreshed);
  det.detect(cloud, &under, DetectorOptions{}.support_retry);
  EXPECT_TRUE(det.support().has_value());
}

namespace {

// A table (z = 0), a vertical can (radius 4 cm) and a box face (a vertical 10 x 10 cm square at
// y = -0.05 facing the camera), 1 mm noise.
sdk::PointCloud table_can_and_face() {
  std::mt19937 g(11);
  std::normal_distribution<float> noise(0.f, 0.001f);
  sdk::PointCloud cloud;
  auto add = [&](float x, float y, float z, float nx, float ny, float nz) {
    cloud.xyz.insert(cloud.xyz.end(), {x + noise(g), y + noise(g), z + noise(g)});
    cloud.normal.insert(cloud.normal.end(), {nx, ny, nz});
  };
  for (float x = -0.3f; x <= 0.3f; x += 0.005f)
    for (float y = -0.2f; y <= 0.2f; y += 0.005f) add(x, y, 0.f, 0, 0, 1);
  const float r = 0.04f;
  for (float a = -2.0f; a <= 2.0f; a += 0.06f)
    for (float z = 0.005f; z <= 0.12f; z += 0.005f)
      add(0.1f + r * std::sin(a), 0.05f - r * std::cos(a), z, std::sin(a), -std::cos(a), 0);
  for (float x = -0.05f; x <= 0.05f; x += 0.005f)
    for (float z = 0.01f; z <= 0.11f; z += 0.005f) add(x, -0.05f, z, 0, -1, 0);
  cloud.viewpoints = {{0.f, -1.f, 1.f}};
  return cloud;
}

sdk::ObjectModel model_with(int planes, int cylinders) {
  sdk::ObjectModel m;
  for (int i = 0; i < planes; ++i) m.primitives.push_back(sdk::Primitive{});
  for (int i = 0; i < cylinders; ++i) {
    sdk::Primitive p;
    p.kind = sdk::PrimitiveKind::Cylinder;
    p.radius = 0.04;
    m.primitives.push_back(p);
  }
  return m;
}

int count_kind(const sdk::PrimitiveSet& s, sdk::PrimitiveKind k) {
  int n = 0;
  for (const auto& p : s.items) n += p.kind == k && p.name != "support";
  return n;
}

}  // namespace

TEST(Detector, OnlyThePrimitiveKindsOfTheModelAreSearchedForAtMostAsManyAsItHas) {
  const auto cloud = table_can_and_face();
  DetectorOptions o;
  o.min_inliers = 40;
  const std::array<double, 3> c{0.05, 0.0, 0.06};
  PrimitiveDetector any(o);
  const auto all = any.detect(cloud, &c, 0);
  EXPECT_GE(count_kind(all, sdk::PrimitiveKind::Cylinder), 1);
  EXPECT_GE(count_kind(all, sdk::PrimitiveKind::Plane), 1);

  PrimitiveDetector boxy(o);  // a box: planes only
  const auto box_model = model_with(6, 0);
  boxy.set_model(&box_model);
  const auto b = boxy.detect(cloud, &c, 0);
  EXPECT_EQ(count_kind(b, sdk::PrimitiveKind::Cylinder), 0);
  EXPECT_GE(count_kind(b, sdk::PrimitiveKind::Plane), 1);
  ASSERT_TRUE(boxy.support().has_value());

  PrimitiveDetector can(o);  // one cylinder, no plane: exactly the mantle
  const auto can_model = model_with(0, 1);
  can.set_model(&can_model);
  const auto k = can.detect(cloud, &c, 0);
  EXPECT_EQ(count_kind(k, sdk::PrimitiveKind::Cylinder), 1);
  EXPECT_EQ(count_kind(k, sdk::PrimitiveKind::Plane), 0);
  for (const auto& p : k.items) {
    if (p.kind == sdk::PrimitiveKind::Cylinder) {
      EXPECT_NEAR(p.radius, 0.04, 0.003);
    }
  }

  PrimitiveDetector ball(o);  // neither: the support only, no region search at all
  const auto ball_model = model_with(0, 0);
  ball.set_model(&ball_model);
  const auto s = ball.detect(cloud, &c, 0);
  ASSERT_EQ(s.items.size(), 1u);
  EXPECT_EQ(s.items[0].name, "support");
  EXPECT_EQ(ball.stats().region_points, 0);

  ball.set_model(nullptr);  // no model again: everything
  EXPECT_GE(count_kind(ball.detect(cloud, &c, 1), sdk::PrimitiveKind::Cylinder), 1);
}

TEST(Detector, EarlyTerminationScoresFewerHypothesesAndFindsTheSamePrimitives) {
  const auto cloud = table_can_and_face();
  DetectorOptions o;
  o.min_inliers = 40;
  o.max_iterations = 200;
  o.support_iterations = 200;
  const std::array<double, 3> c{0.05, 0.0, 0.06};
  DetectorOptions full = o;
  full.early_stop = false;
  PrimitiveDetector fast(o), slow(full);
  const auto a = fast.detect(cloud, &c, 0);
  const auto b = slow.detect(cloud, &c, 0);
  EXPECT_LT(fast.stats().iterations, slow.stats().iterations / 2);
  ASSERT_EQ(count_kind(a, sdk::PrimitiveKind::Cylinder),
            count_kind(b, sdk::PrimitiveKind::Cylinder));
  // Every primitive found without early termination has a twin with it (kind, direction, place).
  for (const auto& p : b.items) {
    if (p.inliers < 200) continue;  // small leftovers may differ
    bool twin = false;
    for (const auto& q : a.items) {
      if (q.kind != p.kind) continue;
      const double cosd = std::fabs(vec(p.direction).normalized().dot(vec(q.direction)));
      twin |= cosd > std::cos(2 * kDeg) && (vec(p.point) - vec(q.point)).norm() < 0.01;
    }
    EXPECT_TRUE(twin) << p.name << " (" << p.inliers << " inliers) has no twin";
  }
}

TEST(Detector, TheSameFrameGivesIdenticalPrimitives) {
  const auto cloud = table_can_and_face();
  DetectorOptions o;
  o.min_inliers = 40;
  const std::array<double, 3> c{0.05, 0.0, 0.06};
  PrimitiveDetector d1(o), d2(o);
  const auto a = d1.detect(cloud, &c, 7);
  const auto b = d2.detect(cloud, &c, 7);
  ASSERT_EQ(a.items.size(), b.items.size());
  for (std::size_t i = 0; i < a.items.size(); ++i) {
    EXPECT_EQ(a.items[i].name, b.items[i].name);
    EXPECT_EQ(a.items[i].inlier_indices, b.items[i].inlier_indices);
    for (int j = 0; j < 3; ++j) EXPECT_EQ(a.items[i].direction[j], b.items[i].direction[j]);
  }
}
