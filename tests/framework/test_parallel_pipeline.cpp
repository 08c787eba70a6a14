// Parallel branches on real pipelines (docs/architecture.md, "Graph and scheduler"):
// pipelines/multi_object.yaml (three independent per-object chains after the shared stages) and
// pipelines/tpsc.yaml run with `parallel: 1` and `parallel: N` must give the same trajectories,
// bit for bit, for the same seed; a bad `parallel` value is a one-line configuration error.
#include <gtest/gtest.h>

#include <boost/filesystem.hpp>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "test_util.h"

namespace {

using tpsc::test::read_file;

struct RunOut {
  std::vector<std::string> trajectories;  // one per evaluation folder, in `folders` order
  nlohmann::json metrics;
};

RunOut run(const std::string& pipeline, const std::vector<std::string>& folders, int parallel,
           std::uint64_t seed, std::vector<std::string> overrides = {}) {
  const std::string out = std::string(TPSC_TEST_TMP) + "/parallel_" + pipeline + "_" +
                          std::to_string(parallel) + "_" + std::to_string(seed);
  boost::filesystem::remove_all(out);
  tpsc::fw::RunOptions opt;
  opt.quiet = true;
  opt.progress = false;
  opt.frames = 8;
  opt.seed = seed;
  opt.out_dir = out;
  overrides.push_back("parallel=" + std::to_string(parallel));
  opt.overrides = overrides;
  auto p = tpsc::fw::Pipeline::load(std::string(TPSC_SOURCE_DIR) + "/pipelines/" + pipeline,
                                    tpsc::test::registry(), opt);
  const auto r = p.run();
  RunOut o{{}, nlohmann::json::parse(r.metrics_json)};
  for (const auto& f : folders)
    o.trajectories.push_back(read_file(out + "/" + f + "/trajectory.txt"));
  return o;
}

const std::vector<std::string> kObjects = {"box", "soda_can", "juice"};

std::vector<std::string> multi_folders() {
  std::vector<std::string> f;
  for (const auto& o : kObjects) f.push_back("evaluation/" + o);
  return f;
}

}  // namespace

TEST(ParallelPipeline, MultiObjectGivesTheSameTrajectoriesInParallelAndOneAfterTheOther) {
  const RunOut seq = run("multi_object.yaml", multi_folders(), 1, 3);
  const RunOut par = run("multi_object.yaml", multi_folders(), 2, 3);
  const RunOut wide = run("multi_object.yaml", multi_folders(), 4, 3);
  EXPECT_EQ(seq.metrics["parallel"], 1);
  EXPECT_EQ(par.metrics["parallel"], 2);
  EXPECT_EQ(wide.metrics["parallel"], 4);
  for (std::size_t k = 0; k < kObjects.size(); ++k) {
    ASSERT_GE(std::count(seq.trajectories[k].begin(), seq.trajectories[k].end(), '\n'), 8)
        << kObjects[k];
    EXPECT_EQ(seq.trajectories[k], par.trajectories[k]) << kObjects[k];
    EXPECT_EQ(seq.trajectories[k], wide.trajectories[k]) << kObjects[k];
    const std::string eval = "evaluation_" + kObjects[k];
    EXPECT_EQ(seq.metrics["nodes"][eval]["mean_mm"], par.metrics["nodes"][eval]["mean_mm"]);
  }
  // Every stage timed on every frame, also those run by the other threads.
  for (const auto& [name, st] : par.metrics["stages"].items()) EXPECT_EQ(st["calls"], 8) << name;
  EXPECT_EQ(par.metrics["frames"], 8);
  // Another seed gives other trajectories: the comparison above can fail.
  const RunOut other = run("multi_object.yaml", multi_folders(), 2, 4);
  EXPECT_NE(other.trajectories[1], par.trajectories[1]);
}

TEST(ParallelPipeline, TpscGivesTheSameTrajectoryInParallelAndOneAfterTheOther) {
  const RunOut seq = run("tpsc.yaml", {"evaluation"}, 1, 5);
  const RunOut par = run("tpsc.yaml", {"evaluation"}, 2, 5);
  // One chain after the prefetched source and fuse: nothing runs beside anything, so the loop
  // stays on one thread (the single-object pipelines pay nothing for the setting).
  EXPECT_EQ(par.metrics["parallel"], 1);
  ASSERT_GE(std::count(seq.trajectories[0].begin(), seq.trajectories[0].end(), '\n'), 8);
  EXPECT_EQ(seq.trajectories[0], par.trajectories[0]);
  EXPECT_EQ(seq.metrics["nodes"]["evaluation"]["mean_mm"],
            par.metrics["nodes"]["evaluation"]["mean_mm"]);
}

TEST(ParallelPipeline, ABadParallelValueIsAOneLineConfigurationError) {
  using tpsc::test::quote;
  const std::string pipe = std::string(TPSC_SOURCE_DIR) + "/pipelines/tpsc.yaml";
  for (const std::string v : {"0", "65", "two", "1.5"}) {
    const auto c = tpsc::test::tpsc("validate " + quote(pipe) + " --set parallel=" + v);
    EXPECT_EQ(c.rc, 2) << v;
    const std::string line = tpsc::test::single_error_line(c.err);
    EXPECT_NE(line.find("parallel must be an integer in [1, 64]"), std::string::npos) << c.err;
  }
  std::string y = read_file(pipe);
  const auto at = y.find("\nnodes:");
  ASSERT_NE(at, std::string::npos);
  y.insert(at, "\nparallel: yes");
  const std::string file = tpsc::test::write_file("parallel_bad.yaml", y);
  const auto c = tpsc::test::tpsc("run " + quote(file) + " --frames 1 -q");
  EXPECT_EQ(c.rc, 2);
  const std::string line = tpsc::test::single_error_line(c.err);
  EXPECT_NE(line.find("parallel_bad.yaml:"), std::string::npos) << c.err;
  EXPECT_NE(line.find("'parallel' must be an integer in [1, 64]"), std::string::npos) << c.err;
}
