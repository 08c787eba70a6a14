// The filter and the evaluation sink with the real plugins, loaded through the framework (no
// mocks): the filter on a real likelihood component, sink files on a failing run, and the
// shipped pipelines end to end on the built-in synthetic scene.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <boost/filesystem.hpp>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tpsc/filter/particle_filter.h"
#include "tpsc/framework/host.h"
#include "tpsc/testing/files.h"

using namespace tpsc;
namespace bfs = boost::filesystem;

namespace {

const fw::PluginRegistry& registry() {
  static fw::PluginRegistry* reg = [] {
    auto* r = new fw::PluginRegistry();
    r->load_directories({TPSC_TEST_FIXTURE_DIR, TPSC_BUILD_PLUGIN_DIR});
    return r;
  }();
  return *reg;
}

bool have(const std::string& type) { return registry().find(type) != nullptr; }

std::string tmp_dir(const std::string& name) {
  return tpsc::test::fresh_dir(::testing::TempDir(), "tpsc_eval_" + name);
}
using tpsc::test::count_data_lines;
using tpsc::test::read_file;

// A 10 x 6 x 20 cm box sampled every 5 mm on its faces, outward normals, one colour per face.
sdk::ObjectModel box_model() {
  sdk::ObjectModel m;
  m.name = "testbox";
  m.half_extent = {0.05, 0.03, 0.10};
  const double h[3] = {0.05, 0.03, 0.10};
  const std::uint8_t colors[6][3] = {{200, 30, 30},  {30, 200, 30},  {30, 30, 200},
                                     {200, 200, 30}, {30, 200, 200}, {200, 30, 200}};
  m.surface.frame_id = "object";
  for (int axis = 0; axis < 3; ++axis)
    for (int sgn = -1; sgn <= 1; sgn += 2) {
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      for (double a = -h[u]; a <= h[u] + 1e-9; a += 0.005)
        for (double b = -h[v]; b <= h[v] + 1e-9; b += 0.005) {
          float p[3], n[3] = {0, 0, 0};
          p[axis] = static_cast<float>(sgn * h[axis]);
          p[u] = static_cast<float>(a);
          p[v] = static_cast<float>(b);
          n[axis] = static_cast<float>(sgn);
          m.surface.xyz.insert(m.surface.xyz.end(), p, p + 3);
          m.surface.normal.insert(m.surface.normal.end(), n, n + 3);
          const auto* c = colors[2 * axis + (sgn > 0)];
          m.surface.rgb.insert(m.surface.rgb.end(), c, c + 3);
        }
    }
  return m;
}

// The model surface moved by (t, q), seen from three viewpoints (all points kept; normals and
// colours carried over), optionally shifted by `shift`.
sdk::PointCloud scene_of(const sdk::ObjectModel& m, const Eigen::Vector3d& t,
                         const Eigen::Quaterniond& q) {
  sdk::PointCloud c;
  c.viewpoints = {{1.2f, 0.0f, 1.5f}, {-0.6f, 1.0f, 1.5f}, {-0.6f, -1.0f, 1.5f}};
  for (std::size_t i = 0; i < m.surface.size(); ++i) {
    const Eigen::Vector3d p = q * Eigen::Vector3d(m.surface.xyz[3 * i], m.surface.xyz[3 * i + 1],
                                                  m.surface.xyz[3 * i + 2]) +
                              t;
    const Eigen::Vector3d n =
        q * Eigen::Vector3d(m.surface.normal[3 * i], m.surface.normal[3 * i + 1],
                            m.surface.normal[3 * i + 2]);
    for (int k = 0; k < 3; ++k) {
      c.xyz.push_back(static_cast<float>(p[k]));
      c.normal.push_back(static_cast<float>(n[k]));
      c.rgb.push_back(m.surface.rgb[3 * i + k]);
    }
    c.sensor.push_back(0);
  }
  return c;
}

std::shared_ptr<sdk::LikelihoodModel> point_likelihood() {
  auto c = fw::create_component(registry(), "tpsc.likelihood.point", "{}", 1);
  auto l = std::dynamic_pointer_cast<sdk::LikelihoodModel>(c);
  if (!l) throw std::runtime_error("tpsc.likelihood.point is not a LikelihoodModel");
  return l;
}

nlohmann::json run_pipeline(const std::string& file, const std::string& out,
                            std::vector<std::string> overrides, int frames,
                            std::uint64_t seed = 1) {
  fw::RunOptions o;
  o.overrides = std::move(overrides);
  o.frames = frames;
  o.seed = seed;
  o.out_dir = out;
  o.progress = false;
  o.quiet = true;
  auto p = fw::Pipeline::load(file, registry(), o);
  const fw::RunResult r = p.run();
  return nlohmann::json::parse(r.metrics_json);
}

const std::string kPipelines = std::string(TPSC_SOURCE_DIR) + "/pipelines/";

// The evaluation node's RMS per translation axis [mm] below x, y, z and per rotation axis below
// deg [deg].
void expect_rms_below(const nlohmann::json& e, double x, double y, double z, double deg) {
  const double mm[3] = {x, y, z};
  for (int k = 0; k < 3; ++k) EXPECT_LT(e["rms_mm"][std::string(1, "xyz"[k])].get<double>(), mm[k]);
  for (const char* a : {"roll", "pitch", "yaw"}) EXPECT_LT(e["rms_deg"][a].get<double>(), deg) << a;
}

bool have_chain() {
  for (const char* t :
       {"tpsc.source.synthetic", "tpsc.preprocessor.fuse", "tpsc.preprocessor.crop",
        "tpsc.preprocessor.voxel_grid", "tpsc.preprocessor.normals", "tpsc.likelihood.point",
        "tpsc.likelihood.fused", "tpsc.filter.particle", "tpsc.sink.evaluation"})
    if (!have(t)) return false;
  return true;
}

}  // namespace

// ---- the filter on the real point likelihood ---------------------------------------------------

TEST(FilterWithRealLikelihood, ConvergesTracksAndGoesLostOnEmptyOrAbsentObject) {
  if (!have("tpsc.likelihood.point")) GTEST_SKIP() << "tpsc_likelihood plugin not built";
  const sdk::ObjectModel model = box_model();
  filter::FilterOptions o;
  o.particles = 300;
  filter::ParticleFilter f(o, point_likelihood());
  f.set_model(model);
  const Eigen::Vector3d t(0.1, -0.05, 0.85);
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.2, 0.3, 1).normalized()));
  sdk::Pose start;
  start.t = {t.x() + 0.006, t.y() - 0.004, t.z() + 0.003};
  start.q = {q.x(), q.y(), q.z(), q.w()};
  f.initialize(start);
  const sdk::PointCloud scene = scene_of(model, t, q);
  sdk::Estimate e;
  for (int i = 0; i < 15; ++i) e = f.step(i, i / 30.0, &scene, nullptr);
  const Eigen::Vector3d et(e.world_from_object.t[0], e.world_from_object.t[1],
                           e.world_from_object.t[2]);
  EXPECT_LT((et - t).norm(), 0.003);
  EXPECT_EQ(e.state, sdk::TrackState::Tracking) << "best likelihood " << e.best_likelihood;
  EXPECT_GT(e.best_likelihood, o.degraded_likelihood);

  // Empty cloud: lost, and no crash.
  const sdk::PointCloud empty;
  e = f.step(15, 0.5, &empty, nullptr);
  EXPECT_EQ(e.state, sdk::TrackState::Lost);
  // The object out of view: only a far-away copy of it is in the cloud.
  const sdk::PointCloud far = scene_of(model, t + Eigen::Vector3d(1.5, 0, 0), q);
  e = f.step(16, 0.53, &far, nullptr);
  EXPECT_EQ(e.state, sdk::TrackState::Lost) << "best likelihood " << e.best_likelihood;
  // NaN points mixed into the real scene: no crash, tracking again.
  sdk::PointCloud nan_scene = scene;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int i = 0; i < 50; ++i) {
    nan_scene.xyz.insert(nan_scene.xyz.end(), {nan, 0.0f, nan});
    nan_scene.normal.insert(nan_scene.normal.end(), {0.0f, 0.0f, 1.0f});
    nan_scene.rgb.insert(nan_scene.rgb.end(), {0, 0, 0});
    nan_scene.sensor.push_back(0);
  }
  for (int i = 17; i < 30; ++i) e = f.step(i, i / 30.0, &nan_scene, nullptr);
  EXPECT_EQ(e.state, sdk::TrackState::Tracking);
  const Eigen::Vector3d et2(e.world_from_object.t[0], e.world_from_object.t[1],
                            e.world_from_object.t[2]);
  EXPECT_LT((et2 - t).norm(), 0.005);
}

// ---- the evaluation sink on a failing run ---------------------------------------------------

TEST(EvaluationSink, FilesAreWrittenAndFlushedWhenALaterNodeThrows) {
  if (!have_chain() || !have("test.throw_at")) GTEST_SKIP() << "plugins of the chain not built";
  const std::string out = tmp_dir("throws");
  const std::string file = out + "/throws.yaml";
  std::ofstream(file) << R"(name: throws
nodes:
  - {name: source, type: tpsc.source.synthetic, params: {object: box, cameras: 1, stride: 2}}
  - {name: fuse, type: tpsc.preprocessor.fuse}
  - {name: voxel, type: tpsc.preprocessor.voxel_grid, params: {leaf: 0.006}}
  - {name: normals, type: tpsc.preprocessor.normals}
  - name: filter
    type: tpsc.filter.particle
    params: {particles: 100, init: groundtruth}
  - {name: evaluation, type: tpsc.sink.evaluation, params: {plots: false}}
  - {name: boom, type: test.throw_at, params: {frame: 6}}
connections:
  - {from: source.frame, to: fuse.frame}
  - {from: fuse.cloud, to: voxel.cloud}
  - {from: voxel.cloud, to: normals.cloud}
  - {from: normals.cloud, to: filter.cloud}
  - {from: source.model, to: filter.model}
  - {from: source.groundtruth, to: filter.groundtruth}
  - {from: filter.estimate, to: evaluation.estimate}
  - {from: source.groundtruth, to: evaluation.groundtruth}
  - {from: filter.estimate, to: boom.estimate}
)";
  fw::RunOptions o;
  o.out_dir = out;
  o.frames = 20;
  o.progress = false;
  o.quiet = true;
  auto p = fw::Pipeline::load(file, registry(), o);
  EXPECT_THROW(p.run(), fw::RuntimeError);
  // Frames 0..5 are complete (frame 6 may or may not have reached the sink first).
  const int n = count_data_lines(out + "/evaluation/trajectory.txt");
  EXPECT_GE(n, 6);
  EXPECT_LE(n, 7);
  EXPECT_EQ(count_data_lines(out + "/evaluation/groundtruth.txt"), n);
  EXPECT_EQ(count_data_lines(out + "/evaluation/errors.csv"), n + 1);  // + header
  const auto m = nlohmann::json::parse(read_file(out + "/metrics.json"));
  EXPECT_EQ(m["status"], "failed");
  EXPECT_EQ(m["nodes"]["evaluation"]["frames"].get<int>(), n);
  EXPECT_TRUE(m["nodes"]["evaluation"].contains("rms_mm"));
}

// A constraint label with quotes, a backslash and control characters (labels are built from model
// primitive names) is written into metrics.json as valid JSON and reads back unchanged.
TEST(EvaluationSink, ConstraintLabelsWithQuotesBackslashesAndControlCharactersReadBack) {
  if (!have("tpsc.sink.evaluation")) GTEST_SKIP() << "tpsc_evaluation not built";
  auto node = std::dynamic_pointer_cast<sdk::Node>(
      fw::create_component(registry(), "tpsc.sink.evaluation", "{plots: false}"));
  ASSERT_TRUE(node);
  const std::string odd = "lid \"top\" \\ coincident\t\x01support\n";
  for (int i = 0; i < 3; ++i) {
    auto est = std::make_shared<sdk::Estimate>();
    est->index = i;
    est->stamp = i / 30.0;
    if (i < 2) est->constraints = {odd, "bottom coincident support"};
    sdk::FrameIO io;
    io.index = i;
    io.stamp = est->stamp;
    io.inputs()["estimate"] =
        sdk::FrameIO::Packet{sdk::PortType<sdk::Estimate>::name, std::move(est)};
    node->process(io);
  }
  sdk::Report report;
  node->finish(report);
  std::string raw;
  for (const auto& [key, value] : report.entries())
    if (key == "constraints") raw = value;
  nlohmann::json j;
  ASSERT_NO_THROW(j = nlohmann::json::parse(raw)) << raw;
  EXPECT_EQ(j["constrained_frames"], 2);
  EXPECT_EQ(j["frames_active"][odd], 2) << raw;
  EXPECT_EQ(j["frames_active"]["bottom coincident support"], 2);
  EXPECT_EQ(j["frames_active"].size(), 2u);
}

// ---- shipped pipelines end to end ---------------------------------------------------------------

TEST(EndToEnd, Only3dTracksTheObjectOnTheBuiltInScene) {
  if (!have_chain()) GTEST_SKIP() << "plugins of the chain not built";
  const std::string out = tmp_dir("only3d");
  const auto m = run_pipeline(kPipelines + "only3d.yaml", out, {}, 60);
  const auto& e = m["nodes"]["evaluation"];
  ASSERT_GE(e["frames"].get<int>(), 60);
  EXPECT_DOUBLE_EQ(e["tracked_fraction"].get<double>(), 1.0);
  // Measured, seeds 1-5: x, y 0.24-0.33 mm, z 0.50-0.66 mm, <= 0.67 deg (seed 1: 0.30/0.33/0.50);
  // the bounds are about 1.5x the worst seed.
  expect_rms_below(e, 0.5, 0.5, 1.0, 1.0);
  EXPECT_TRUE(bfs::exists(out + "/evaluation/trajectory.txt"));
  EXPECT_TRUE(bfs::exists(out + "/evaluation/groundtruth.txt"));
  EXPECT_TRUE(bfs::exists(out + "/evaluation/errors.csv"));
  if (std::system("command -v gnuplot >/dev/null 2>&1") == 0) {
    EXPECT_GT(bfs::file_size(out + "/evaluation/trajectory.png"), 1000u);
    EXPECT_GT(bfs::file_size(out + "/evaluation/error.png"), 1000u);
  }
}

TEST(EndToEnd, Color3dTracksTheObjectOnTheBuiltInScene) {
  if (!have_chain()) GTEST_SKIP() << "plugins of the chain not built";
  const auto m = run_pipeline(kPipelines + "color3d.yaml", tmp_dir("color3d"), {}, 60);
  const auto& e = m["nodes"]["evaluation"];
  ASSERT_GE(e["frames"].get<int>(), 60);
  EXPECT_DOUBLE_EQ(e["tracked_fraction"].get<double>(), 1.0);
  EXPECT_GT(e["color_weight"]["min"].get<double>(), 0.0);
  // Measured, seeds 1-5: x, y 0.24-0.32 mm, z 0.53-0.66 mm, <= 0.58 deg (seed 1: 0.27/0.28/0.60);
  // the bounds are about 1.5x the worst seed.
  expect_rms_below(e, 0.5, 0.5, 1.0, 0.9);
}

TEST(EndToEnd, AbLikelihoodReportsBothBranchesOnTheSameFrames) {
  if (!have_chain()) GTEST_SKIP() << "plugins of the chain not built";
  const std::string out = tmp_dir("ab");
  const auto m = run_pipeline(kPipelines + "ab_likelihood.yaml", out, {}, 20);
  for (const char* n : {"eval_a", "eval_b"}) {
    EXPECT_EQ(m["nodes"][n]["frames"].get<int>(), 20) << n;
    EXPECT_EQ(count_data_lines(out + "/" + n + "/groundtruth.txt"), 20) << n;
  }
  EXPECT_EQ(read_file(out + "/eval_a/groundtruth.txt"), read_file(out + "/eval_b/groundtruth.txt"));
  EXPECT_NE(read_file(out + "/eval_a/trajectory.txt"), read_file(out + "/eval_b/trajectory.txt"))
      << "the likelihoods differ, so must the estimates";
  EXPECT_EQ(m["nodes"]["eval_a"]["color_weight"]["max"].get<double>(), 0.0);
  EXPECT_GT(m["nodes"]["eval_b"]["color_weight"]["min"].get<double>(), 0.0);
}

TEST(EndToEnd, SameSeedGivesAnIdenticalTrajectoryFile) {
  if (!have_chain()) GTEST_SKIP() << "plugins of the chain not built";
  const std::string a = tmp_dir("seed_a"), b = tmp_dir("seed_b"), c = tmp_dir("seed_c");
  run_pipeline(kPipelines + "only3d.yaml", a, {"evaluation.plots=false"}, 15, 5);
  run_pipeline(kPipelines + "only3d.yaml", b, {"evaluation.plots=false"}, 15, 5);
  run_pipeline(kPipelines + "only3d.yaml", c, {"evaluation.plots=false"}, 15, 6);
  const std::string ta = read_file(a + "/evaluation/trajectory.txt");
  EXPECT_FALSE(ta.empty());
  EXPECT_EQ(ta, read_file(b + "/evaluation/trajectory.txt"));
  EXPECT_NE(ta, read_file(c + "/evaluation/trajectory.txt"));
}
