// The synthetic scene: ray casting, noise model, determinism, trajectory, ground truth, the node.
#include <dlfcn.h>
#include <gtest/gtest.h>
#include <omp.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>

#include "tpsc/model/model.h"
#include "tpsc/sdk/sdk.h"
#include "tpsc/synthetic/synthetic.h"

namespace fs = std::filesystem;
using namespace tpsc;
using Eigen::Matrix3d;
using Eigen::Vector3d;

namespace {

const std::vector<std::string> kBuiltins = {"box",      "juice", "milk",   "kinectbox",
                                            "soda_can", "ball",  "woodbox"};

Vector3d ev(const sdk::Vec3& v) { return Vector3d(v[0], v[1], v[2]); }
Matrix3d rot(const sdk::Pose& p) {
  return Eigen::Quaterniond(p.q[3], p.q[0], p.q[1], p.q[2]).normalized().toRotationMatrix();
}
Vector3d apply(const sdk::Pose& p, const Vector3d& x) { return rot(p) * x + ev(p.t); }
Vector3d apply_inv(const sdk::Pose& p, const Vector3d& x) {
  return rot(p).transpose() * (x - ev(p.t));
}

synthetic::RenderOptions noise_off() {
  synthetic::RenderOptions o;
  o.noise.scale = 0;
  o.noise.grazing_deg = 90;
  o.noise.min_range = 0.01;
  o.noise.max_range = 100;
  return o;
}

sdk::Camera camera(const sdk::Vec3& pos, const sdk::Vec3& target) {
  sdk::Camera c;
  c.name = "cam";
  c.world_from_camera = synthetic::look_at(pos, target);
  return c;
}

synthetic::Body body(std::vector<sdk::Primitive> prims, const sdk::Vec3& t = {0, 0, 0}) {
  synthetic::Body b;
  b.name = "b";
  b.primitives = std::move(prims);
  b.appearance.assign(b.primitives.size(), model::Appearance{});
  b.world_from_body.t = t;
  return b;
}

sdk::Primitive infinite_plane(const sdk::Vec3& point, const sdk::Vec3& normal) {
  sdk::Primitive p;
  p.kind = sdk::PrimitiveKind::Plane;
  p.name = "plane";
  p.point = point;
  p.direction = normal;
  return p;
}

Vector3d point(const sdk::PointCloud& c, std::size_t i) {
  return Vector3d(c.xyz[3 * i], c.xyz[3 * i + 1], c.xyz[3 * i + 2]);
}

double distance_to(const sdk::Primitive& pr, const Vector3d& p) {
  const Vector3d d = p - ev(pr.point), n = ev(pr.direction);
  const double h = d.dot(n);
  switch (pr.kind) {
    case sdk::PrimitiveKind::Plane: {
      const double a = d.dot(ev(pr.u)), b = d.dot(ev(pr.v));
      double out;
      if (pr.radius > 0) {
        out = std::max(0.0, std::hypot(a, b) - pr.radius);
      } else {
        out = std::hypot(std::max(0.0, std::fabs(a) - pr.half_u),
                         std::max(0.0, std::fabs(b) - pr.half_v));
      }
      return std::hypot(h, out);
    }
    case sdk::PrimitiveKind::Cylinder: {
      const double radial = (d - h * n).norm() - pr.radius;
      return std::hypot(radial, std::max({0.0, pr.h_min - h, h - pr.h_max}));
    }
    case sdk::PrimitiveKind::Sphere:
      return std::fabs(d.norm() - pr.radius);
    default:
      return 1e9;
  }
}

double stddev_z(const sdk::PointCloud& c) {
  double s = 0, s2 = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    s += c.xyz[3 * i + 2];
    s2 += static_cast<double>(c.xyz[3 * i + 2]) * c.xyz[3 * i + 2];
  }
  const double n = static_cast<double>(c.size());
  return std::sqrt(std::max(0.0, s2 / n - (s / n) * (s / n)));
}

synthetic::SceneOptions scene_options(int cameras = 3, int frames = 150) {
  synthetic::SceneOptions o;
  o.cameras = cameras;
  o.frames = frames;
  return o;
}

}  // namespace

// ---- ray casting
// ---------------------------------------------------------------------------------

TEST(SyntheticRayCast, PlaneFacingTheCameraHitsAtItsAnalyticDepthInEveryPixel) {
  std::vector<sdk::PointCloud> views;
  synthetic::render({body({infinite_plane({0, 0, 0}, {0, 0, 1})})},
                    {camera({0, 0, 1.2}, {0, 0, 0})}, noise_off(), 1, 0, views);
  ASSERT_EQ(views.size(), 1u);
  EXPECT_EQ(views[0].size(), 512u * 424u);
  EXPECT_EQ(views[0].frame_id, "cam");
  ASSERT_EQ(views[0].viewpoints.size(), 1u);
  EXPECT_TRUE(views[0].normal.empty());
  for (std::size_t i = 0; i < views[0].size(); ++i) ASSERT_NEAR(views[0].xyz[3 * i + 2], 1.2, 1e-6);
  // Corner pixel (0, 0) back-projects through the intrinsics.
  EXPECT_NEAR(views[0].xyz[0], (0 - 256.0) / 365.0 * 1.2, 1e-6);
  EXPECT_NEAR(views[0].xyz[1], (0 - 212.0) / 365.0 * 1.2, 1e-6);
}

TEST(SyntheticRayCast, SphereCylinderAndBoxHitAtTheirAnalyticDepth) {
  struct Case {
    const char* what;
    std::vector<sdk::Primitive> prims;
    double front;  // distance of the nearest surface point from the body centre, towards the camera
  };
  const std::vector<Case> cases = {
      {"sphere", {model::sphere_primitive(0.1)}, 0.1},
      {"cylinder", model::cylinder_faces(0.033, 0.122), 0.033},
      {"box", model::box_faces({0.2, 0.1, 0.3}), 0.1},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.what);
    std::vector<sdk::PointCloud> views;
    std::vector<std::vector<std::int32_t>> labels;
    // Camera on +x at 1.0 m from the body centre (0, 0, 0.5), looking along -x.
    synthetic::render({body(c.prims, {0, 0, 0.5})}, {camera({1.0, 0, 0.5}, {0, 0, 0.5})},
                      noise_off(), 1, 0, views, &labels);
    ASSERT_FALSE(views[0].empty());
    // The principal pixel (256, 212) is the point with x = y = 0.
    double best = 1e9, z = 0;
    for (std::size_t i = 0; i < views[0].size(); ++i) {
      const Vector3d p = point(views[0], i);
      const double r = std::hypot(p.x(), p.y());
      if (r < best) best = r, z = p.z();
    }
    EXPECT_LT(best, 1e-9);
    EXPECT_NEAR(z, 1.0 - c.front, 1e-6);
    // And every point lies on the surface.
    const sdk::Pose cam = synthetic::look_at({1.0, 0, 0.5}, {0, 0, 0.5});
    for (std::size_t i = 0; i < views[0].size(); ++i) {
      const Vector3d w = apply(cam, point(views[0], i)) - Vector3d(0, 0, 0.5);
      double d = 1e9;
      for (const auto& pr : c.prims) d = std::min(d, distance_to(pr, w));
      ASSERT_LT(d, 2e-6);
    }
  }
}

TEST(SyntheticRayCast, NearerBodyOccludesFartherOneAndLabelsTellThemApart) {
  std::vector<sdk::PointCloud> views;
  std::vector<std::vector<std::int32_t>> labels;
  synthetic::render({body({infinite_plane({0, 0, 0}, {0, 0, 1})}),
                     body(model::box_faces({0.2, 0.2, 0.2}), {0, 0, 0.1})},
                    {camera({0, 0, 1.2}, {0, 0, 0})}, noise_off(), 1, 0, views, &labels);
  int box = 0;
  for (std::size_t i = 0; i < views[0].size(); ++i) {
    const double z = views[0].xyz[3 * i + 2];
    if (labels[0][i] == 1) {
      ++box;
      ASSERT_NEAR(z, 1.0, 1e-6);  // box top at z = 0.2
    } else {
      ASSERT_NEAR(z, 1.2, 1e-6);
    }
  }
  // Box top 0.2 m at 1.0 m: about (0.2 * 365)^2 pixels.
  EXPECT_NEAR(box, 73.0 * 73.0, 300.0);
}

// ---- noise model -----------------------------------------------------------------------------

TEST(SyntheticNoise, AxialSigmaGrowsWithDistanceAndMatchesTheModel) {
  synthetic::RenderOptions o = noise_off();
  o.noise.scale = 1;
  o.noise.lateral_px = 0;
  o.noise.dropout = 0;
  o.noise.quantization = 0;
  double prev = 0;
  for (double D : {0.8, 1.5, 2.5, 3.5}) {
    std::vector<sdk::PointCloud> views;
    synthetic::render({body({infinite_plane({D, 0, 0}, {-1, 0, 0})})},
                      {camera({0, 0, 0}, {1, 0, 0})}, o, 3, 0, views);
    const double s = stddev_z(views[0]);
    const double expect = synthetic::NoiseModel::axial_sigma(D);
    EXPECT_NEAR(s, expect, 0.03 * expect) << "D = " << D;
    EXPECT_GT(s, prev);
    prev = s;
  }
  EXPECT_NEAR(synthetic::NoiseModel::axial_sigma(0.5), 0.0015, 1e-12);
  EXPECT_NEAR(synthetic::NoiseModel::axial_sigma(1.5), 0.003, 1e-12);
}

TEST(SyntheticNoise, DepthIsQuantisedToMillimetres) {
  synthetic::RenderOptions o;
  o.noise.dropout = 0;
  std::vector<sdk::PointCloud> views;
  synthetic::render({body({infinite_plane({0, 0, 0}, {0, 0, 1})})},
                    {camera({0.1, 0.2, 1.3}, {0, 0, 0})}, o, 3, 0, views);
  ASSERT_GT(views[0].size(), 1000u);
  for (std::size_t i = 0; i < views[0].size(); ++i) {
    const double mm = views[0].xyz[3 * i + 2] * 1000.0;
    ASSERT_NEAR(mm, std::round(mm), 1e-3);
  }
}

TEST(SyntheticNoise, RandomDropoutRemovesAboutOnePercent) {
  synthetic::RenderOptions o;
  o.noise.dropout = 0.01;
  std::vector<sdk::PointCloud> views;
  synthetic::render({body({infinite_plane({0, 0, 0}, {0, 0, 1})})},
                    {camera({0, 0, 1.2}, {0, 0, 0})}, o, 5, 0, views);
  const double missing = 1.0 - static_cast<double>(views[0].size()) / (512.0 * 424.0);
  EXPECT_NEAR(missing, 0.01, 0.001);
}

TEST(SyntheticNoise, LateralJitterSpreadsDepthOnASlantedPlane) {
  // On a plane slanted 45 deg, a sub-pixel jitter changes the depth: noise appears even with the
  // axial term off.
  synthetic::RenderOptions o = noise_off();
  o.noise.scale = 1;
  o.noise.axial = 0;
  o.noise.dropout = 0;
  o.noise.quantization = 0;
  o.noise.lateral_px = 0.5;
  const double a = 45.0 * M_PI / 180;
  std::vector<sdk::PointCloud> noisy, clean;
  const std::vector<synthetic::Body> b = {
      body({infinite_plane({2, 0, 0}, {-std::cos(a), 0, std::sin(a)})})};
  synthetic::render(b, {camera({0, 0, 0}, {1, 0, 0})}, o, 1, 0, noisy);
  synthetic::render(b, {camera({0, 0, 0}, {1, 0, 0})}, noise_off(), 1, 0, clean);
  ASSERT_EQ(noisy[0].size(), clean[0].size());
  double s2 = 0;
  for (std::size_t i = 0; i < clean[0].size(); ++i) {
    const double d = noisy[0].xyz[3 * i + 2] - clean[0].xyz[3 * i + 2];
    s2 += d * d;
  }
  EXPECT_GT(std::sqrt(s2 / clean[0].size()), 1e-3);
}

TEST(SyntheticNoise, GrazingAnglesBeyondTheThresholdReturnNothing) {
  // A floor seen from a low camera: incidence grows towards the horizon.
  const std::vector<synthetic::Body> b = {body({infinite_plane({0, 0, 0}, {0, 0, 1})})};
  const sdk::Camera cam = camera({0, 0, 0.5}, {2.0, 0, 0});
  const Vector3d n_cam = rot(cam.world_from_camera).transpose() * Vector3d::UnitZ();
  synthetic::RenderOptions o = noise_off();
  o.noise.grazing_deg = 75;
  std::vector<sdk::PointCloud> cut, all;
  synthetic::render(b, {cam}, o, 1, 0, cut);
  synthetic::render(b, {cam}, noise_off(), 1, 0, all);
  ASSERT_GT(all[0].size(), cut[0].size() + 1000);
  double max_inc = 0;
  for (std::size_t i = 0; i < cut[0].size(); ++i) {
    const Vector3d p = point(cut[0], i);
    max_inc = std::max(max_inc, std::acos(-p.normalized().dot(n_cam)) * 180 / M_PI);
  }
  EXPECT_LE(max_inc, 75.0 + 1e-6);
  int beyond = 0;
  for (std::size_t i = 0; i < all[0].size(); ++i) {
    const Vector3d p = point(all[0], i);
    if (std::acos(-p.normalized().dot(n_cam)) * 180 / M_PI > 75.0) ++beyond;
  }
  EXPECT_EQ(static_cast<std::size_t>(beyond), all[0].size() - cut[0].size());
}

// ---- determinism ------------------------------------------------------------------------------

TEST(SyntheticDeterminism, SameSeedGivesIdenticalCloudsWhateverTheThreadCount) {
  const synthetic::Scene scene(model::load_model("juice"), scene_options());
  const synthetic::RenderOptions o;
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const sdk::RgbdFrame a = scene.render_frame(20, o, 7);
  omp_set_num_threads(std::max(2, threads));
  const sdk::RgbdFrame b = scene.render_frame(20, o, 7);
  omp_set_num_threads(threads);
  // The renderer's own team size (RenderOptions::threads, the node's `threads`) likewise.
  synthetic::RenderOptions three = o;
  three.threads = 3;
  const sdk::RgbdFrame c = scene.render_frame(20, three, 7);
  ASSERT_EQ(a.views.size(), 3u);
  for (std::size_t v = 0; v < 3; ++v) {
    EXPECT_EQ(a.views[v].xyz, b.views[v].xyz);
    EXPECT_EQ(a.views[v].rgb, b.views[v].rgb);
    EXPECT_EQ(a.views[v].xyz, c.views[v].xyz);
    EXPECT_EQ(a.views[v].rgb, c.views[v].rgb);
  }
}

TEST(SyntheticDeterminism, DifferentSeedGivesDifferentNoiseAndNoiseOffIgnoresTheSeed) {
  const synthetic::Scene scene(model::load_model("juice"), scene_options(1));
  const synthetic::RenderOptions o;
  const sdk::RgbdFrame a = scene.render_frame(20, o, 7);
  const sdk::RgbdFrame b = scene.render_frame(20, o, 8);
  EXPECT_NE(a.views[0].xyz, b.views[0].xyz);
  // Noise off: the seed does not matter.
  const sdk::RgbdFrame c = scene.render_frame(20, noise_off(), 7);
  const sdk::RgbdFrame d = scene.render_frame(20, noise_off(), 8);
  EXPECT_EQ(c.views[0].xyz, d.views[0].xyz);
}

// ---- trajectory -----------------------------------------------------------------------------

TEST(SyntheticTrajectory, SegmentTwoSlidesWithTheBottomFaceOnTheTable) {
  for (const auto& name : kBuiltins) {
    SCOPED_TRACE(name);
    const model::Model m = model::load_model(name);
    const synthetic::Trajectory tr(m, 0.75, 150);
    EXPECT_EQ(tr.split(), 75);
    const int bottom = model::find_primitive(m.object, "bottom");
    for (int f = tr.split(); f < 150; ++f) {
      const sdk::Pose p = tr.pose(f);
      ASSERT_EQ(tr.segment(f), 2);
      ASSERT_NEAR(p.t[2], tr.rest_height(), 1e-12);
      // Roll and pitch zero: the object's z axis stays vertical.
      const Vector3d z = rot(p) * Vector3d::UnitZ();
      ASSERT_NEAR(z.z(), 1.0, 1e-12);
      // Lowest point on the table top.
      const Matrix3d R = rot(p);
      const double Rr[9] = {R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1),
                            R(1, 2), R(2, 0), R(2, 1), R(2, 2)};
      ASSERT_NEAR(p.t[2] - model::support(m.object.primitives, Rr, {0, 0, -1}), 0.75, 1e-12);
      if (bottom >= 0) {
        const sdk::Primitive b = model::transform(m.object.primitives[bottom], p);
        ASSERT_NEAR(b.point[2], 0.75, 1e-12);
        ASSERT_NEAR(b.direction[2], -1.0, 1e-12);
      }
    }
    // It really slides: x, y and yaw change.
    const sdk::Pose a = tr.pose(tr.split()), b = tr.pose(tr.split() + 37);
    EXPECT_GT(std::hypot(a.t[0] - b.t[0], a.t[1] - b.t[1]), 0.05);
    EXPECT_GT(Eigen::AngleAxisd(rot(a).transpose() * rot(b)).angle(), 0.2);
  }
}

TEST(SyntheticTrajectory, SegmentOneMovesIn6DofAboveTheTableAndEndsResting) {
  for (const auto& name : kBuiltins) {
    SCOPED_TRACE(name);
    const model::Model m = model::load_model(name);
    const synthetic::Trajectory tr(m, 0.75, 150);
    double max_tilt = 0;
    for (int f = 0; f < tr.split(); ++f) {
      const sdk::Pose p = tr.pose(f);
      const Matrix3d R = rot(p);
      const double Rr[9] = {R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1),
                            R(1, 2), R(2, 0), R(2, 1), R(2, 2)};
      const double lowest = p.t[2] - model::support(m.object.primitives, Rr, {0, 0, -1});
      ASSERT_GE(lowest, 0.75 - 1e-12) << "frame " << f << " goes through the table";
      max_tilt = std::max(max_tilt, std::acos(std::min(1.0, (R * Vector3d::UnitZ()).z())));
    }
    EXPECT_GT(max_tilt, 0.3);
    EXPECT_GT(tr.pose(0).t[2], tr.rest_height() + 0.25);
    const sdk::Pose end = tr.pose(tr.split() - 1), start2 = tr.pose(tr.split());
    EXPECT_NEAR(end.t[2], tr.rest_height(), 1e-12);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(end.t[k], start2.t[k], 1e-12);
    EXPECT_LT(Eigen::AngleAxisd(rot(end).transpose() * rot(start2)).angle(), 1e-9);
  }
}

TEST(SyntheticTrajectory, MotionIsSmoothFrameToFrame) {
  const synthetic::Trajectory tr(model::load_model("juice"), 0.75, 150);
  for (int f = 1; f < 150; ++f) {
    const sdk::Pose a = tr.pose(f - 1), b = tr.pose(f);
    ASSERT_LT((ev(a.t) - ev(b.t)).norm(), 0.015) << f;
    ASSERT_LT(Eigen::AngleAxisd(rot(a).transpose() * rot(b)).angle(), 0.05) << f;
  }
}

// ---- scene and ground truth -----------------------------------------------------------------

TEST(SyntheticScene, ObjectPointsLieOnTheModelSurfaceMovedByTheGroundTruth) {
  for (const char* name : {"juice", "soda_can", "ball"}) {
    SCOPED_TRACE(name);
    const synthetic::Scene scene(model::load_model(name), scene_options());
    for (int f : {0, 40, 74, 110, 149}) {
      std::vector<std::vector<std::int32_t>> labels;
      const sdk::RgbdFrame fr = scene.render_frame(f, noise_off(), 1, &labels);
      const sdk::Pose gt = scene.object_pose(f);
      std::size_t n = 0;
      for (std::size_t c = 0; c < fr.views.size(); ++c) {
        const sdk::Pose& cam = fr.cameras[c].world_from_camera;
        for (std::size_t i = 0; i < fr.views[c].size(); ++i) {
          if (labels[c][i] != 0) continue;
          const Vector3d o = apply_inv(gt, apply(cam, point(fr.views[c], i)));
          double d = 1e9;
          for (const auto& pr : scene.object().object.primitives)
            d = std::min(d, distance_to(pr, o));
          ASSERT_LT(d, 2e-5) << "frame " << f << " camera " << c;
          ++n;
        }
      }
      EXPECT_GT(n, 300u) << "frame " << f;
    }
  }
}

TEST(SyntheticScene, EveryCameraSeesTheObjectThroughoutTheSequence) {
  for (const auto& name : kBuiltins) {
    SCOPED_TRACE(name);
    const synthetic::Scene scene(model::load_model(name), scene_options());
    synthetic::RenderOptions o;
    o.stride = 2;
    for (int f = 0; f < 150; f += 15) {
      std::vector<std::vector<std::int32_t>> labels;
      scene.render_frame(f, o, 1, &labels);
      for (std::size_t c = 0; c < labels.size(); ++c) {
        const auto n = std::count(labels[c].begin(), labels[c].end(), 0);
        ASSERT_GT(n, 40) << "frame " << f << " camera " << c;
      }
    }
  }
}

TEST(SyntheticScene, ColoursComeFromTheModelFaces) {
  // Noise and shading off: every object point has a colour of the model's surface sample palette.
  const model::Model m = model::load_model("juice");
  std::set<std::array<int, 3>> palette;
  for (std::size_t i = 0; i < m.object.surface.size(); ++i)
    palette.insert({m.object.surface.rgb[3 * i], m.object.surface.rgb[3 * i + 1],
                    m.object.surface.rgb[3 * i + 2]});
  const synthetic::Scene scene(m, scene_options());
  synthetic::RenderOptions o = noise_off();
  o.shading = 0;
  std::vector<std::vector<std::int32_t>> labels;
  const sdk::RgbdFrame fr = scene.render_frame(100, o, 1, &labels);
  std::set<std::array<int, 3>> seen;
  for (std::size_t c = 0; c < fr.views.size(); ++c)
    for (std::size_t i = 0; i < fr.views[c].size(); ++i)
      if (labels[c][i] == 0) {
        const std::array<int, 3> col = {fr.views[c].rgb[3 * i], fr.views[c].rgb[3 * i + 1],
                                        fr.views[c].rgb[3 * i + 2]};
        ASSERT_TRUE(palette.count(col)) << col[0] << " " << col[1] << " " << col[2];
        seen.insert(col);
      }
  EXPECT_GE(seen.size(), 3u);
}

TEST(SyntheticScene, OccluderHidesPartOfTheObjectFromCameraZeroMidSequence) {
  synthetic::SceneOptions with = scene_options();
  with.occluder = true;
  const synthetic::Scene a(model::load_model("juice"), scene_options());
  const synthetic::Scene b(model::load_model("juice"), with);
  int hidden_frames = 0;
  for (int f = 60; f <= 90; f += 2) {
    std::vector<std::vector<std::int32_t>> la, lb;
    a.render_frame(f, noise_off(), 1, &la);
    b.render_frame(f, noise_off(), 1, &lb);
    const auto na = std::count(la[0].begin(), la[0].end(), 0);
    const auto nb = std::count(lb[0].begin(), lb[0].end(), 0);
    EXPECT_LE(nb, na);
    if (nb < 0.8 * na) ++hidden_frames;
    // Cameras 1 and 2 are not affected.
    EXPECT_EQ(std::count(la[1].begin(), la[1].end(), 0), std::count(lb[1].begin(), lb[1].end(), 0));
  }
  EXPECT_GE(hidden_frames, 2);
  // Outside 40%-60% of the sequence there is no occluder.
  EXPECT_EQ(b.bodies(10).size(), a.bodies(10).size());
  EXPECT_EQ(b.bodies(75).size(), a.bodies(75).size() + 1);
}

TEST(SyntheticScene, DistractorsStandOnTheTableAndAreRendered) {
  synthetic::SceneOptions o = scene_options();
  o.distractors = true;
  const synthetic::Scene s(model::load_model("juice"), o);
  const auto bodies = s.bodies(0);
  std::vector<int> ids;
  for (std::size_t i = 0; i < bodies.size(); ++i)
    if (bodies[i].name.rfind("distractor", 0) == 0) ids.push_back(static_cast<int>(i));
  ASSERT_EQ(ids.size(), 2u);
  std::vector<std::vector<std::int32_t>> labels;
  s.render_frame(0, noise_off(), 1, &labels);
  for (int id : ids) {
    long n = 0;
    for (const auto& l : labels) n += std::count(l.begin(), l.end(), id);
    EXPECT_GT(n, 100) << bodies[id].name;
  }
}

TEST(SyntheticScene, CamerasAreKinectV2LikeAndLookAtTheTable) {
  const synthetic::Scene s(model::load_model("juice"), scene_options());
  ASSERT_EQ(s.cameras().size(), 3u);
  for (const auto& c : s.cameras()) {
    EXPECT_EQ(c.intrinsics.width, 512);
    EXPECT_EQ(c.intrinsics.height, 424);
    EXPECT_NEAR(c.intrinsics.fx, 365, 1e-9);
    // The optical axis points at the table centre region.
    const Vector3d z = rot(c.world_from_camera) * Vector3d::UnitZ();
    const Vector3d to = Vector3d(0, 0, 0.85) - ev(c.world_from_camera.t);
    EXPECT_GT(z.dot(to.normalized()), 0.999);
    EXPECT_GT(c.world_from_camera.t[2], 0.75);
  }
  EXPECT_THROW(synthetic::Scene(model::load_model("juice"), scene_options(4)),
               std::invalid_argument);
}

TEST(SyntheticWriter, WritesPcdFramesTumGroundTruthAndCameras) {
  const fs::path d = fs::temp_directory_path() / ("tpsc_syn_writer_" + std::to_string(::getpid()));
  fs::create_directories(d);
  const synthetic::Scene s(model::load_model("box"), scene_options(2));
  synthetic::RenderOptions o;
  o.stride = 4;
  const sdk::RgbdFrame f = s.render_frame(3, o, 1);
  synthetic::write_frame_pcd(d.string(), f);
  for (int c = 0; c < 2; ++c) {
    std::ifstream in(d / ("cloud_0003_cam" + std::to_string(c) + ".pcd"));
    ASSERT_TRUE(in.good());
    std::string line, points;
    while (std::getline(in, line))
      if (line.rfind("POINTS", 0) == 0) {
        points = line;
        break;
      }
    EXPECT_EQ(points, "POINTS " + std::to_string(f.views[c].size()));
  }
  synthetic::write_cameras_yaml((d / "cameras.yaml").string(), s.cameras());
  std::ifstream cy(d / "cameras.yaml");
  std::string all((std::istreambuf_iterator<char>(cy)), std::istreambuf_iterator<char>());
  EXPECT_NE(all.find("name: cam1"), std::string::npos);
  EXPECT_NE(all.find("fx: 365"), std::string::npos);
  std::istringstream tum(synthetic::tum_line(0.5, s.object_pose(15)));
  std::vector<double> v;
  double x;
  while (tum >> x) v.push_back(x);
  ASSERT_EQ(v.size(), 8u);
  EXPECT_DOUBLE_EQ(v[0], 0.5);
  EXPECT_NEAR(v[7], s.object_pose(15).q[3], 1e-9);
  fs::remove_all(d);
}

// ---- the plugin node, loaded as the host loads it ----------------------------------------------

namespace {
const sdk::ComponentInfo* synthetic_info(void*& handle) {
  const char* env = std::getenv("TPSC_PLUGIN_PATH");
  const std::string dir = env ? env : TPSC_TEST_PLUGIN_DIR;
  handle = dlopen((dir + "/tpsc_synthetic.so").c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) return nullptr;
  using Fn = const sdk::PluginDescriptor* (*)();
  auto fn = reinterpret_cast<Fn>(dlsym(handle, TPSC_PLUGIN_ENTRY_SYMBOL));
  if (!fn || fn()->error) return nullptr;
  for (const auto& c : fn()->registry->components())
    if (c.type == "tpsc.source.synthetic") return &c;
  return nullptr;
}
sdk::Params defaults(const sdk::ComponentInfo& info) {
  sdk::Params p;
  for (const auto& s : info.params)
    if (s.default_value) p.set(s.key, *s.default_value);
  return p;
}
}  // namespace

TEST(SyntheticNode, EmitsFramesGroundTruthAndOneModelThenIsExhausted) {
  void* h = nullptr;
  const sdk::ComponentInfo* info = synthetic_info(h);
  if (!h) GTEST_SKIP() << "plugin not built: " << dlerror();
  ASSERT_NE(info, nullptr);
  EXPECT_EQ(info->kind, sdk::ComponentKind::Source);
  auto comp = info->factory();
  auto* node = dynamic_cast<sdk::Node*>(comp.get());
  ASSERT_NE(node, nullptr);
  const fs::path out = fs::temp_directory_path() / ("tpsc_syn_node_" + std::to_string(::getpid()));
  sdk::Config cfg;
  cfg.name = "source";
  cfg.seed = 3;
  cfg.out_dir = out.string();
  cfg.params = defaults(*info);
  cfg.params.set("frames", std::int64_t{3});
  cfg.params.set("cameras", std::int64_t{2});
  cfg.params.set("stride", std::int64_t{2});
  cfg.params.set("object", std::string("soda_can"));
  cfg.params.set("write", true);
  node->configure(cfg);
  const void* model = nullptr;
  for (int f = 0; f < 4; ++f) {
    sdk::FrameIO io;
    io.index = f;
    const bool more = node->process(io);
    if (f == 3) {
      EXPECT_FALSE(more);
      break;
    }
    ASSERT_TRUE(more);
    auto& o = io.outputs();
    ASSERT_EQ(o.at("frame").type, "RgbdFrame");
    auto fr = std::static_pointer_cast<const sdk::RgbdFrame>(o.at("frame").data);
    ASSERT_EQ(fr->views.size(), 2u);
    EXPECT_EQ(fr->views[1].frame_id, "cam1");
    EXPECT_FALSE(fr->views[0].has_normals());
    EXPECT_TRUE(fr->views[0].has_colors());
    EXPECT_NEAR(fr->stamp, f / 30.0, 1e-12);
    auto gt = std::static_pointer_cast<const sdk::GroundTruth>(o.at("groundtruth").data);
    EXPECT_TRUE(gt->valid);
    EXPECT_EQ(gt->object, "soda_can");
    EXPECT_EQ(gt->index, f);
    if (!model) model = o.at("model").data.get();
    EXPECT_EQ(o.at("model").data.get(), model);
  }
  sdk::Report report;
  node->finish(report);
  bool has_ms = false;
  for (const auto& e : report.entries()) has_ms |= e.first == "render_ms_mean";
  EXPECT_TRUE(has_ms);
  EXPECT_TRUE(fs::exists(out / "source" / "cloud_0002_cam1.pcd"));
  EXPECT_TRUE(fs::exists(out / "source" / "cameras.yaml"));
  std::ifstream gt(out / "source" / "groundtruth.txt");
  int lines = 0;
  std::string line;
  while (std::getline(gt, line)) lines += !line.empty() && line[0] != '#';
  EXPECT_EQ(lines, 3);
  fs::remove_all(out);
  // write without --out is a configuration error.
  sdk::Config bad = cfg;
  bad.out_dir.clear();
  auto comp2 = info->factory();
  EXPECT_THROW(comp2->configure(bad), std::invalid_argument);
}

// `speed`: the same path in 1/speed of the frames. The node's ground truth at speed 3, frame i,
// is speed 1's at frame 3i, and the source ends with the path (150 frames: path frames 0..147).
// Its stamps are index / rate_hz, also on the FrameIO (the stamp every later node sees).
TEST(SyntheticNode, SpeedThreeShowsSpeedOnesFrameThreeIAndEndsWithThePath) {
  void* h = nullptr;
  const sdk::ComponentInfo* info = synthetic_info(h);
  if (!h) GTEST_SKIP() << "plugin not built: " << dlerror();
  auto run = [&](double speed, std::vector<sdk::Pose>& poses) {
    auto comp = info->factory();
    auto* node = dynamic_cast<sdk::Node*>(comp.get());
    sdk::Config cfg;
    cfg.name = "source";
    cfg.params = defaults(*info);
    cfg.params.set("cameras", std::int64_t{1});
    cfg.params.set("stride", std::int64_t{16});
    cfg.params.set("rate_hz", 10.0);
    cfg.params.set("speed", speed);
    node->configure(cfg);
    for (int f = 0;; ++f) {
      sdk::FrameIO io;
      io.index = f;
      if (!node->process(io)) break;
      EXPECT_DOUBLE_EQ(io.stamp, f / 10.0) << f;
      auto gt =
          std::static_pointer_cast<const sdk::GroundTruth>(io.outputs().at("groundtruth").data);
      EXPECT_DOUBLE_EQ(gt->stamp, f / 10.0) << f;
      poses.push_back(gt->world_from_object);
    }
  };
  std::vector<sdk::Pose> slow, fast;
  run(1.0, slow);
  run(3.0, fast);
  ASSERT_EQ(slow.size(), 150u);
  ASSERT_EQ(fast.size(), 50u);
  for (std::size_t i = 0; i < fast.size(); ++i) {
    EXPECT_EQ(fast[i].t, slow[3 * i].t) << i;
    EXPECT_EQ(fast[i].q, slow[3 * i].q) << i;
  }
}

// `loop`: the path forward, back and forward again (never a jump, never exhausted), with the
// pipeline frame's own index and stamp: frame 149 + k shows path frame 149 - k, frame 298 path
// frame 0 again.
TEST(SyntheticNode, LoopRunsThePathBackAndForthWithStampsCountingOn) {
  void* h = nullptr;
  const sdk::ComponentInfo* info = synthetic_info(h);
  if (!h) GTEST_SKIP() << "plugin not built: " << dlerror();
  auto poses = [&](bool loop, int frames) {
    auto comp = info->factory();
    auto* node = dynamic_cast<sdk::Node*>(comp.get());
    sdk::Config cfg;
    cfg.name = "source";
    cfg.params = defaults(*info);
    cfg.params.set("cameras", std::int64_t{1});
    cfg.params.set("stride", std::int64_t{16});
    cfg.params.set("loop", loop);
    node->configure(cfg);
    std::vector<sdk::Pose> out;
    for (int f = 0; f < frames; ++f) {
      sdk::FrameIO io;
      io.index = f;
      if (!node->process(io)) break;
      EXPECT_DOUBLE_EQ(io.stamp, f / 30.0) << f;
      auto fr = std::static_pointer_cast<const sdk::RgbdFrame>(io.outputs().at("frame").data);
      EXPECT_EQ(fr->index, f);
      EXPECT_DOUBLE_EQ(fr->views.at(0).stamp, f / 30.0) << f;
      auto gt =
          std::static_pointer_cast<const sdk::GroundTruth>(io.outputs().at("groundtruth").data);
      EXPECT_EQ(gt->index, f);
      out.push_back(gt->world_from_object);
    }
    return out;
  };
  const std::vector<sdk::Pose> once = poses(false, 400);
  const std::vector<sdk::Pose> looped = poses(true, 400);
  ASSERT_EQ(once.size(), 150u);
  ASSERT_EQ(looped.size(), 400u);
  for (int f = 0; f < 400; ++f) {
    const int r = f % 298;
    const int path = r < 150 ? r : 298 - r;
    EXPECT_EQ(looped[f].t, once[path].t) << f;
    EXPECT_EQ(looped[f].q, once[path].q) << f;
  }
}

// A fractional speed lies on the same path: frame i is the trajectory at path frame speed * i,
// and speed 1 is the integer trajectory itself (the frames of before).
TEST(SyntheticScene, FractionalSpeedSamplesTheSamePath) {
  const model::Model m = model::load_model("juice");
  synthetic::SceneOptions o = scene_options(1);
  o.speed = 2.5;
  const synthetic::Scene fast(m, o), slow(m, scene_options(1));
  EXPECT_EQ(fast.frame_count(), 60);  // path frames 0, 2.5, ..., 147.5
  EXPECT_EQ(slow.frame_count(), 150);
  for (int i = 0; i < fast.frame_count(); ++i) {
    const sdk::Pose p = fast.object_pose(i), q = fast.trajectory().pose(2.5 * i);
    EXPECT_EQ(p.t, q.t) << i;
    EXPECT_EQ(p.q, q.q) << i;
  }
  for (int f : {0, 1, 74, 75, 149}) EXPECT_EQ(slow.object_pose(f).t, slow.trajectory().pose(f).t);
  // Between two frames of speed 1 the pose lies between them (the path is continuous).
  const sdk::Pose a = slow.object_pose(2), b = slow.object_pose(3), mid = fast.object_pose(1);
  for (int k = 0; k < 3; ++k)
    EXPECT_LE(std::abs(mid.t[k] - 0.5 * (a.t[k] + b.t[k])), 0.5 * std::abs(a.t[k] - b.t[k]) + 1e-4);
}

// ---- several tracked objects ------------------------------------------------------------------

namespace {

std::vector<synthetic::SceneObject> three_objects() {
  std::vector<model::Model> models;
  for (const char* name : {"box", "soda_can", "juice"}) models.push_back(model::load_model(name));
  const auto offsets = synthetic::side_by_side(models, scene_options().table_size);
  std::vector<synthetic::SceneObject> objects;
  for (std::size_t k = 0; k < models.size(); ++k) objects.push_back({models[k], offsets[k]});
  return objects;
}

}  // namespace

TEST(SyntheticSceneObjects, EachObjectMovesOnThePaperPathShiftedByItsOffset) {
  const auto objects = three_objects();
  const synthetic::Scene multi(objects, scene_options());
  ASSERT_EQ(multi.object_count(), 3u);
  for (std::size_t k = 0; k < objects.size(); ++k) {
    const synthetic::Scene alone(objects[k].model, scene_options());
    for (int f : {0, 37, 74, 75, 120, 149}) {
      const sdk::Pose a = alone.object_pose(f), m = multi.object_pose(f, k);
      EXPECT_DOUBLE_EQ(m.t[0], a.t[0] + objects[k].offset[0]) << k << " frame " << f;
      EXPECT_DOUBLE_EQ(m.t[1], a.t[1] + objects[k].offset[1]) << k << " frame " << f;
      EXPECT_EQ(m.t[2], a.t[2]);
      EXPECT_EQ(m.q, a.q);
    }
  }
}

TEST(SyntheticSceneObjects, SideBySideObjectsNeverComeWithinTheirReachesAndStayOnTheTable) {
  const auto objects = three_objects();
  const synthetic::Scene scene(objects, scene_options());
  for (int f = 0; f < 150; ++f)
    for (std::size_t k = 0; k + 1 < objects.size(); ++k) {
      const sdk::Pose a = scene.object_pose(f, k), b = scene.object_pose(f, k + 1);
      const double d = (ev(a.t) - ev(b.t)).norm();
      EXPECT_GT(d, synthetic::object_reach(objects[k].model) +
                       synthetic::object_reach(objects[k + 1].model))
          << "objects " << k << ", " << k + 1 << " frame " << f;
    }
  // The row is centred: its ends are as far from the table's centre line.
  EXPECT_NEAR(objects.front().offset[0], -objects.back().offset[0], 1e-12);
  EXPECT_LT(objects.back().offset[0] + 0.08 + synthetic::object_reach(objects.back().model),
            0.5 * scene.options().table_size[0]);
}

TEST(SyntheticSceneObjects, EveryObjectIsRenderedWithItsOwnLabelOnItsOwnSurface) {
  const synthetic::Scene scene(three_objects(), scene_options());
  for (int f : {0, 74, 149}) {
    std::vector<std::vector<std::int32_t>> labels;
    const sdk::RgbdFrame fr = scene.render_frame(f, noise_off(), 1, &labels);
    std::size_t seen[3] = {0, 0, 0};
    for (std::size_t c = 0; c < fr.views.size(); ++c) {
      const sdk::Pose& cam = fr.cameras[c].world_from_camera;
      for (std::size_t i = 0; i < fr.views[c].size(); ++i) {
        const int k = labels[c][i];
        if (k < 0 || k > 2) continue;
        const Vector3d o = apply_inv(scene.object_pose(f, k), apply(cam, point(fr.views[c], i)));
        double d = 1e9;
        for (const auto& pr : scene.object(k).object.primitives)
          d = std::min(d, distance_to(pr, o));
        ASSERT_LT(d, 2e-5) << "object " << k << " frame " << f << " camera " << c;
        ++seen[k];
      }
    }
    for (int k = 0; k < 3; ++k) EXPECT_GT(seen[k], 300u) << "object " << k << " frame " << f;
  }
}

TEST(SyntheticSceneObjects, OneObjectAtNoOffsetRendersTheSameBitsAsTheSingleObjectScene) {
  const model::Model juice = model::load_model("juice");
  const synthetic::Scene single(juice, scene_options());
  const synthetic::Scene listed(std::vector<synthetic::SceneObject>{{juice, {0.0, 0.0}}},
                                scene_options());
  synthetic::RenderOptions o;
  o.stride = 2;
  for (int f : {0, 90}) {
    const sdk::RgbdFrame a = single.render_frame(f, o, 3), b = listed.render_frame(f, o, 3);
    ASSERT_EQ(a.views.size(), b.views.size());
    for (std::size_t c = 0; c < a.views.size(); ++c) {
      EXPECT_EQ(a.views[c].xyz, b.views[c].xyz);
      EXPECT_EQ(a.views[c].rgb, b.views[c].rgb);
    }
  }
}

TEST(SyntheticSceneObjects, AnEmptyObjectListIsRefused) {
  EXPECT_THROW(synthetic::Scene(std::vector<synthetic::SceneObject>{}, scene_options()),
               std::invalid_argument);
}

TEST(SyntheticSceneObjects, TooManyForOneRowGoInRowsWhosePathsStayOnTheTableAndApart) {
  std::vector<model::Model> models;
  for (const char* name : {"box", "soda_can", "juice", "milk", "ball"})
    models.push_back(model::load_model(name));
  const synthetic::SceneOptions so = scene_options();
  const auto offsets = synthetic::side_by_side(models, so.table_size);
  EXPECT_NE(offsets.front()[1], offsets.back()[1]) << "one row of five leaves the 1.4 m table";
  std::vector<synthetic::SceneObject> objects;
  for (std::size_t k = 0; k < models.size(); ++k) objects.push_back({models[k], offsets[k]});
  const synthetic::Scene scene(objects, so);
  for (int f = 0; f < 150; ++f)
    for (std::size_t a = 0; a < objects.size(); ++a) {
      const sdk::Pose pa = scene.object_pose(f, a);
      const double ra = synthetic::object_reach(models[a]);
      for (int k = 0; k < 2; ++k)
        EXPECT_LE(std::fabs(pa.t[k]) + ra, 0.5 * so.table_size[k]) << a << " frame " << f;
      for (std::size_t b = a + 1; b < objects.size(); ++b)
        EXPECT_GT((ev(pa.t) - ev(scene.object_pose(f, b).t)).norm(),
                  ra + synthetic::object_reach(models[b]))
            << a << ", " << b << " frame " << f;
    }
}
