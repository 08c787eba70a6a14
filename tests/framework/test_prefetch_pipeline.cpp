// Prefetch on a real pipeline: pipelines/only3d.yaml (synthetic render, fuse, crop, voxel grid,
// normals, particle filter, evaluation) run with the source in its own thread and without it must
// give the same trajectory, bit for bit, for the same seed.
#include <gtest/gtest.h>

#include <algorithm>
#include <boost/filesystem.hpp>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tpsc/framework/host.h"

namespace {

const tpsc::fw::PluginRegistry& registry() {
  static tpsc::fw::PluginRegistry* reg = [] {
    auto* r = new tpsc::fw::PluginRegistry();
    r->load_directories({TPSC_BUILD_PLUGIN_DIR});
    return r;
  }();
  return *reg;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct RunOut {
  std::string trajectory;
  nlohmann::json metrics;
};

RunOut run_only3d(int prefetch, std::uint64_t seed) {
  const std::string out =
      std::string(TPSC_TEST_TMP) + "/prefetch_only3d_" + std::to_string(prefetch);
  boost::filesystem::remove_all(out);
  tpsc::fw::RunOptions opt;
  opt.quiet = true;
  opt.progress = false;
  opt.frames = 12;
  opt.seed = seed;
  opt.prefetch = prefetch;
  opt.out_dir = out;
  // 200 particles keep the test short; the chain is the real one.
  opt.overrides = {"filter.particles=200"};
  auto p = tpsc::fw::Pipeline::load(std::string(TPSC_SOURCE_DIR) + "/pipelines/only3d.yaml",
                                    registry(), opt);
  const auto r = p.run();
  return {read_file(out + "/evaluation/trajectory.txt"), nlohmann::json::parse(r.metrics_json)};
}

}  // namespace

TEST(PrefetchPipeline, Only3dGivesTheSameTrajectoryWithAndWithoutPrefetch) {
  const RunOut off = run_only3d(0, 5);
  const RunOut on = run_only3d(2, 5);
  const RunOut deep = run_only3d(4, 5);
  EXPECT_EQ(off.metrics["prefetch"], 0);
  EXPECT_EQ(on.metrics["prefetch"], 2);
  // The source and fuse (fed by it alone) run ahead; crop reads the estimate over a delayed edge.
  EXPECT_EQ(on.metrics["prefetch_nodes"], nlohmann::json::array({"source", "fuse"}));
  ASSERT_EQ(off.metrics["frames"], 12);
  ASSERT_EQ(on.metrics["frames"], 12);
  // 12 lines of poses (a header line may come first).
  ASSERT_GE(std::count(off.trajectory.begin(), off.trajectory.end(), '\n'), 12);
  EXPECT_EQ(off.trajectory, on.trajectory);
  EXPECT_EQ(off.trajectory, deep.trajectory);
  for (const char* k : {"mean_mm", "max_mm", "mean_deg", "max_deg", "tracked_fraction", "states"})
    EXPECT_EQ(off.metrics["nodes"]["evaluation"][k], on.metrics["nodes"]["evaluation"][k]) << k;
  // A different seed gives a different run: the comparison above can fail.
  const RunOut other = run_only3d(2, 6);
  EXPECT_NE(other.trajectory, on.trajectory);
}
