// The real-data plugins through the host (the real .so files): tpsc.source.sequence as a node, on_error
// skip/stop, the fitted model file loading in tpsc.source.model, and TPSC and PCL's tracker on a built
// real-object sequence (pipelines/pcd_sequence.yaml and pipelines/pcl_baseline.yaml).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "realdata_common.h"
#include "tpsc/framework/host.h"
#include "tpsc/model/model.h"
#include "tpsc/sdk/region.h"
#include "tpsc/sequence/builder.h"
#include "tpsc/sequence/sequence.h"

namespace fs = std::filesystem;
using namespace tpsc;

namespace {
fw::PluginRegistry& plugins() {
  static fw::PluginRegistry* r = [] {
    auto* reg = new fw::PluginRegistry;
    reg->load_directories(fw::PluginRegistry::default_search_path({}));
    return reg;
  }();
  return *r;
}
std::shared_ptr<sdk::Node> make(const std::string& type, const std::string& params) {
  return std::dynamic_pointer_cast<sdk::Node>(fw::create_component(plugins(), type, params));
}
double at(const nlohmann::json& j, std::initializer_list<const char*> path) {
  const nlohmann::json* c = &j;
  for (const char* k : path) c = &(*c).at(k);
  return c->get<double>();
}
}  // namespace

TEST(RealSequencePlugin, GrabberSequenceRunsThroughTheSourceNode) {
  const std::string dir = realdata::dir() + "/pcl/grabber_sequence";
  if (!fs::exists(dir)) GTEST_SKIP() << "real data not found at " << dir;
  if (!plugins().find("tpsc.source.sequence")) GTEST_SKIP() << "tpsc_sequence plugin not built";
  auto node = make("tpsc.source.sequence", "{path: '" + dir + "', require_color: true, on_error: stop}");
  ASSERT_TRUE(node);
  std::vector<double> stamps;
  for (int i = 0; i < 5; ++i) {
    sdk::FrameIO io;
    io.index = i;
    if (!node->process(io)) break;
    auto f = std::static_pointer_cast<const sdk::RgbdFrame>(io.outputs().at("frame").data);
    ASSERT_EQ(f->views.size(), 1u);
    EXPECT_GT(f->views[0].size(), 100000u);
    EXPECT_EQ(io.outputs().count("groundtruth"), 0u);  // none given
    stamps.push_back(f->stamp);
  }
  ASSERT_EQ(stamps.size(), 3u);
  EXPECT_NEAR(stamps[1] - stamps[0], 0.254, 0.03);
  EXPECT_NEAR(stamps[2] - stamps[1], 0.264, 0.03);
}

TEST(RealSequencePlugin, BadFrameIsSkippedOrStopsTheRunByConfiguration) {
  const std::string src =
      realdata::dir() + "/pcl/grabber_sequence/frame_20121214T142255.814212.pcd";
  if (!fs::exists(src)) GTEST_SKIP() << "real data not found at " << src;
  if (!plugins().find("tpsc.source.sequence")) GTEST_SKIP() << "tpsc_sequence plugin not built";
  realdata::TempDir tmp("plugin_errors");
  fs::copy_file(src, tmp.path / "cloud0000.pcd");
  realdata::copy_prefix(src, tmp.path / "cloud0001.pcd", 1000);  // truncated
  fs::copy_file(src, tmp.path / "cloud0002.pcd");
  {
    auto node = make("tpsc.source.sequence", "{path: '" + tmp.path.string() + "', on_error: skip}");
    int delivered = 0;
    for (int i = 0; i < 5; ++i) {
      sdk::FrameIO io;
      io.index = i;
      if (!node->process(io)) break;
      ++delivered;
    }
    EXPECT_EQ(delivered, 2);
    sdk::Report r;
    node->finish(r);
    bool named = false;
    for (const auto& [k, v] : r.entries())
      if (k == "first_error") named = v.find("cloud0001.pcd: truncated") != std::string::npos;
    EXPECT_TRUE(named);
  }
  {
    auto node = make("tpsc.source.sequence", "{path: '" + tmp.path.string() + "', on_error: stop}");
    sdk::FrameIO io0;
    EXPECT_TRUE(node->process(io0));
    sdk::FrameIO io1;
    try {
      node->process(io1);
      ADD_FAILURE() << "on_error: stop did not stop";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("cloud0001.pcd: truncated"), std::string::npos)
          << e.what();
    }
  }
  // An empty directory fails at configuration, naming it.
  realdata::TempDir empty("plugin_empty");
  try {
    make("tpsc.source.sequence", "{path: '" + empty.path.string() + "'}");
    ADD_FAILURE() << "empty directory accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("empty directory"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(empty.path.string()), std::string::npos) << e.what();
  }
}

// Builds one short real-object sequence for the tracking tests (once; removed at exit).
const fs::path& built_sequence() {
  static const realdata::TempDir dir("tracking_seq");
  static const bool built = [] {
    seq::BuildOptions o;
    o.scene = realdata::dir() + "/mosd/test0.pcd";
    o.label = 20;
    o.out_dir = dir.path.string();
    o.frames_free = 20;
    o.frames_slide = 20;
    seq::BuildResult r;
    std::string err;
    if (!seq::build_sequence(o, r, err)) throw std::runtime_error(err);
    return true;
  }();
  (void)built;
  return dir.path;
}

TEST(RealTracking, FittedModelFileLoadsInTheModelLibrary) {
  if (!fs::exists(realdata::dir() + "/mosd/test0.pcd")) GTEST_SKIP() << "real data not found";
  const fs::path& d = built_sequence();
  const model::Model m = model::load_model_file((d / "model.yaml").string());
  EXPECT_GE(m.object.primitives.size(), 3u);  // two or more fitted faces and the declared bottom
  EXPECT_GT(m.object.surface.size(), 300u);
  EXPECT_TRUE(m.object.surface.has_colors());
  ASSERT_EQ(m.object.environment.size(), 1u);
  EXPECT_EQ(m.object.environment[0].model_primitive, "bottom");
}

// roi_initial: groundtruth reads frame 0 only around its ground-truth pose (no estimate yet),
// exactly the points of the whole frame within roi_radius of it; `whole` reads all of it. The
// intrinsics fitted on that first frame then give later frames their pixel rectangle.
TEST(RealSequencePlugin, FirstFrameIsReadAroundTheGroundTruthWithRoiInitial) {
  if (!fs::exists(realdata::dir() + "/mosd/test0.pcd")) GTEST_SKIP() << "real data not found";
  if (!plugins().find("tpsc.source.sequence")) GTEST_SKIP() << "tpsc_sequence plugin not built";
  const fs::path& d = built_sequence();
  const std::string common = "{cameras: '" + (d / "cameras.yaml").string() + "', groundtruth: '" +
                             (d / "groundtruth.txt").string() + "', roi_radius: 0.15, ";
  auto first_frame = [&](const std::string& initial, sdk::GroundTruth* gt) {
    auto node = make("tpsc.source.sequence", common + "roi_initial: " + initial + "}");
    sdk::FrameIO io;
    io.index = 0;
    EXPECT_TRUE(node->process(io));
    if (gt)
      *gt = *std::static_pointer_cast<const sdk::GroundTruth>(io.outputs().at("groundtruth").data);
    return *std::static_pointer_cast<const sdk::RgbdFrame>(io.outputs().at("frame").data);
  };
  sdk::GroundTruth gt;
  const sdk::RgbdFrame whole = first_frame("whole", &gt);
  const sdk::RgbdFrame part = first_frame("groundtruth", nullptr);
  ASSERT_TRUE(gt.valid);
  ASSERT_EQ(whole.views.size(), 1u);
  ASSERT_EQ(part.views.size(), 1u);
  // The object's centre in the camera frame, computed as the source does.
  const sdk::Pose c =
      seq::compose(seq::inverse(whole.cameras[0].world_from_camera), gt.world_from_object);
  const float cx = static_cast<float>(c.t[0]), cy = static_cast<float>(c.t[1]),
              cz = static_cast<float>(c.t[2]);
  std::vector<float> kept;
  const auto& w = whole.views[0];
  for (std::size_t i = 0; i < w.size(); ++i) {
    const float dx = w.xyz[3 * i] - cx, dy = w.xyz[3 * i + 1] - cy, dz = w.xyz[3 * i + 2] - cz;
    if (dx * dx + dy * dy + dz * dz <= 0.15f * 0.15f)
      kept.insert(kept.end(), &w.xyz[3 * i], &w.xyz[3 * i + 3]);
  }
  ASSERT_GT(kept.size(), 3000u);
  EXPECT_LT(part.views[0].size(), w.size() / 4);
  EXPECT_EQ(part.views[0].xyz, kept);
  // Both fitted the same intrinsics to the whole first frame.
  EXPECT_GT(part.cameras[0].intrinsics.width, 0);
  EXPECT_DOUBLE_EQ(part.cameras[0].intrinsics.fx, whole.cameras[0].intrinsics.fx);
  EXPECT_DOUBLE_EQ(part.cameras[0].intrinsics.cy, whole.cameras[0].intrinsics.cy);
}

// read_ahead reads frame i+1 in the background around a predicted centre with a larger radius;
// every frame still holds exactly the points a direct read gives (trimmed to roi_radius around
// its own estimate), also where the estimate jumps beyond the margin (read again) and after the
// track is lost (read whole).
TEST(RealSequencePlugin, ReadAheadDeliversTheSamePointsAsADirectRead) {
  if (!fs::exists(realdata::dir() + "/mosd/test0.pcd")) GTEST_SKIP() << "real data not found";
  if (!plugins().find("tpsc.source.sequence")) GTEST_SKIP() << "tpsc_sequence plugin not built";
  const fs::path& d = built_sequence();
  const std::string common = "{cameras: '" + (d / "cameras.yaml").string() + "', groundtruth: '" +
                             (d / "groundtruth.txt").string() +
                             "', roi_radius: 0.15, roi_initial: groundtruth, ";
  auto direct = make("tpsc.source.sequence", common + "read_ahead: 0}");
  auto ahead = make("tpsc.source.sequence", common + "read_ahead: 0.01}");
  std::shared_ptr<const sdk::GroundTruth> last_gt;
  int frames = 0;
  for (int i = 0;; ++i) {
    SCOPED_TRACE(testing::Message() << "frame " << i);
    sdk::FrameIO a, b;
    a.index = b.index = i;
    if (last_gt) {
      // The estimate of frame i-1: its ground truth, 5 cm off at frame 12, lost at frame 25.
      auto e = std::make_shared<sdk::Estimate>();
      e->index = i - 1;
      e->world_from_object = last_gt->world_from_object;
      if (i == 12) e->world_from_object.t[0] += 0.05;
      if (i == 25) e->state = sdk::TrackState::Lost;
      for (sdk::FrameIO* io : {&a, &b})
        io->inputs()["estimate"] = sdk::FrameIO::Packet{sdk::PortType<sdk::Estimate>::name, e};
    }
    const bool more = direct->process(a);
    ASSERT_EQ(ahead->process(b), more);
    if (!more) break;
    ++frames;
    const auto& fa = *std::static_pointer_cast<const sdk::RgbdFrame>(a.outputs().at("frame").data);
    const auto& fb = *std::static_pointer_cast<const sdk::RgbdFrame>(b.outputs().at("frame").data);
    ASSERT_EQ(fa.views.size(), 1u);
    ASSERT_EQ(fb.views.size(), 1u);
    EXPECT_GT(fa.views[0].size(), 3000u);
    EXPECT_EQ(fa.views[0].xyz, fb.views[0].xyz);
    EXPECT_EQ(fa.views[0].rgb, fb.views[0].rgb);
    last_gt = std::static_pointer_cast<const sdk::GroundTruth>(a.outputs().at("groundtruth").data);
  }
  EXPECT_EQ(frames, 40);
  sdk::Report r;
  ahead->finish(r);
  double used = -1, missed = -1, read_ms = -1;
  for (const auto& [k, v] : r.entries()) {
    if (k == "read_ahead_used") used = std::stod(v);
    if (k == "read_ahead_ms_mean") read_ms = std::stod(v);
    if (k == "read_ahead_missed") missed = std::stod(v);
  }
  // Read again: 12 (the jump), 13 and 14 (predicted with the jump's step); 25 (lost) is read
  // whole, its read-ahead wasted, and 26 directly (nothing was read ahead while lost).
  EXPECT_EQ(missed, 4);
  EXPECT_EQ(used, 34);
  EXPECT_GT(read_ms, 0.0);  // the background reads' mean wall time is reported
}

// With `model` connected (roi_radius 0) the region is the model's bounding sphere placed by the
// previous estimate and moved on by its velocity to this frame's stamp, radius bounding radius +
// margin + search radius (frame 0: around the ground truth, + start_margin). Every frame holds
// exactly the whole frame's points within that sphere, and with read_ahead the same points.
TEST(RealSequencePlugin, ModelRegionReadsExactlyTheModelSphereAlsoWithReadAhead) {
  if (!fs::exists(realdata::dir() + "/mosd/test0.pcd")) GTEST_SKIP() << "real data not found";
  if (!plugins().find("tpsc.source.sequence")) GTEST_SKIP() << "tpsc_sequence plugin not built";
  const fs::path& d = built_sequence();
  auto model = std::make_shared<const sdk::ObjectModel>(
      model::load_model_file((d / "model.yaml").string()).object);
  const sdk::Sphere ms = sdk::bounding_sphere(*model);
  const std::string common = "{cameras: '" + (d / "cameras.yaml").string() + "', groundtruth: '" +
                             (d / "groundtruth.txt").string() +
                             "', margin: 0.01, start_margin: 0.02, roi_initial: groundtruth, ";
  auto whole =
      make("tpsc.source.sequence", "{cameras: '" + (d / "cameras.yaml").string() + "', groundtruth: '" +
                                (d / "groundtruth.txt").string() + "'}");
  auto direct = make("tpsc.source.sequence", common + "read_ahead: 0}");
  auto ahead = make("tpsc.source.sequence", common + "read_ahead: 0.01}");
  std::shared_ptr<const sdk::GroundTruth> gt1, gt2;  // of frames i-1 and i-2
  double stamp1 = 0, stamp2 = 0;
  int frames = 0;
  for (int i = 0;; ++i) {
    SCOPED_TRACE(testing::Message() << "frame " << i);
    sdk::FrameIO w, a, b;
    w.index = a.index = b.index = i;
    std::shared_ptr<sdk::Estimate> e;
    if (gt1) {
      // The estimate of frame i-1: its ground truth, moving as from i-2 to i-1, searching 5 mm
      // on odd frames, 4 cm off at frame 12.
      e = std::make_shared<sdk::Estimate>();
      e->index = i - 1;
      e->stamp = stamp1;
      e->world_from_object = gt1->world_from_object;
      if (gt2)
        for (int k = 0; k < 3; ++k)
          e->velocity[k] =
              (gt1->world_from_object.t[k] - gt2->world_from_object.t[k]) / (stamp1 - stamp2);
      e->search_radius = i % 2 ? 0.005 : 0.0;
      if (i == 12) e->world_from_object.t[0] += 0.04;
      for (sdk::FrameIO* io : {&a, &b})
        io->inputs()["estimate"] = sdk::FrameIO::Packet{sdk::PortType<sdk::Estimate>::name, e};
    }
    for (sdk::FrameIO* io : {&a, &b})
      io->inputs()["model"] = sdk::FrameIO::Packet{sdk::PortType<sdk::ObjectModel>::name, model};
    const bool more = whole->process(w);
    ASSERT_EQ(direct->process(a), more);
    ASSERT_EQ(ahead->process(b), more);
    if (!more) break;
    ++frames;
    const auto& fw_ = *std::static_pointer_cast<const sdk::RgbdFrame>(w.outputs().at("frame").data);
    const auto& fa = *std::static_pointer_cast<const sdk::RgbdFrame>(a.outputs().at("frame").data);
    const auto& fb = *std::static_pointer_cast<const sdk::RgbdFrame>(b.outputs().at("frame").data);
    auto gt = std::static_pointer_cast<const sdk::GroundTruth>(w.outputs().at("groundtruth").data);
    const sdk::Sphere region = e ? sdk::predicted_region(ms, *e, fw_.stamp, 0.01)
                                 : sdk::placed_region(ms, gt->world_from_object, 0.03);
    // The whole frame's points within the region, tested as the source does (camera frame).
    sdk::Pose at;
    at.t = region.centre;
    const sdk::Pose c = seq::compose(seq::inverse(fw_.cameras[0].world_from_camera), at);
    const float cx = static_cast<float>(c.t[0]), cy = static_cast<float>(c.t[1]),
                cz = static_cast<float>(c.t[2]), r = static_cast<float>(region.radius);
    std::vector<float> kept;
    const auto& v = fw_.views[0];
    for (std::size_t k = 0; k < v.size(); ++k) {
      const float dx = v.xyz[3 * k] - cx, dy = v.xyz[3 * k + 1] - cy, dz = v.xyz[3 * k + 2] - cz;
      if (dx * dx + dy * dy + dz * dz <= r * r)
        kept.insert(kept.end(), &v.xyz[3 * k], &v.xyz[3 * k + 3]);
    }
    ASSERT_GT(kept.size(), 3000u);
    EXPECT_LT(kept.size(), v.xyz.size() / 2);
    EXPECT_EQ(fa.views[0].xyz, kept);
    EXPECT_EQ(fb.views[0].xyz, kept);
    EXPECT_EQ(fa.views[0].rgb, fb.views[0].rgb);
    gt2 = gt1;
    stamp2 = stamp1;
    gt1 = gt;
    stamp1 = fw_.stamp;
  }
  EXPECT_EQ(frames, 40);
  sdk::Report r;
  ahead->finish(r);
  double used = -1;
  for (const auto& [k, val] : r.entries())
    if (k == "read_ahead_used") used = std::stod(val);
  EXPECT_GT(used, 30);  // most frames came from the read-ahead
}

namespace {
// `file` on the sequence `d` (default: built_sequence()), with its ground truth unless
// `groundtruth` is false.
nlohmann::json run_pipeline(const std::string& file, const std::vector<std::string>& extra,
                            const fs::path& out, const fs::path& d = built_sequence(),
                            bool groundtruth = true) {
  fw::RunOptions opt;
  opt.overrides = {"source.cameras=" + (d / "cameras.yaml").string(),
                   "model.file=" + (d / "model.yaml").string()};
  if (groundtruth)
    opt.overrides.push_back("source.groundtruth=" + (d / "groundtruth.txt").string());
  opt.overrides.insert(opt.overrides.end(), extra.begin(), extra.end());
  opt.out_dir = out.string();
  opt.quiet = true;
  opt.progress = false;
  auto p = fw::Pipeline::load(std::string(TPSC_SOURCE_DIR) + "/pipelines/" + file, plugins(), opt);
  const fw::RunResult r = p.run();
  return nlohmann::json::parse(r.metrics_json);
}
bool have(std::initializer_list<const char*> types) {
  for (const char* t : types)
    if (!plugins().find(t)) return false;
  return true;
}
}  // namespace

TEST(RealTracking, TpscTracksAMovedRealBoxWithinMillimetres) {
  if (!fs::exists(realdata::dir() + "/mosd/test0.pcd")) GTEST_SKIP() << "real data not found";
  if (!have({"tpsc.source.sequence", "tpsc.source.model", "tpsc.preprocessor.fuse", "tpsc.preprocessor.crop", "tpsc.preprocessor.voxel_grid",
             "tpsc.preprocessor.normals", "tpsc.primitive_detector.ransac", "tpsc.constraint_solver.psc",
             "tpsc.filter.particle", "tpsc.sink.evaluation"}))
    GTEST_SKIP() << "pipeline plugins not built";
  realdata::TempDir out("tpsc_run");
  const auto j = run_pipeline("pcd_sequence.yaml", {}, out.path);
  const auto& ev = j.at("nodes").at("evaluation");
  std::printf("tpsc: %s\n", ev.dump().c_str());
  EXPECT_EQ(at(ev, {"frames"}), 40);
  // Measured (deterministic): 1.05 / 0.39 / 0.24 mm, 0.14 / 0.33 / 0.19 deg, all tracked; the
  // bounds are about 2x that.
  EXPECT_LT(at(ev, {"rms_mm", "x"}), 2.1);
  EXPECT_LT(at(ev, {"rms_mm", "y"}), 0.8);
  EXPECT_LT(at(ev, {"rms_mm", "z"}), 0.5);
  for (const char* a : {"roll", "pitch", "yaw"}) EXPECT_LT(at(ev, {"rms_deg", a}), 0.7) << a;
  EXPECT_DOUBLE_EQ(at(ev, {"tracked_fraction"}), 1.0);
}

TEST(RealTracking, PclBaselineRunsOnTheSameSequence) {
  if (!fs::exists(realdata::dir() + "/mosd/test0.pcd")) GTEST_SKIP() << "real data not found";
  if (!have({"tpsc.source.sequence", "tpsc.source.model", "tpsc.preprocessor.fuse", "tpsc.preprocessor.crop", "tpsc.preprocessor.voxel_grid",
             "tpsc.preprocessor.normals", "tpsc.primitive_detector.ransac", "tpsc.constraint_solver.psc",
             "tpsc.filter.pcl_tracker", "tpsc.sink.evaluation"}))
    GTEST_SKIP() << "pipeline plugins not built";
  realdata::TempDir out("pcl_run");
  const auto j = run_pipeline("pcl_baseline.yaml",
                              {"filter.particles=100", "filter.max_particles=100"}, out.path);
  const auto& ev = j.at("nodes").at("evaluation");
  std::printf("pcl: %s\n", ev.dump().c_str());
  EXPECT_EQ(at(ev, {"frames"}), 40);
  // PCL's tracker is not deterministic (its own OpenMP draws). Measured over 4 runs: 4.9-7.5 /
  // 2.3-3.2 / 3.3-4.0 mm, 1.2-1.3 / 4.8-6.5 / 1.9-2.4 deg, 82-100 % tracked; the bounds are about
  // 2x the worst run, so a tracker that stops following fails.
  EXPECT_LT(at(ev, {"rms_mm", "x"}), 15.0);
  EXPECT_LT(at(ev, {"rms_mm", "y"}), 7.0);
  EXPECT_LT(at(ev, {"rms_mm", "z"}), 8.0);
  for (const char* a : {"roll", "pitch", "yaw"}) EXPECT_LT(at(ev, {"rms_deg", a}), 13.0) << a;
  EXPECT_GT(at(ev, {"tracked_fraction"}), 0.6);
  EXPECT_TRUE(fs::exists(out.path / "evaluation" / "trajectory.txt"));
}

namespace {
bool have_tpsc_pipeline() {
  return have({"tpsc.source.sequence", "tpsc.source.model", "tpsc.preprocessor.fuse", "tpsc.preprocessor.crop", "tpsc.preprocessor.voxel_grid",
               "tpsc.preprocessor.normals", "tpsc.primitive_detector.ransac", "tpsc.constraint_solver.psc",
               "tpsc.filter.particle", "tpsc.pose_detector.cascade", "tpsc.pose_detector.primitives",
               "tpsc.pose_detector.features", "tpsc.sink.evaluation"});
}
// Frame index -> (error mm, error deg) of a run's errors.csv.
std::map<int, std::pair<double, double>> frame_errors(const fs::path& out) {
  std::ifstream f(out / "evaluation" / "errors.csv");
  std::string line;
  std::getline(f, line);  // header: frame,stamp,ex,ey,ez,er,ep,ey,sym,et,er_angle,...
  std::map<int, std::pair<double, double>> e;
  while (std::getline(f, line)) {
    std::vector<std::string> c;
    std::stringstream ss(line);
    for (std::string v; std::getline(ss, v, ',');) c.push_back(v);
    if (c.size() > 10) e[std::stoi(c[0])] = {std::stod(c[9]), std::stod(c[10])};
  }
  return e;
}
}  // namespace

// init: detect with the ground truth for the scoring only (no stage sees it): the detector's
// start is within the tracker's own accuracy from frame 5 on.
TEST(RealTracking, TpscStartsFromItsDetectorWithinMillimetresWithoutSeeingTheGroundTruth) {
  if (!fs::exists(realdata::dir() + "/mosd/test0.pcd")) GTEST_SKIP() << "real data not found";
  if (!have_tpsc_pipeline()) GTEST_SKIP() << "pipeline plugins not built";
  realdata::TempDir out("tpsc_detect_start");
  const auto j = run_pipeline(
      "pcd_sequence.yaml",
      {"filter.init=detect", "crop.roi_initial=whole", "source.roi_initial=whole"}, out.path);
  const auto& f = j.at("nodes").at("filter");
  EXPECT_GE(at(f, {"detection", "found"}), 1);
  const auto e = frame_errors(out.path);
  ASSERT_EQ(e.size(), 40u);  // every frame has an estimate: the first detection succeeded
  for (const auto& [frame, err] : e) {
    if (frame < 5) continue;
    EXPECT_LT(err.first, 5.0) << "frame " << frame;
    EXPECT_LT(err.second, 3.0) << "frame " << frame;
  }
}

// No source.groundtruth at all (init: auto, as shipped): the run works and writes the trajectory.
TEST(RealTracking, RunWithoutGroundTruthStartsFromTheDetectorAndWritesTheTrajectory) {
  if (!fs::exists(realdata::dir() + "/mosd/test0.pcd")) GTEST_SKIP() << "real data not found";
  if (!have_tpsc_pipeline()) GTEST_SKIP() << "pipeline plugins not built";
  realdata::TempDir out("tpsc_no_gt");
  const auto j = run_pipeline("pcd_sequence.yaml", {}, out.path, built_sequence(), false);
  EXPECT_EQ(at(j.at("nodes").at("evaluation"), {"estimates"}), 40);
  std::ifstream traj(out.path / "evaluation" / "trajectory.txt");
  int poses = 0;
  for (std::string l; std::getline(traj, l);)
    if (!l.empty() && l[0] != '#') ++poses;
  EXPECT_EQ(poses, 40);
}

// A 15 cm / 30 deg jump between two frames: the track is lost, and the widening search or, after
// redetect_after lost frames, the detector finds the object again: within 10 frames of the jump
// it is tracked again.
TEST(RealTracking, LostTrackIsFoundAgainWithinTenFramesOfAKidnap) {
  if (!fs::exists(realdata::dir() + "/mosd/test0.pcd")) GTEST_SKIP() << "real data not found";
  if (!have_tpsc_pipeline()) GTEST_SKIP() << "pipeline plugins not built";
  realdata::TempDir seqdir("kidnap_seq");
  seq::BuildOptions o;
  o.scene = realdata::dir() + "/mosd/test0.pcd";
  o.label = 20;
  o.out_dir = seqdir.path.string();
  o.frames = 40;
  o.speed_mm = 10;
  o.speed_deg = 2;
  o.jumps = {{20, 15.0, 30.0}};
  seq::BuildResult r;
  std::string err;
  ASSERT_TRUE(seq::build_sequence(o, r, err)) << err;
  realdata::TempDir out("kidnap_run");
  run_pipeline("pcd_sequence.yaml", {}, out.path, seqdir.path);
  const auto e = frame_errors(out.path);
  ASSERT_EQ(e.size(), 40u);
  for (const auto& [frame, err] : e) {
    if (frame < 30) continue;
    EXPECT_LT(err.first, 20.0) << "frame " << frame;
    EXPECT_LT(err.second, 10.0) << "frame " << frame;
  }
}

// `tpsc detect` on the first frame of the built sequence: the object at rank 1 within 5 mm / 3°
// of the ground truth, the time reported; a missing --model is a usage error (exit 2), a missing
// frame a runtime error (exit 1) on one line.
TEST(DetectCommand, PrintsTheObjectAtRankOneWithinMillimetresAndExitCodesOnBadInput) {
  if (!fs::exists(realdata::dir() + "/mosd/test0.pcd")) GTEST_SKIP() << "real data not found";
  if (!have_tpsc_pipeline()) GTEST_SKIP() << "pipeline plugins not built";
  const fs::path& d = built_sequence();
  std::vector<fs::path> frames;
  for (const auto& e : fs::directory_iterator(d / "frames")) frames.push_back(e.path());
  std::sort(frames.begin(), frames.end());
  ASSERT_FALSE(frames.empty());
  realdata::TempDir tmp("detect_cli");
  auto run = [&](const std::string& args) {
    const std::string out = (tmp.path / "out.txt").string();
    const int status = std::system(
        ("'" + std::string(TPSC_EXE) + "' detect " + args + " >'" + out + "' 2>&1").c_str());
    std::ifstream f(out);
    std::stringstream ss;
    ss << f.rdbuf();
    return std::make_pair(WIFEXITED(status) ? WEXITSTATUS(status) : -1, ss.str());
  };
  const auto [rc, text] =
      run("'" + frames.front().string() + "' --model '" + (d / "model.yaml").string() +
          "' --cameras '" + (d / "cameras.yaml").string() + "' --groundtruth '" +
          (d / "groundtruth.txt").string() + "' --top 3 --json");
  ASSERT_EQ(rc, 0) << text;
  const auto j = nlohmann::json::parse(text);
  ASSERT_EQ(j.at("state"), "found");
  ASSERT_FALSE(j.at("hypotheses").empty());
  EXPECT_LE(j.at("hypotheses").size(), 3u);
  EXPECT_LT(j["hypotheses"][0]["error_mm"].get<double>(), 5.0);
  EXPECT_LT(j["hypotheses"][0]["error_deg"].get<double>(), 3.0);
  EXPECT_GT(j["ms"]["detect_mean"].get<double>(), 0.0);
  EXPECT_EQ(run("'" + frames.front().string() + "'").first, 2);
  const auto [missing_rc, missing] =
      run("/nonexistent.pcd --model '" + (d / "model.yaml").string() + "'");
  EXPECT_EQ(missing_rc, 1);
  EXPECT_NE(missing.find("/nonexistent.pcd"), std::string::npos) << missing;
}
