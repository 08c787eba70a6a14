// The preprocessing nodes through the real plugin .so (tpsc_preprocess) and the host: which crop
// centre tpsc.crop uses on each frame (estimate > ground truth before the first estimate >
// `center` > everything).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "tpsc/framework/host.h"
#include "tpsc/sdk/component.h"

namespace {

namespace sdk = tpsc::sdk;
namespace fw = tpsc::fw;

const fw::PluginRegistry& registry() {
  static fw::PluginRegistry* reg = [] {
    auto* r = new fw::PluginRegistry;
    r->load_directories(fw::PluginRegistry::default_search_path({}));
    return r;
  }();
  return *reg;
}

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
  if (!registry().find("tpsc.crop")) return nullptr;
  return std::dynamic_pointer_cast<sdk::Node>(
      fw::create_component(registry(), "tpsc.crop", params));
}

TEST(CropPlugin, DeclaresAnOptionalGroundTruthInput) {
  const sdk::ComponentInfo* info = registry().find("tpsc.crop");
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
  for (const char* t : {"tpsc.synthetic", "tpsc.fuse", "tpsc.crop", "tpsc.voxel_grid",
                        "tpsc.normals", "tpsc.particle_filter", "tpsc.evaluation"})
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
