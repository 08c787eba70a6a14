// The detector and solver plugins loaded through the framework (no mocks), and the shipped
// constraint pipelines end to end on the built-in synthetic scene.
#include <gtest/gtest.h>

#include <boost/filesystem.hpp>
#include <nlohmann/json.hpp>
#include <string>

#include "tpsc/framework/host.h"

using namespace tpsc;
namespace bfs = boost::filesystem;

namespace {

const fw::PluginRegistry& registry() {
  static fw::PluginRegistry* reg = [] {
    auto* r = new fw::PluginRegistry();
    r->load_directories({TPSC_BUILD_PLUGIN_DIR});
    return r;
  }();
  return *reg;
}

bool have_chain() {
  for (const char* t :
       {"tpsc.source.synthetic", "tpsc.preprocessor.fuse", "tpsc.preprocessor.crop", "tpsc.preprocessor.voxel_grid", "tpsc.preprocessor.normals",
        "tpsc.likelihood.point", "tpsc.likelihood.fused", "tpsc.filter.particle", "tpsc.sink.evaluation",
        "tpsc.primitive_detector.ransac", "tpsc.constraint_solver.psc"})
    if (!registry().find(t)) return false;
  return true;
}

std::string tmp_dir(const std::string& name) {
  const auto p = bfs::path(::testing::TempDir()) / ("tpsc_psc_" + name);
  bfs::remove_all(p);
  bfs::create_directories(p);
  return p.string();
}

nlohmann::json run_pipeline(const std::string& file, const std::string& out,
                            std::vector<std::string> overrides, int frames) {
  fw::RunOptions o;
  o.overrides = std::move(overrides);
  o.frames = frames;
  o.seed = 1;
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

}  // namespace

TEST(PscPlugins, DetectorAndSolverAreRegisteredWithTheirPorts) {
  const auto* det = registry().find("tpsc.primitive_detector.ransac");
  const auto* sol = registry().find("tpsc.constraint_solver.psc");
  if (!det || !sol) GTEST_SKIP() << "tpsc_primitives / tpsc_constraints not built";
  EXPECT_EQ(det->kind, sdk::ComponentKind::PrimitiveDetector);
  EXPECT_EQ(sol->kind, sdk::ComponentKind::ConstraintSolver);
  ASSERT_EQ(det->outputs.size(), 1u);
  EXPECT_EQ(det->outputs[0].type, "PrimitiveSet");
  ASSERT_EQ(sol->outputs.size(), 1u);
  EXPECT_EQ(sol->outputs[0].name, "constraints");
  EXPECT_EQ(sol->outputs[0].type, "ConstraintSet");
}

// A model face whose name holds quotes, a backslash and control characters: the solver's
// active_frames entry is valid JSON and names the constraint as it was labelled.
TEST(PscPlugins, SolverActiveFramesKeepAFaceNameWithQuotesBackslashesAndControlCharacters) {
  if (!registry().find("tpsc.constraint_solver.psc")) GTEST_SKIP() << "tpsc_constraints not built";
  auto node = std::dynamic_pointer_cast<sdk::Node>(
      fw::create_component(registry(), "tpsc.constraint_solver.psc", "{}"));
  ASSERT_TRUE(node);
  const std::string face = "bottom \"under\" \\ \x01\t\n";
  auto model = std::make_shared<sdk::ObjectModel>();
  model->name = "box";
  sdk::Primitive bottom;
  bottom.name = face;
  bottom.point = {0, 0, -0.05};
  bottom.direction = {0, 0, -1};
  bottom.half_u = bottom.half_v = 0.05;
  model->primitives = {bottom};
  model->environment = {{face, "support", "coincident", 0.0}};
  auto scene = std::make_shared<sdk::PrimitiveSet>();
  sdk::Primitive support;
  support.name = "support";
  scene->items = {support};
  auto est = std::make_shared<sdk::Estimate>();
  est->world_from_object.t = {0, 0, 0.05};  // the bottom face on the support
  sdk::FrameIO io;
  io.inputs()["model"] = sdk::FrameIO::Packet{sdk::PortType<sdk::ObjectModel>::name, model};
  io.inputs()["primitives"] = sdk::FrameIO::Packet{sdk::PortType<sdk::PrimitiveSet>::name, scene};
  io.inputs()["estimate"] = sdk::FrameIO::Packet{sdk::PortType<sdk::Estimate>::name, est};
  node->process(io);
  sdk::Report report;
  node->finish(report);
  std::string raw;
  for (const auto& [key, value] : report.entries())
    if (key == "active_frames") raw = value;
  nlohmann::json j;
  ASSERT_NO_THROW(j = nlohmann::json::parse(raw)) << raw;
  EXPECT_EQ(j[face + " coincident support"], 1) << raw;
  EXPECT_EQ(j.size(), 1u) << raw;
}

TEST(PscEndToEnd, ThreeDPscFindsTheSupportAndConstrainsTheTrackedBox) {
  if (!have_chain()) GTEST_SKIP() << "plugins of the chain not built";
  const auto m = run_pipeline(kPipelines + "3d_psc.yaml", tmp_dir("3d_psc"),
                              {"source.object=box", "evaluation.plots=false"}, 150);
  const auto& n = m["nodes"];
  EXPECT_EQ(n["detector"]["support"].get<std::string>(), "found");
  EXPECT_GT(n["solver"]["constrained_frames"].get<double>(), 100.0);
  EXPECT_LT(n["solver"]["free_dof_mean"].get<double>(), 6.0);
  EXPECT_GT(n["solver"]["active_frames"]["bottom coincident support"].get<double>(), 30.0);
  EXPECT_DOUBLE_EQ(n["evaluation"]["tracked_fraction"].get<double>(), 1.0);
  // Measured, seeds 1-5: 0.20-0.32 mm per axis, 0.19-0.68 deg (seed 1: 0.26/0.22/0.23 mm);
  // the bounds are about 1.5x the worst seed.
  expect_rms_below(n["evaluation"], 0.5, 0.5, 0.5, 1.0);
}

TEST(PscEndToEnd, FullTpscTracksTheJuiceCarton) {
  if (!have_chain()) GTEST_SKIP() << "plugins of the chain not built";
  const auto m =
      run_pipeline(kPipelines + "tpsc.yaml", tmp_dir("tpsc"), {"evaluation.plots=false"}, 150);
  const auto& e = m["nodes"]["evaluation"];
  EXPECT_DOUBLE_EQ(e["tracked_fraction"].get<double>(), 1.0);
  // The README's first command. Measured, seeds 1-5: x, y 0.23-0.27 mm, z 0.30-0.65 mm, <= 0.47
  // deg (seed 1: 0.27/0.24/0.31 mm, docs/robustness.md); the bounds are about 1.5x the worst seed.
  expect_rms_below(e, 0.4, 0.4, 1.0, 0.75);
}
