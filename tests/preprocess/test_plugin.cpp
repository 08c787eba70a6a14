// The preprocessing nodes through the real plugin .so (tpsc_preprocess) and the host: which crop
// centre tpsc.preprocessor.crop uses on each frame (estimate > ground truth before the first
// estimate > `center` > everything).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "tpsc/framework/host.h"
#include "tpsc/sdk/component.h"
#include "tpsc/sdk/region.h"
#include "tpsc/testing/plugins.h"

namespace {

namespace sdk = tpsc::sdk;
namespace fw = tpsc::fw;

using tpsc::test_plugins::registry;

// Three clusters of 10 points each (within 1 cm of their centre) at x = 0, 1 and 2 m.
std::shared_ptr<const sdk::PointCloud> three_clusters() {
  auto c = std::make_shared<sdk::PointCloud>();
  for (int cl = 0; cl < 3; ++cl)
    for (int i = 0; i < 10; ++i) {
      c->xyz.push_back(static_cast<float>(cl) + 0.001f * static_cast<float>(i));
      c->xyz.push_back(0.0f);
      c->xyz.push_back(0.5f);
    }
  return c;
}

std::shared_ptr<const sdk::GroundTruth> truth_at(double x, bool valid = true) {
  auto g = std::make_shared<sdk::GroundTruth>();
  g->valid = valid;
  g->world_from_object.t = {x, 0.0, 0.5};
  return g;
}

std::shared_ptr<const sdk::Estimate> estimate_at(double x, sdk::TrackState state) {
  auto e = std::make_shared<sdk::Estimate>();
  e->world_from_object.t = {x, 0.0, 0.5};
  e->state = state;
  return e;
}

// One frame through the node; returns the output cloud.
sdk::PointCloud crop_frame(sdk::Node& node, int frame, std::shared_ptr<const sdk::Estimate> est,
                           std::shared_ptr<const sdk::GroundTruth> gt) {
  sdk::FrameIO io;
  io.index = frame;
  io.inputs()["cloud"] = {"PointCloud", three_clusters()};
  if (est) io.inputs()["estimate"] = {"Estimate", est};
  if (gt) io.inputs()["groundtruth"] = {"GroundTruth", gt};
  node.process(io);
  auto out = std::static_pointer_cast<const sdk::PointCloud>(io.outputs().at("cloud").data);
  return *out;
}

// The cluster (0, 1, 2) all output points belong to, -1 for none, 3 for several.
int cluster_of(const sdk::PointCloud& c) {
  int which = -1;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const int k = static_cast<int>(std::lround(c.xyz[3 * i]));
    if (which == -1)
      which = k;
    else if (which != k)
      return 3;
  }
  return which;
}

std::shared_ptr<sdk::Node> make_crop(const std::string& params) {
  if (!registry().find("tpsc.preprocessor.crop")) return nullptr;
  return std::dynamic_pointer_cast<sdk::Node>(
      fw::create_component(registry(), "tpsc.preprocessor.crop", params));
}

TEST(CropPlugin, DeclaresAnOptionalGroundTruthInput) {
  const sdk::ComponentInfo* info = registry().find("tpsc.preprocessor.crop");
  if (!info) GTEST_SKIP() << "tpsc_preprocess plugin not built";
  bool found = false;
  for (const auto& p : info->inputs)
    if (p.name == "groundtruth") {
      found = true;
      EXPECT_EQ(p.type, "GroundTruth");
      EXPECT_TRUE(p.optional);
    }
  EXPECT_TRUE(found);
}

TEST(CropPlugin, FrameZeroWithoutEstimateCropsAroundTheGroundTruth) {
  auto crop = make_crop("{radius: 0.1}");
  if (!crop) GTEST_SKIP() << "tpsc_preprocess plugin not built";
  const sdk::PointCloud out = crop_frame(*crop, 0, nullptr, truth_at(1.0));
  EXPECT_EQ(out.size(), 10u);
  EXPECT_EQ(cluster_of(out), 1);
}

TEST(CropPlugin, GroundTruthBeatsTheCenterParameterBeforeTheFirstEstimate) {
  auto crop = make_crop("{radius: 0.1, center: [2.0, 0.0, 0.5]}");
  if (!crop) GTEST_SKIP() << "tpsc_preprocess plugin not built";
  EXPECT_EQ(cluster_of(crop_frame(*crop, 0, nullptr, truth_at(1.0))), 1);
  // An invalid ground truth is ignored: the `center` parameter.
  auto crop2 = make_crop("{radius: 0.1, center: [2.0, 0.0, 0.5]}");
  EXPECT_EQ(cluster_of(crop_frame(*crop2, 0, nullptr, truth_at(1.0, false))), 2);
  // Neither: everything passes.
  auto crop3 = make_crop("{radius: 0.1}");
  EXPECT_EQ(crop_frame(*crop3, 0, nullptr, truth_at(1.0, false)).size(), 30u);
  EXPECT_EQ(crop_frame(*crop3, 1, nullptr, nullptr).size(), 30u);
}

TEST(CropPlugin, TheEstimateWinsOverTheGroundTruth) {
  auto crop = make_crop("{radius: 0.1}");
  if (!crop) GTEST_SKIP() << "tpsc_preprocess plugin not built";
  EXPECT_EQ(cluster_of(crop_frame(*crop, 0, nullptr, truth_at(1.0))), 1);
  EXPECT_EQ(
      cluster_of(crop_frame(*crop, 1, estimate_at(2.0, sdk::TrackState::Tracking), truth_at(1.0))),
      2);
  EXPECT_EQ(
      cluster_of(crop_frame(*crop, 2, estimate_at(0.0, sdk::TrackState::Degraded), truth_at(1.0))),
      0);
}

TEST(CropPlugin, AfterALostEstimateItDoesNotFallBackToTheGroundTruth) {
  auto crop = make_crop("{radius: 0.1}");
  if (!crop) GTEST_SKIP() << "tpsc_preprocess plugin not built";
  EXPECT_EQ(cluster_of(crop_frame(*crop, 0, nullptr, truth_at(1.0))), 1);
  EXPECT_EQ(
      cluster_of(crop_frame(*crop, 1, estimate_at(2.0, sdk::TrackState::Tracking), truth_at(1.0))),
      2);
  // Lost: everything (no `center`), not the ground truth's cluster.
  EXPECT_EQ(crop_frame(*crop, 2, estimate_at(2.0, sdk::TrackState::Lost), truth_at(1.0)).size(),
            30u);
  // A frame without an estimate after the first one: still not the ground truth.
  EXPECT_EQ(crop_frame(*crop, 3, nullptr, truth_at(1.0)).size(), 30u);
  // With `center`, a lost track crops there.
  auto crop2 = make_crop("{radius: 0.1, center: [0.0, 0.0, 0.5]}");
  EXPECT_EQ(
      cluster_of(crop_frame(*crop2, 0, estimate_at(2.0, sdk::TrackState::Lost), truth_at(1.0))), 0);
}

// A sphere that holds every point passes the input cloud on as it is (no copy); one that drops
// points gives a cloud of its own with the kept points in order.
TEST(CropPlugin, PassesTheInputOnWhenNothingIsDropped) {
  auto crop = make_crop("{radius: 1.5}");
  if (!crop) GTEST_SKIP() << "tpsc_preprocess plugin not built";
  const auto in = three_clusters();
  auto run = [&](double x) {
    sdk::FrameIO io;
    io.inputs()["cloud"] = {"PointCloud", in};
    io.inputs()["estimate"] = {"Estimate", estimate_at(x, sdk::TrackState::Tracking)};
    crop->process(io);
    return std::static_pointer_cast<const sdk::PointCloud>(io.outputs().at("cloud").data);
  };
  EXPECT_EQ(run(1.0).get(), in.get());  // all three clusters within 1.5 m of x = 1
  const auto out = run(2.0);            // clusters 1 and 2
  EXPECT_NE(out.get(), in.get());
  ASSERT_EQ(out->size(), 20u);
  EXPECT_EQ(out->xyz, std::vector<float>(in->xyz.begin() + 30, in->xyz.end()));
  EXPECT_EQ(run(1.0).get(), in.get());
}

TEST(CropPlugin, ShippedPipelineCropsFrameZeroAroundTheGroundTruth) {
  // pipelines/only3d.yaml, frame 0 only: no estimate yet, so the crop keeps a small part of the
  // fused frame only if the ground truth reaches it (without it, it passes everything on).
  for (const char* t : {"tpsc.source.synthetic", "tpsc.preprocessor.fuse", "tpsc.preprocessor.crop",
                        "tpsc.preprocessor.voxel_grid", "tpsc.preprocessor.normals",
                        "tpsc.filter.particle", "tpsc.sink.evaluation"})
    if (!registry().find(t)) GTEST_SKIP() << t << " not built";
  fw::RunOptions o;
  o.frames = 1;
  o.progress = false;
  o.quiet = true;
  auto p =
      fw::Pipeline::load(std::string(TPSC_SOURCE_DIR) + "/pipelines/only3d.yaml", registry(), o);
  const auto m = nlohmann::json::parse(p.run().metrics_json);
  const double in = m.at("nodes").at("crop").at("points_in_mean").get<double>();
  const double out = m.at("nodes").at("crop").at("points_out_mean").get<double>();
  EXPECT_GT(in, 10000.0);
  EXPECT_LT(out, 0.2 * in) << "frame 0 was not cropped: " << in << " in, " << out << " out";
}

}  // namespace

// ---- regions from the model (the model's bounding sphere, margins, the estimate's motion) ----

namespace {

// A 0.06 x 0.10 x 0.20 m carton whose object origin is at the centre of its bottom face: surface
// points every 5 mm on its six faces.
std::shared_ptr<const sdk::ObjectModel> bottom_origin_carton() {
  auto m = std::make_shared<sdk::ObjectModel>();
  const double hx = 0.03, hy = 0.05, h = 0.2, step = 0.005;
  auto add = [&](double x, double y, double z) {
    for (double v : {x, y, z}) m->surface.xyz.push_back(static_cast<float>(v));
  };
  for (double a = -hx; a <= hx + 1e-9; a += step)
    for (double b = -hy; b <= hy + 1e-9; b += step) add(a, b, 0), add(a, b, h);
  for (double a = -hx; a <= hx + 1e-9; a += step)
    for (double z = 0; z <= h + 1e-9; z += step) add(a, -hy, z), add(a, hy, z);
  for (double b = -hy; b <= hy + 1e-9; b += step)
    for (double z = 0; z <= h + 1e-9; z += step) add(-hx, b, z), add(hx, b, z);
  return m;
}

// The model's points placed at `t` (no rotation), then 200 background points 0.4-0.6 m away.
std::shared_ptr<const sdk::PointCloud> scene_with(const sdk::ObjectModel& m, const sdk::Vec3& t) {
  auto c = std::make_shared<sdk::PointCloud>();
  for (std::size_t i = 0; i < m.surface.size(); ++i)
    for (int k = 0; k < 3; ++k)
      c->xyz.push_back(static_cast<float>(m.surface.xyz[3 * i + k] + t[k]));
  for (int i = 0; i < 200; ++i) {
    const double a = 0.0314 * i, r = 0.4 + 0.001 * i;
    c->xyz.push_back(static_cast<float>(t[0] + r * std::cos(a)));
    c->xyz.push_back(static_cast<float>(t[1] + r * std::sin(a)));
    c->xyz.push_back(static_cast<float>(t[2]));
  }
  return c;
}

std::size_t crop_count(sdk::Node& node, double stamp, std::shared_ptr<const sdk::PointCloud> in,
                       std::shared_ptr<const sdk::ObjectModel> model,
                       std::shared_ptr<const sdk::Estimate> est,
                       std::shared_ptr<const sdk::GroundTruth> gt = nullptr) {
  sdk::FrameIO io;
  io.stamp = stamp;
  io.inputs()["cloud"] = {"PointCloud", in};
  if (model) io.inputs()["model"] = {"ObjectModel", model};
  if (est) io.inputs()["estimate"] = {"Estimate", est};
  if (gt) io.inputs()["groundtruth"] = {"GroundTruth", gt};
  node.process(io);
  return std::static_pointer_cast<const sdk::PointCloud>(io.outputs().at("cloud").data)->size();
}

std::shared_ptr<sdk::Estimate> estimate_pose(const sdk::Vec3& t, double stamp) {
  auto e = std::make_shared<sdk::Estimate>();
  e->world_from_object.t = t;
  e->stamp = stamp;
  return e;
}

}  // namespace

TEST(Region, BoundingSphereOfPointsAndPrimitivesHoldsThemAll) {
  const auto carton = bottom_origin_carton();
  const sdk::Sphere s = sdk::bounding_sphere(*carton);
  EXPECT_NEAR(s.centre[2], 0.1, 1e-6);  // the carton's middle, not its origin
  EXPECT_NEAR(s.radius, std::sqrt(0.03 * 0.03 + 0.05 * 0.05 + 0.1 * 0.1), 1e-6);
  // Primitives only: a bounded plane and a cylinder segment along x; unbounded ones are ignored.
  sdk::ObjectModel m;
  sdk::Primitive plane;
  plane.point = {0, 0, 0};
  plane.half_u = 0.1;
  plane.half_v = 0.05;
  sdk::Primitive cyl;
  cyl.kind = sdk::PrimitiveKind::Cylinder;
  cyl.point = {0.5, 0, 0};
  cyl.direction = {1, 0, 0};
  cyl.radius = 0.02;
  cyl.h_min = 0;
  cyl.h_max = 0.1;
  sdk::Primitive infinite;  // an unbounded plane far away: no extent
  infinite.point = {10, 10, 10};
  m.primitives = {plane, cyl, infinite};
  const sdk::Sphere p = sdk::bounding_sphere(m);
  EXPECT_NEAR(p.centre[0], 0.25, 1e-9);  // box x [-0.1, 0.6]
  EXPECT_NEAR(p.centre[1], 0.0, 1e-9);
  EXPECT_NEAR(p.radius, std::sqrt(0.35 * 0.35 + 0.05 * 0.05), 1e-9);  // the plane's far corners
  // Nothing bounded: the box half extent about the origin.
  sdk::ObjectModel empty;
  empty.half_extent = {0.1, 0.2, 0.2};
  EXPECT_NEAR(sdk::bounding_sphere(empty).radius, 0.3, 1e-12);
}

TEST(Region, PredictedRegionMovesWithTheEstimatesMotionOverTheStampInterval) {
  const sdk::Sphere model{{0.0, 0.0, 0.1}, 0.12};
  sdk::Estimate e;
  e.world_from_object.t = {1, 2, 3};
  e.stamp = 5.0;
  sdk::Sphere r = sdk::predicted_region(model, e, 5.1, 0.01);  // no motion yet: placed
  EXPECT_NEAR(r.centre[2], 3.1, 1e-12);
  EXPECT_NEAR(r.radius, 0.13, 1e-12);
  e.velocity = {0.5, 0, 0};                // 0.05 m over dt = 0.1 s
  e.angular_velocity = {M_PI * 10, 0, 0};  // half a turn about x over 0.1 s: the offset flips
  e.search_radius = 0.02;
  r = sdk::predicted_region(model, e, 5.1, 0.01);
  EXPECT_NEAR(r.centre[0], 1.05, 1e-12);
  EXPECT_NEAR(r.centre[2], 2.9, 1e-9);
  EXPECT_NEAR(r.radius, 0.15, 1e-12);
  // dt <= 0 (the same or an older stamp) or a non-finite motion: no motion.
  EXPECT_NEAR(sdk::predicted_region(model, e, 4.0, 0.01).centre[0], 1.0, 1e-12);
  e.velocity = {NAN, 0, 0};
  EXPECT_NEAR(sdk::predicted_region(model, e, 5.1, 0.01).centre[0], 1.0, 1e-12);
}

TEST(CropPlugin, AModelWhoseOriginIsAtItsBottomKeepsAllItsPoints) {
  auto crop = make_crop("{margin: 0.01}");
  if (!crop) GTEST_SKIP() << "tpsc_preprocess plugin not built";
  const auto carton = bottom_origin_carton();
  const sdk::Vec3 at{1.0, 0.0, 0.5};
  const auto in = scene_with(*carton, at);
  const std::size_t object = carton->surface.size();
  EXPECT_EQ(crop_count(*crop, 0.1, in, carton, estimate_pose(at, 0.0)), object);
  // The old absolute sphere around the origin (an explicit radius wins) cuts its top off.
  auto absolute = make_crop("{radius: 0.15}");
  EXPECT_LT(crop_count(*absolute, 0.1, in, carton, estimate_pose(at, 0.0)), object * 9 / 10);
  // Frame 0 around the ground truth: the same sphere (+ start margin).
  auto first = make_crop("{margin: 0.01, start_margin: 0.02}");
  auto gt = std::make_shared<sdk::GroundTruth>();
  gt->valid = true;
  gt->world_from_object.t = at;
  EXPECT_EQ(crop_count(*first, 0.0, in, carton, nullptr, gt), object);
}

TEST(CropPlugin, MarginSearchRadiusAndVelocityWidenAndMoveTheRegion) {
  const auto carton = bottom_origin_carton();
  const double r = sdk::bounding_sphere(*carton).radius;
  // One probe point 3 cm outside the model's sphere (along x from its centre at z + 0.1).
  auto probe = std::make_shared<sdk::PointCloud>();
  for (float v : {static_cast<float>(r + 0.03), 0.0f, 0.1f}) probe->xyz.push_back(v);
  auto crop = make_crop("{margin: 0.01}");
  if (!crop) GTEST_SKIP() << "tpsc_preprocess plugin not built";
  const sdk::Vec3 origin{0, 0, 0};
  EXPECT_EQ(crop_count(*crop, 1.0, probe, carton, estimate_pose(origin, 1.0)), 0u);
  auto wide = make_crop("{margin: 0.04}");
  EXPECT_EQ(crop_count(*wide, 1.0, probe, carton, estimate_pose(origin, 1.0)), 1u);
  auto searching = estimate_pose(origin, 1.0);
  searching->search_radius = 0.025;
  EXPECT_EQ(crop_count(*crop, 1.0, probe, carton, searching), 1u);
  // Moving at 0.3 m/s towards the probe, 0.1 s later: the sphere has moved 3 cm onto it.
  auto moving = estimate_pose(origin, 1.0);
  moving->velocity = {0.3, 0, 0};
  EXPECT_EQ(crop_count(*crop, 1.1, probe, carton, moving), 1u);
  EXPECT_EQ(crop_count(*crop, 1.0, probe, carton, moving), 0u);  // dt = 0: not moved
}

// ---- tpsc.preprocessor.crop_objects: the union of several objects' regions ---------------------

namespace {

std::shared_ptr<sdk::Node> make_crop_objects(const std::string& params) {
  if (!registry().find("tpsc.preprocessor.crop_objects")) return nullptr;
  return std::dynamic_pointer_cast<sdk::Node>(
      fw::create_component(registry(), "tpsc.preprocessor.crop_objects", params));
}

// Which of the three clusters the output holds, as a bit mask (cluster k: bit k).
int clusters_in(const sdk::PointCloud& c) {
  int mask = 0;
  for (std::size_t i = 0; i < c.size(); ++i) mask |= 1 << std::lround(c.xyz[3 * i]);
  return mask;
}

// One frame through crop_objects with per-object inputs: `ports` maps a port name to a packet.
sdk::PointCloud crop_objects_frame(sdk::Node& node,
                                   const std::map<std::string, sdk::FrameIO::Packet>& ports) {
  sdk::FrameIO io;
  io.inputs()["cloud"] = {"PointCloud", three_clusters()};
  for (const auto& [name, packet] : ports) io.inputs()[name] = packet;
  node.process(io);
  return *std::static_pointer_cast<const sdk::PointCloud>(io.outputs().at("cloud").data);
}

}  // namespace

TEST(CropObjectsPlugin, KeepsTheUnionOfEveryFedObjectsRegionInCloudOrder) {
  auto crop = make_crop_objects("{radius: 0.1}");
  if (!crop) GTEST_SKIP() << "tpsc_preprocess plugin not built";
  // Object 0 by its estimate at x = 0, object 2 by its ground truth at x = 2; object 1 unfed.
  const sdk::PointCloud out = crop_objects_frame(
      *crop, {{"estimate", {"Estimate", estimate_at(0.0, sdk::TrackState::Tracking)}},
              {"groundtruth2", {"GroundTruth", truth_at(2.0)}}});
  EXPECT_EQ(clusters_in(out), 0b101);
  ASSERT_EQ(out.size(), 20u);
  for (std::size_t i = 1; i < out.size(); ++i) EXPECT_LT(out.xyz[3 * (i - 1)], out.xyz[3 * i]);
}

TEST(CropObjectsPlugin, OneFedObjectCropsExactlyAsCropDoes) {
  auto objects = make_crop_objects("{radius: 0.1}");
  auto single = make_crop("{radius: 0.1}");
  if (!objects || !single) GTEST_SKIP() << "tpsc_preprocess plugin not built";
  const auto est = estimate_at(1.0, sdk::TrackState::Tracking);
  const sdk::PointCloud a = crop_objects_frame(*objects, {{"estimate3", {"Estimate", est}}});
  const sdk::PointCloud b = crop_frame(*single, 1, est, nullptr);
  EXPECT_EQ(clusters_in(a), 0b010);
  EXPECT_EQ(a.xyz, b.xyz);
}

TEST(CropObjectsPlugin, AnObjectWhoseRegionIsUnknownKeepsEverything) {
  auto crop = make_crop_objects("{radius: 0.1}");
  if (!crop) GTEST_SKIP() << "tpsc_preprocess plugin not built";
  // Object 1 is lost and has no ground truth nor centre: it may be anywhere.
  const sdk::PointCloud out = crop_objects_frame(
      *crop, {{"estimate", {"Estimate", estimate_at(0.0, sdk::TrackState::Tracking)}},
              {"estimate1", {"Estimate", estimate_at(1.0, sdk::TrackState::Lost)}}});
  EXPECT_EQ(clusters_in(out), 0b111);
}

// ---- tpsc.preprocessor.visible_models: mutual occlusion ----------------------------------------

namespace {

// A 10 cm cube sampled on its six faces (centres and a few points each), outward normals.
std::shared_ptr<const sdk::ObjectModel> cube_model() {
  auto m = std::make_shared<sdk::ObjectModel>();
  m->name = "cube";
  for (int axis = 0; axis < 3; ++axis)
    for (int sgn = -1; sgn <= 1; sgn += 2)
      for (float a : {-0.03f, 0.f, 0.03f})
        for (float b : {-0.03f, 0.f, 0.03f}) {
          float p[3], n[3] = {0, 0, 0};
          p[axis] = 0.05f * static_cast<float>(sgn);
          p[(axis + 1) % 3] = a;
          p[(axis + 2) % 3] = b;
          n[axis] = static_cast<float>(sgn);
          m->surface.xyz.insert(m->surface.xyz.end(), p, p + 3);
          m->surface.normal.insert(m->surface.normal.end(), n, n + 3);
        }
  return m;
}

std::shared_ptr<const sdk::Estimate> at(double x, double y) {
  auto e = std::make_shared<sdk::Estimate>();
  e->world_from_object.t = {x, y, 0.0};
  return e;
}

// Two cubes: object 0 at the origin, object 1 at (0.5, y); one camera at x = 1.
std::map<std::string, std::shared_ptr<const sdk::ObjectModel>> visible_frame(
    sdk::Node& node, const std::shared_ptr<const sdk::ObjectModel>& m, double y) {
  auto cloud = std::make_shared<sdk::PointCloud>();
  cloud->viewpoints = {{1.f, 0.f, 0.f}};
  sdk::FrameIO io;
  io.inputs()["cloud"] = {"PointCloud", cloud};
  io.inputs()["model"] = {"ObjectModel", m};
  io.inputs()["model1"] = {"ObjectModel", m};
  io.inputs()["estimate"] = {"Estimate", at(0.0, 0.0)};
  io.inputs()["estimate1"] = {"Estimate", at(0.5, y)};
  node.process(io);
  std::map<std::string, std::shared_ptr<const sdk::ObjectModel>> out;
  for (const auto& [port, packet] : io.outputs())
    out[port] = std::static_pointer_cast<const sdk::ObjectModel>(packet.data);
  return out;
}

}  // namespace

TEST(VisibleModelsPlugin, DropsWhatTheOtherObjectHidesAndKeepsTheModelWhenNothingIs) {
  if (!registry().find("tpsc.preprocessor.visible_models")) GTEST_SKIP() << "not built";
  auto node = std::dynamic_pointer_cast<sdk::Node>(
      fw::create_component(registry(), "tpsc.preprocessor.visible_models", "{margin: 0}"));
  const auto cube = cube_model();
  // Object 1 stands between object 0 and the camera: object 0's +x face (9 points) is hidden;
  // object 1 itself is seen, its model passes unchanged (the same pointer).
  auto out = visible_frame(*node, cube, 0.0);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out["model"]->surface.size(), cube->surface.size() - 9);
  for (std::size_t i = 0; i < out["model"]->surface.size(); ++i)
    EXPECT_NE(out["model"]->surface.normal[3 * i], 1.f) << "a +x point survived";
  EXPECT_EQ(out["model1"], cube);
  // The same points hidden again: the same model object (the filter keeps its likelihood's).
  const auto first = out["model"];
  EXPECT_EQ(visible_frame(*node, cube, 0.0)["model"], first);
  // Object 1 out of the way: object 0's whole model again.
  EXPECT_EQ(visible_frame(*node, cube, 0.4)["model"], cube);
}
