// Behaviour of the preprocessing algorithms (method.md §8), with real PCL for the PCL variants.
#include <gtest/gtest.h>
#include <omp.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "tpsc/preprocess/preprocess.h"
#include "tpsc/testing/box_scene.h"

namespace {

namespace sdk = tpsc::sdk;
namespace pre = tpsc::pre;
namespace test_scene = tpsc::test_scene;
const float kNaN = std::numeric_limits<float>::quiet_NaN();

sdk::Camera camera_at(const Eigen::Vector3d& eye, const Eigen::Quaterniond& q) {
  sdk::Camera c;
  c.world_from_camera.t = {eye.x(), eye.y(), eye.z()};
  c.world_from_camera.q = {q.x(), q.y(), q.z(), q.w()};
  return c;
}

void push(sdk::PointCloud& c, float x, float y, float z, std::uint8_t s = 0) {
  c.xyz.insert(c.xyz.end(), {x, y, z});
  c.rgb.insert(c.rgb.end(), {10, 20, 30});
  c.sensor.push_back(s);
}

// Bit-for-bit equality of two clouds (NaN normals included), every channel.
void expect_same_cloud(const sdk::PointCloud& a, const sdk::PointCloud& b,
                       const std::string& what) {
  auto bytes = [](const std::vector<float>& v) {
    return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(float));
  };
  EXPECT_EQ(a.size(), b.size()) << what;
  EXPECT_TRUE(bytes(a.xyz) == bytes(b.xyz)) << what;
  EXPECT_TRUE(bytes(a.normal) == bytes(b.normal)) << what;
  EXPECT_EQ(a.rgb, b.rgb) << what;
  EXPECT_EQ(a.sensor, b.sensor) << what;
  EXPECT_EQ(a.viewpoints, b.viewpoints) << what;
  EXPECT_EQ(a.frame_id, b.frame_id) << what;
  EXPECT_EQ(a.stamp, b.stamp) << what;
}

// A random cloud in a box of `extent` at `origin`: clusters (several points per voxel), NaN/inf
// points, normals with some NaN, colours and sensors where asked.
sdk::PointCloud random_cloud(std::mt19937& rng, std::size_t n, float extent, float origin,
                             bool normals, bool colors, bool sensors) {
  std::uniform_real_distribution<float> u(0.0f, extent), nd(-1.0f, 1.0f), jitter(-0.003f, 0.003f);
  std::uniform_int_distribution<int> byte(0, 255), pick(0, 99);
  sdk::PointCloud c;
  c.stamp = 1.5;
  c.viewpoints = {{0.f, 0.f, 1.f}, {1.f, 0.f, 1.f}};
  float last[3] = {origin, origin, origin};
  for (std::size_t i = 0; i < n; ++i) {
    float p[3];
    const int r = pick(rng);
    for (int k = 0; k < 3; ++k)
      p[k] = r < 60 ? last[k] + jitter(rng) : origin + u(rng);  // 60 %: near the previous one
    if (r == 99) p[1] = kNaN;
    if (r == 98) p[2] = std::numeric_limits<float>::infinity();
    for (int k = 0; k < 3; ++k) {
      c.xyz.push_back(p[k]);
      if (std::isfinite(p[k])) last[k] = p[k];
    }
    if (normals)
      for (int k = 0; k < 3; ++k) c.normal.push_back(r == 97 ? kNaN : nd(rng));
    if (colors)
      for (int k = 0; k < 3; ++k) c.rgb.push_back(static_cast<std::uint8_t>(byte(rng)));
    if (sensors) c.sensor.push_back(static_cast<std::uint8_t>(r % 2));
  }
  return c;
}

TEST(Fuse, PutsAPointSeenByTwoCamerasAtTheSameWorldPosition) {
  const Eigen::Vector3d W(0.1, -0.2, 0.05);
  const Eigen::Vector3d e0(1.0, 0.2, 0.8), e1(-0.7, 0.9, 1.1);
  const Eigen::Quaterniond q0(Eigen::AngleAxisd(2.0, Eigen::Vector3d(0.1, 1, 0.3).normalized()));
  const Eigen::Quaterniond q1(Eigen::AngleAxisd(-1.2, Eigen::Vector3d(1, 0.2, -0.4).normalized()));
  sdk::RgbdFrame f;
  f.cameras = {camera_at(e0, q0), camera_at(e1, q1)};
  f.views.resize(2);
  const Eigen::Vector3d p0 = q0.inverse() * (W - e0), p1 = q1.inverse() * (W - e1);
  push(f.views[0], kNaN, kNaN, kNaN);  // an invalid pixel: dropped
  push(f.views[0], float(p0.x()), float(p0.y()), float(p0.z()));
  push(f.views[1], float(p1.x()), float(p1.y()), float(p1.z()));
  sdk::PointCloud out;
  pre::fuse(f, out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out.frame_id, "world");
  for (int i = 0; i < 2; ++i)
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(out.xyz[3 * i + k], W[k], 1e-5) << i << " " << k;
  EXPECT_EQ(out.sensor, (std::vector<std::uint8_t>{0, 1}));
  ASSERT_EQ(out.viewpoints.size(), 2u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(out.viewpoints[0][k], e0[k], 1e-6);
    EXPECT_NEAR(out.viewpoints[1][k], e1[k], 1e-6);
  }
  EXPECT_EQ(out.rgb[3], 10);
}

TEST(Fuse, ReusedOutputBufferAndThreadCountGiveTheSameCloudAsAFreshOne) {
  test_scene::BoxScene sc;
  const sdk::RgbdFrame f = test_scene::render(sc);
  sdk::PointCloud fresh;
  pre::fuse(f, fresh);
  ASSERT_GT(fresh.size(), 100000u);
  // A buffer that held a larger cloud with normals (as a reused node buffer may).
  sdk::PointCloud reused;
  reused.xyz.assign(3 * (fresh.size() + 1000), 7.0f);
  reused.normal.assign(reused.xyz.size(), 1.0f);
  reused.viewpoints = {{9.f, 9.f, 9.f}};
  for (int threads : {1, 2, 3}) {
    omp_set_num_threads(threads);
    pre::fuse(f, reused);
    EXPECT_EQ(reused.xyz, fresh.xyz) << threads << " threads";
    EXPECT_EQ(reused.rgb, fresh.rgb);
    EXPECT_EQ(reused.sensor, fresh.sensor);
    EXPECT_TRUE(reused.normal.empty());
    EXPECT_EQ(reused.viewpoints, fresh.viewpoints);
  }
}

TEST(Fuse, AllFiniteChunksGiveTheSameBitsAsChunksWithInvalidPoints) {
  test_scene::BoxScene sc;
  sc.cameras = 2;
  const sdk::RgbdFrame f = test_scene::render(sc);
  // dense: only the finite points (every chunk takes the all-finite path); holes: the same
  // points with a NaN point after every 5000 (every chunk takes the per-point path).
  sdk::RgbdFrame dense = f, holes = f;
  for (std::size_t v = 0; v < f.views.size(); ++v) {
    sdk::PointCloud d, h;
    const sdk::PointCloud& in = f.views[v];
    for (std::size_t i = 0; i < in.size(); ++i) {
      const float* p = &in.xyz[3 * i];
      if (!(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]))) continue;
      for (sdk::PointCloud* c : {&d, &h}) {
        c->xyz.insert(c->xyz.end(), p, p + 3);
        c->rgb.insert(c->rgb.end(), &in.rgb[3 * i], &in.rgb[3 * i] + 3);
      }
      if (d.size() % 5000 == 0) {
        h.xyz.insert(h.xyz.end(), {kNaN, 0.f, 0.f});
        h.rgb.insert(h.rgb.end(), {1, 2, 3});
      }
    }
    ASSERT_GT(d.size(), 50000u);
    dense.views[v] = d;
    holes.views[v] = h;
  }
  for (bool colours : {true, false}) {
    if (!colours)
      for (sdk::RgbdFrame* fr : {&dense, &holes})
        for (auto& v : fr->views) v.rgb.clear();
    sdk::PointCloud a, b;
    pre::fuse(dense, a);
    pre::fuse(holes, b);
    expect_same_cloud(a, b, colours ? "colours" : "white");
    ASSERT_EQ(a.size(), dense.views[0].size() + dense.views[1].size());
    EXPECT_EQ(a.sensor.front(), 0);
    EXPECT_EQ(a.sensor.back(), 1);
    if (!colours) {
      EXPECT_EQ(a.rgb[0], 255);
    }
  }
}

TEST(Crop, KeepsPointsWithinTheRadiusAndDropsTheRestAndNonFinite) {
  sdk::PointCloud c;
  push(c, 0.f, 0.f, 0.f, 0);
  push(c, 0.24f, 0.f, 0.f, 1);
  push(c, 0.f, 0.26f, 0.f, 2);
  push(c, kNaN, 0.f, 0.f, 0);
  push(c, std::numeric_limits<float>::infinity(), 0.f, 0.f, 0);
  push(c, 0.1f, 0.1f, 0.1f, 1);
  c.viewpoints = {{0, 0, 1}, {1, 0, 0}, {0, 1, 0}};
  sdk::PointCloud out;
  const float center[3] = {0.f, 0.f, 0.f};
  pre::crop_sphere(c, center, 0.25f, out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_FLOAT_EQ(out.xyz[3], 0.24f);
  EXPECT_EQ(out.sensor, (std::vector<std::uint8_t>{0, 1, 1}));
  EXPECT_EQ(out.viewpoints.size(), 3u);
  EXPECT_EQ(out.rgb.size(), 9u);
  // No centre: every finite point passes.
  pre::crop_sphere(c, nullptr, 0.25f, out);
  EXPECT_EQ(out.size(), 4u);
}

TEST(Crop, SeveralSpheresKeepTheirUnionInOrderAndOneSphereIsCropIndices) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  sdk::PointCloud c;
  for (int i = 0; i < 5000; ++i) push(c, u(rng), u(rng), u(rng), 0);
  push(c, kNaN, 0.f, 0.f, 0);
  const std::vector<pre::CropSphere> spheres = {
      {{-0.5f, 0.f, 0.f}, 0.3f}, {{-0.3f, 0.1f, 0.f}, 0.25f}, {{0.6f, -0.4f, 0.2f}, 0.2f}};
  std::vector<std::uint32_t> keep;
  const std::size_t m = pre::crop_indices_any(c, spheres, keep);
  std::vector<std::uint32_t> expected;
  for (std::size_t i = 0; i < c.size(); ++i)
    for (const auto& s : spheres) {
      const float dx = c.xyz[3 * i] - s.centre[0], dy = c.xyz[3 * i + 1] - s.centre[1],
                  dz = c.xyz[3 * i + 2] - s.centre[2];
      if (dx * dx + dy * dy + dz * dz <= s.radius * s.radius) {
        expected.push_back(static_cast<std::uint32_t>(i));
        break;
      }
    }
  ASSERT_GT(expected.size(), 50u);
  ASSERT_EQ(m, expected.size());
  EXPECT_TRUE(std::equal(expected.begin(), expected.end(), keep.begin()));
  std::vector<std::uint32_t> one;
  const std::size_t m1 = pre::crop_indices(c, spheres[2].centre, spheres[2].radius, one);
  ASSERT_EQ(pre::crop_indices_any(c, {spheres[2]}, keep), m1);
  EXPECT_TRUE(std::equal(one.begin(), one.begin() + m1, keep.begin()));
  EXPECT_EQ(pre::crop_indices_any(c, {}, keep), 0u);
}

// A two-point model at the origin: a point facing +x and one facing -x.
sdk::ObjectModel two_point_model() {
  sdk::ObjectModel m;
  m.surface.xyz = {0.01f, 0.f, 0.f, -0.01f, 0.f, 0.f};
  m.surface.normal = {1.f, 0.f, 0.f, -1.f, 0.f, 0.f};
  return m;
}

TEST(Occlusion, APointIsHiddenOnlyWhenEveryCameraFacingItLooksThroughAnotherObject) {
  const sdk::ObjectModel m = two_point_model();
  sdk::ObjectModel other;
  other.surface.xyz = {-0.05f, -0.05f, -0.05f, 0.05f, 0.05f, 0.05f};  // a 10 cm cube
  const pre::OccluderBox box = pre::occluder_box(other, 0.0);
  EXPECT_NEAR(box.half[0], 0.05, 1e-6);
  sdk::Pose here, between;
  between.t = {0.5, 0.0, 0.0};  // between the object and a camera at x = 1
  std::vector<std::uint8_t> hidden;
  // Camera at +x behind the cube: the +x point is hidden, the -x point faces away (left to the
  // likelihood's own visibility).
  EXPECT_EQ(pre::hidden_points(m, here, {{1.f, 0.f, 0.f}}, {{box, between}}, hidden), 1u);
  EXPECT_EQ(hidden, (std::vector<std::uint8_t>{1, 0}));
  // A second camera, off to the side, still sees the +x point: not hidden.
  EXPECT_EQ(
      pre::hidden_points(m, here, {{1.f, 0.f, 0.f}, {1.f, 1.f, 0.f}}, {{box, between}}, hidden),
      0u);
  // The cube moved out of the line of sight: nothing hidden; no occluder at all: neither.
  sdk::Pose aside = between;
  aside.t[1] = 0.3;
  EXPECT_EQ(pre::hidden_points(m, here, {{1.f, 0.f, 0.f}}, {{box, aside}}, hidden), 0u);
  EXPECT_EQ(pre::hidden_points(m, here, {{1.f, 0.f, 0.f}}, {}, hidden), 0u);
  // The cube turned by 45 degrees about z is still in the way; the object moved behind the
  // camera's back is not.
  sdk::Pose turned = between;
  turned.q = {0.0, 0.0, std::sin(M_PI / 8), std::cos(M_PI / 8)};
  EXPECT_EQ(pre::hidden_points(m, here, {{1.f, 0.f, 0.f}}, {{box, turned}}, hidden), 1u);
  sdk::Pose beyond;
  beyond.t = {2.0, 0.0, 0.0};
  EXPECT_EQ(pre::hidden_points(m, beyond, {{1.f, 0.f, 0.f}}, {{box, between}}, hidden), 0u);
}

TEST(Crop, ReusedOutputAndIndexBufferGiveTheSameCloudAsAFreshOne) {
  std::mt19937 rng(8);
  sdk::PointCloud reused;
  std::vector<std::uint32_t> keep;
  // Alternating channels and sizes: a reused buffer must not keep stale normals, colours or
  // sensors, nor stale points past the new size.
  for (int round = 0; round < 6; ++round) {
    const sdk::PointCloud c = random_cloud(rng, round % 2 ? 3000 : 12000, 0.5f, -0.25f,
                                           round % 3 == 0, round % 2 == 0, round != 4);
    const float center[3] = {0.f, 0.f, 0.f};
    for (const float* ctr : {center, static_cast<const float*>(nullptr)}) {
      sdk::PointCloud fresh;
      pre::crop_sphere(c, ctr, 0.2f, fresh);
      pre::crop_sphere(c, ctr, 0.2f, reused, keep);
      expect_same_cloud(reused, fresh, "round " + std::to_string(round));
      EXPECT_GT(fresh.size(), 0u);
      EXPECT_LT(fresh.size(), c.size());
      // In place (as normals_grid drops the non-finite points): the same again.
      sdk::PointCloud inplace = c;
      pre::crop_sphere(inplace, ctr, 0.2f, inplace, keep);
      expect_same_cloud(inplace, fresh, "in place, round " + std::to_string(round));
    }
  }
}

TEST(VoxelGrid, AveragesEachVoxelAndKeepsColoursNormalsAndSensor) {
  sdk::PointCloud c;
  push(c, 0.001f, 0.001f, 0.001f, 2);
  push(c, 0.003f, 0.003f, 0.003f, 1);
  push(c, 0.021f, 0.001f, 0.001f, 1);
  c.rgb = {0, 100, 200, 10, 110, 210, 7, 7, 7};
  c.normal = {0, 0, 1, 0, 1, 0, 1, 0, 0};
  sdk::PointCloud out;
  pre::voxel_grid(c, 0.01f, out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_NEAR(out.xyz[0], 0.002f, 1e-6);
  EXPECT_EQ(out.rgb[0], 5);
  EXPECT_EQ(out.rgb[2], 205);
  EXPECT_NEAR(out.normal[1], std::sqrt(0.5f), 1e-6);
  EXPECT_NEAR(out.normal[2], std::sqrt(0.5f), 1e-6);
  EXPECT_EQ(out.sensor, (std::vector<std::uint8_t>{2, 1}));  // first point's sensor
  EXPECT_NEAR(out.xyz[3], 0.021f, 1e-6);
}

TEST(VoxelGrid, OwnHashAndPclGiveOnePointPerOccupiedVoxel) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 0.1f);
  sdk::PointCloud c;
  for (int i = 0; i < 5000; ++i) push(c, u(rng), u(rng), u(rng));
  sdk::PointCloud a, b;
  pre::voxel_grid(c, 0.01f, a);
  pre::voxel_grid_pcl(c, 0.01f, b);
  EXPECT_GT(a.size(), 900u);
  EXPECT_LE(a.size(), 1000u);
  // PCL's grid is anchored at its own origin: counts agree to within a few percent.
  EXPECT_NEAR(double(b.size()), double(a.size()), 0.05 * a.size());
}

TEST(VoxelGrid, DenseGridGivesTheHashedGridsCloudBitForBit) {
  std::mt19937 rng(11);
  pre::VoxelWorkspace ws;  // reused across very different boxes: stale cells must read empty
  int cases = 0;
  for (float extent : {0.02f, 0.3f, 0.5f, 1.5f})
    for (float origin : {-0.7f, 0.0f, 3.0f})
      for (int channels = 0; channels < 8; ++channels)
        for (float leaf : {0.005f, 0.0123f}) {
          const std::size_t n = 200 + static_cast<std::size_t>(rng() % 20000);
          const sdk::PointCloud c =
              random_cloud(rng, n, extent, origin, channels & 1, channels & 2, channels & 4);
          sdk::PointCloud dense, hashed, fresh;
          pre::voxel_grid(c, leaf, dense, ws);
          pre::voxel_grid_hash(c, leaf, hashed);
          pre::voxel_grid(c, leaf, fresh);  // its own workspace
          const std::string what = "extent " + std::to_string(extent) + " origin " +
                                   std::to_string(origin) + " channels " +
                                   std::to_string(channels) + " leaf " + std::to_string(leaf);
          expect_same_cloud(dense, hashed, what);
          expect_same_cloud(fresh, hashed, what);
          EXPECT_GT(dense.size(), 0u);
          ++cases;
        }
  EXPECT_EQ(cases, 192);
}

TEST(VoxelGrid, DenseGridSurvivesTheStampWrappingAndFallsBackToTheHashForSparseBoxes) {
  std::mt19937 rng(3);
  const sdk::PointCloud c = random_cloud(rng, 5000, 0.3f, 0.0f, true, true, true);
  sdk::PointCloud ref, out;
  pre::voxel_grid_hash(c, 0.005f, ref);
  pre::VoxelWorkspace ws;
  pre::voxel_grid(c, 0.005f, out, ws);
  expect_same_cloud(out, ref, "first");
  // Near the end of the stamp range: the grid is cleared and restarted, same result.
  ws.stamp = std::numeric_limits<std::uint32_t>::max() - 100;
  pre::voxel_grid(c, 0.005f, out, ws);
  expect_same_cloud(out, ref, "wrapped");
  EXPECT_LT(ws.stamp, 1000000u);
  pre::voxel_grid(c, 0.005f, out, ws);
  expect_same_cloud(out, ref, "after the wrap");
  // Two far-apart points: 400^3 cells of 5 mm, far too sparse for a dense grid (the workspace
  // stays small), the hashed result.
  sdk::PointCloud sparse;
  push(sparse, 0.f, 0.f, 0.f);
  push(sparse, 2.f, 2.f, 2.f);
  const std::size_t before = ws.cells.size();
  pre::voxel_grid(sparse, 0.005f, out, ws);
  EXPECT_EQ(ws.cells.size(), before);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_FLOAT_EQ(out.xyz[3], 2.f);
  // More than 2^21 cells along one axis (the hashed key wraps there): still the hashed result.
  sdk::PointCloud line;
  for (int i = 0; i < 4; ++i) push(line, static_cast<float>(i) * 1.5f, 0.f, 0.f);
  push(line, 0.0001f, 0.f, 0.f);
  pre::voxel_grid_hash(line, 1e-6f, ref);
  pre::voxel_grid(line, 1e-6f, out, ws);
  expect_same_cloud(out, ref, "long line");
}

// A plane z = 0 seen from above (sensor 0) for x < 0 and from below (sensor 1) for x >= 0.
sdk::PointCloud two_sided_plane() {
  sdk::PointCloud c;
  c.viewpoints = {{0.f, 0.f, 1.f}, {0.f, 0.f, -1.f}};
  std::mt19937 rng(2);
  std::normal_distribution<float> noise(0.f, 0.0003f);
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 60; ++j) {
      const float x = -0.15f + i * 0.005f, y = -0.15f + j * 0.005f;
      push(c, x, y, noise(rng), x < 0 ? 0 : 1);
    }
  return c;
}

void expect_normals_towards_sensor(const sdk::PointCloud& c) {
  ASSERT_TRUE(c.has_normals());
  ASSERT_GT(c.size(), 3000u);
  for (std::size_t i = 0; i < c.size(); ++i) {
    const float want = c.sensor[i] == 0 ? 1.f : -1.f;
    ASSERT_GT(c.normal[3 * i + 2] * want, 0.95f) << "point " << i;
  }
}

TEST(Normals, OwnGridNormalsPointTowardsTheSensorThatSawThePoint) {
  sdk::PointCloud c = two_sided_plane();
  pre::normals_grid(c, pre::NormalOptions{});
  expect_normals_towards_sensor(c);
  sdk::PointCloud k = two_sided_plane();
  pre::NormalOptions o;
  o.k = 10;
  pre::normals_grid(k, o);
  expect_normals_towards_sensor(k);
}

TEST(Normals, PclNormalsPointTowardsTheSensorThatSawThePoint) {
  sdk::PointCloud c = two_sided_plane();
  pre::normals_pcl(c, pre::NormalOptions{});
  expect_normals_towards_sensor(c);
}

TEST(Normals, IsolatedPointsWithoutNeighboursAreDropped) {
  sdk::PointCloud c = two_sided_plane();
  push(c, 5.f, 5.f, 5.f);
  const std::size_t n = c.size();
  pre::normals_grid(c, pre::NormalOptions{});
  EXPECT_EQ(c.size(), n - 1);
}

// ... and for both scans of the candidates (4 lanes, and 8 where the CPU has AVX2).
TEST(Normals, GridNormalsAreTheSameBitsForAnyThreadCountAndBothNeighbourModes) {
  tpsc::test_scene::BoxScene sc;
  sc.width = 256;
  sc.height = 212;
  sc.noise = 0.002;
  const sdk::RgbdFrame f = tpsc::test_scene::render(sc);
  sdk::PointCloud fused, crop, vox;
  pre::fuse(f, fused);
  const float c[3] = {0.f, 0.f, 0.035f};
  pre::crop_sphere(fused, c, 0.2f, crop);
  pre::voxel_grid(crop, 0.004f, vox);
  for (int k : {0, 8}) {
    sdk::PointCloud ref;
    for (int threads : {1, 2, 3, 4}) {
      sdk::PointCloud out = vox;
      pre::NormalOptions o;
      o.k = k;
      o.threads = threads;
      o.avx2 = threads % 2 == 0;
      pre::normals_grid(out, o);
      ASSERT_GT(out.size(), 1000u);
      if (threads == 1)
        ref = out;
      else
        expect_same_cloud(out, ref, "k " + std::to_string(k) + ", " + std::to_string(threads));
    }
  }
}

TEST(Mls, SmoothsAPlaneAndOrientsItsNormals) {
  sdk::PointCloud c = two_sided_plane(), out;
  pre::mls(c, 0.02f, 2, out);
  expect_normals_towards_sensor(out);
  double rms = 0;
  for (std::size_t i = 0; i < out.size(); ++i) rms += out.xyz[3 * i + 2] * out.xyz[3 * i + 2];
  EXPECT_LT(std::sqrt(rms / out.size()), 0.0002);  // noise was 0.3 mm
}

TEST(Preprocessing, EmptyAndAllNaNCloudsDoNotCrash) {
  sdk::PointCloud nan;
  for (int i = 0; i < 10; ++i) push(nan, kNaN, kNaN, kNaN);
  for (const sdk::PointCloud& in : {sdk::PointCloud{}, nan}) {
    sdk::PointCloud out;
    const float center[3] = {0, 0, 0};
    pre::crop_sphere(in, center, 0.25f, out);
    EXPECT_TRUE(out.empty());
    pre::voxel_grid(in, 0.005f, out);
    EXPECT_TRUE(out.empty());
    pre::voxel_grid_pcl(in, 0.005f, out);
    EXPECT_TRUE(out.empty());
    sdk::PointCloud a = in, b = in;
    pre::normals_grid(a, pre::NormalOptions{});
    EXPECT_TRUE(a.empty());
    pre::normals_pcl(b, pre::NormalOptions{});
    EXPECT_TRUE(b.empty());
    pre::mls(in, 0.02f, 2, out);
    EXPECT_TRUE(out.empty());
  }
  sdk::RgbdFrame f;
  sdk::PointCloud out;
  pre::fuse(f, out);
  EXPECT_TRUE(out.empty());
}

TEST(Preprocessing, ChainOnTheTestSceneGivesOrientedNormalsAroundTheObject) {
  tpsc::test_scene::BoxScene sc;
  sc.width = 256;
  sc.height = 212;
  sc.cameras = 3;
  const sdk::RgbdFrame f = tpsc::test_scene::render(sc);
  sdk::PointCloud fused, crop, vox;
  pre::fuse(f, fused);
  EXPECT_GT(fused.size(), 50000u);
  const float c[3] = {0.f, 0.f, 0.035f};
  pre::crop_sphere(fused, c, 0.25f, crop);
  pre::voxel_grid(crop, 0.005f, vox);
  pre::normals_grid(vox, pre::NormalOptions{});
  ASSERT_GT(vox.size(), 1000u);
  // Table points (z ~ 0, away from the box) have normals up (every camera is above the table).
  int table = 0;
  for (std::size_t i = 0; i < vox.size(); ++i) {
    const float* p = &vox.xyz[3 * i];
    if (std::fabs(p[2]) < 1e-3f && std::hypot(p[0], p[1]) > 0.15f) {
      EXPECT_GT(vox.normal[3 * i + 2], 0.9f);
      ++table;
    }
  }
  EXPECT_GT(table, 100);
}

// normals_grid's closed-form smallest eigenvector (Newton on the characteristic polynomial, then
// a cross product) against a brute-force neighbourhood and Eigen's iterative solver, on a real
// (noisy, voxelised) scene: same neighbours, same normal up to 1e-6 in angle, every point kept
// that has enough neighbours.
TEST(Preprocessing, GridNormalsMatchBruteForcePcaWithTheIterativeEigenSolver) {
  tpsc::test_scene::BoxScene sc;
  sc.width = 256;
  sc.height = 212;
  sc.cameras = 3;
  const sdk::RgbdFrame f = tpsc::test_scene::render(sc);
  sdk::PointCloud fused, crop, vox;
  pre::fuse(f, fused);
  const float c[3] = {0.f, 0.f, 0.035f};
  pre::crop_sphere(fused, c, 0.2f, crop);
  pre::voxel_grid(crop, 0.005f, vox);
  sdk::PointCloud out = vox;
  pre::NormalOptions o;
  pre::normals_grid(out, o);
  ASSERT_GT(out.size(), 1000u);
  const float r2 = o.radius * o.radius;
  std::size_t j = 0, checked = 0;
  for (std::size_t i = 0; i < vox.size(); ++i) {
    const float* p = &vox.xyz[3 * i];
    double sum[3] = {0, 0, 0}, sq[6] = {0, 0, 0, 0, 0, 0};
    int count = 0;
    for (std::size_t k = 0; k < vox.size(); ++k) {
      const float dx = vox.xyz[3 * k] - p[0], dy = vox.xyz[3 * k + 1] - p[1],
                  dz = vox.xyz[3 * k + 2] - p[2];
      if (dx * dx + dy * dy + dz * dz > r2) continue;
      sum[0] += dx, sum[1] += dy, sum[2] += dz;
      sq[0] += dx * dx, sq[1] += dx * dy, sq[2] += dx * dz;
      sq[3] += dy * dy, sq[4] += dy * dz, sq[5] += dz * dz;
      ++count;
    }
    if (count < std::max(3, o.min_neighbours)) continue;  // dropped by normals_grid too
    ASSERT_LT(j, out.size());
    ASSERT_EQ(out.xyz[3 * j], p[0]) << "point " << i << " missing from the output";
    const double w = 1.0 / count, m0 = sum[0] * w, m1 = sum[1] * w, m2 = sum[2] * w;
    Eigen::Matrix3d C;
    C << sq[0] * w - m0 * m0, sq[1] * w - m0 * m1, sq[2] * w - m0 * m2, sq[1] * w - m0 * m1,
        sq[3] * w - m1 * m1, sq[4] * w - m1 * m2, sq[2] * w - m0 * m2, sq[4] * w - m1 * m2,
        sq[5] * w - m2 * m2;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);  // iterative QL: the reference
    const Eigen::Vector3d ref = es.eigenvectors().col(0);
    const Eigen::Vector3d got(out.normal[3 * j], out.normal[3 * j + 1], out.normal[3 * j + 2]);
    const double ev = es.eigenvalues()(0), gap = es.eigenvalues()(1) - ev;
    if (gap > 1e-6 * es.eigenvalues()(2)) {  // well-defined normal
      EXPECT_GT(std::fabs(got.dot(ref)), 1.0 - 1e-6) << "point " << i;
      ++checked;
    }
    ++j;
  }
  EXPECT_EQ(j, out.size());
  EXPECT_GT(checked, 1000u);
}

}  // namespace
