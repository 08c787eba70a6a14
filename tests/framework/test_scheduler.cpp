// The scheduler: order, routing, delayed edges, frame limits, failures, finish(), metrics.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <nlohmann/json.hpp>
#include <thread>

#include "test_util.h"

using tpsc::test::registry;
using tpsc::test::write_file;

namespace {

nlohmann::json run(const std::string& name, const std::string& yaml,
                   tpsc::fw::RunOptions opt = {}) {
  opt.quiet = true;
  opt.progress = false;
  auto p = tpsc::fw::Pipeline::load(write_file(name, yaml), registry(), opt);
  return nlohmann::json::parse(p.run().metrics_json);
}

const char* kDelayed = R"(name: delayed
nodes:
  - {name: rec, type: fixture.recorder}
  - {name: src, type: fixture.counter, params: {frames: 4}}
connections:
  - {from: src.cloud, to: rec.a}
  - {from: src.cloud, to: rec.b, delay: 1}
)";

}  // namespace

TEST(Scheduler, DelayedEdgeDeliversThePreviousFrameAndNullOnFrameZero) {
  const auto j = run("delayed.yaml", kDelayed);
  EXPECT_EQ(j["frames"], 4);
  EXPECT_EQ(j["nodes"]["rec"]["log"], "0:0/null 1:1/0 2:2/1 3:3/2");
}

TEST(Scheduler, FeedbackCycleWithDelayRuns) {
  const auto j = run("feedback.yaml", R"(nodes:
  - {name: src, type: fixture.counter, params: {frames: 3}}
  - {name: rec, type: fixture.recorder}
  - {name: pass, type: fixture.fail, params: {fail_frame: 0, fail_in: none}}
connections:
  - {from: src.cloud, to: rec.a}
  - {from: pass.cloud, to: rec.b}
  - {from: pass.cloud, to: pass.cloud, delay: 1}
)");
  // pass echoes its own previous output: nothing ever enters the loop, so b stays null.
  EXPECT_EQ(j["nodes"]["rec"]["log"], "0:0/null 1:1/null 2:2/null");
}

TEST(Scheduler, SourceExhaustionEndsTheRun) {
  const auto j = run("exhaust.yaml", kDelayed);
  EXPECT_EQ(j["frames"], 4);
  EXPECT_EQ(j["stages"]["src"]["calls"], 4);
  EXPECT_EQ(j["stages"]["rec"]["calls"], 4);
}

TEST(Scheduler, FramesOptionStopsEarly) {
  tpsc::fw::RunOptions opt;
  opt.frames = 2;
  const auto j = run("frames.yaml", kDelayed, opt);
  EXPECT_EQ(j["frames"], 2);
  EXPECT_EQ(j["nodes"]["rec"]["log"], "0:0/null 1:1/0");
}

TEST(Scheduler, SeedOptionReachesEveryComponent) {
  const std::string yaml = R"(seed: 5
nodes:
  - {name: src, type: fixture.counter, params: {frames: 1}}
  - {name: f, type: fixture.filter}
connections:
  - {from: src.cloud, to: f.cloud}
)";
  EXPECT_EQ(run("seed1.yaml", yaml)["nodes"]["f"]["seed"], 5);
  tpsc::fw::RunOptions opt;
  opt.seed = 99;
  const auto j = run("seed2.yaml", yaml, opt);
  EXPECT_EQ(j["seed"], 99);
  EXPECT_EQ(j["nodes"]["f"]["seed"], 99);
}

TEST(Scheduler, HeldComponentsAreConfiguredReportedAndOverridable) {
  const std::string yaml = R"(nodes:
  - {name: src, type: fixture.counter, params: {frames: 2}}
  - name: f
    type: fixture.filter
    params: {likelihood: {type: fixture.likelihood, params: {alpha_c: 0.25}}}
connections:
  - {from: src.cloud, to: f.cloud}
)";
  auto j = run("held1.yaml", yaml);
  EXPECT_DOUBLE_EQ(j["nodes"]["f"]["alpha_c"].get<double>(), 0.25);
  EXPECT_EQ(j["nodes"]["f"]["likelihood"]["configured"], 1);
  EXPECT_EQ(j["nodes"]["f"]["likelihood_type"], "fixture.likelihood");
  EXPECT_EQ(j["nodes"]["f"]["nested"]["raw"]["ok"], true);  // dotted keys nest, raw JSON kept
  tpsc::fw::RunOptions opt;
  opt.overrides = {"f.likelihood.alpha_c=0.75"};
  j = run("held2.yaml", yaml, opt);
  EXPECT_DOUBLE_EQ(j["nodes"]["f"]["alpha_c"].get<double>(), 0.75);
}

TEST(Scheduler, MetricsHaveTheDocumentedShape) {
  const std::string out = tpsc::test::tmp_dir("metrics");
  tpsc::fw::RunOptions opt;
  opt.out_dir = out + "/nested/dir";  // created on demand
  const auto j = run("metrics.yaml", kDelayed, opt);
  for (const char* k : {"pipeline", "seed", "frames", "wall_s", "fps", "stages", "nodes"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["pipeline"], "delayed");
  for (const char* k : {"type", "total_ms", "mean_ms", "median_ms", "max_ms"})
    EXPECT_TRUE(j["stages"]["src"].contains(k)) << k;
  EXPECT_EQ(j["stages"]["src"]["type"], "fixture.counter");
  const auto file = nlohmann::json::parse(tpsc::test::read_file(out + "/nested/dir/metrics.json"));
  EXPECT_EQ(file, j);
  EXPECT_EQ(tpsc::test::read_file(out + "/nested/dir/rec.log"), "0:0/null 1:1/0 2:2/1 3:3/2\n");
}

TEST(Scheduler, PluginExceptionNamesNodeAndFrameAndFinishStillRuns) {
  const std::string out = tpsc::test::tmp_dir("failing");
  tpsc::fw::RunOptions opt;
  opt.out_dir = out;
  opt.quiet = true;
  opt.progress = false;
  auto p = tpsc::fw::Pipeline::load(write_file("fail.yaml", R"(nodes:
  - {name: src, type: fixture.counter, params: {frames: 10}}
  - {name: boom, type: fixture.fail, params: {fail_frame: 3}}
  - {name: rec, type: fixture.recorder}
connections:
  - {from: src.cloud, to: boom.cloud}
  - {from: boom.cloud, to: rec.a}
)"),
                                    registry(), opt);
  try {
    p.run();
    FAIL() << "no exception";
  } catch (const tpsc::fw::RuntimeError& e) {
    EXPECT_STREQ(e.what(), "node 'boom' (type fixture.fail) failed on frame 3: boom at frame 3");
  }
  // The sink was flushed, metrics were written.
  EXPECT_EQ(tpsc::test::read_file(out + "/rec.log"), "0:0/null 1:1/null 2:2/null\n");
  const auto j = nlohmann::json::parse(tpsc::test::read_file(out + "/metrics.json"));
  EXPECT_EQ(j["status"], "failed");
  EXPECT_EQ(j["frames"], 3);
  EXPECT_EQ(j["nodes"]["boom"]["finished"], 1);
}

TEST(Scheduler, FinishFailureIsARuntimeErrorAfterEveryFinishRan) {
  const std::string out = tpsc::test::tmp_dir("finish_fail");
  tpsc::fw::RunOptions opt;
  opt.out_dir = out;
  opt.quiet = true;
  auto p = tpsc::fw::Pipeline::load(write_file("finish_fail.yaml", R"(nodes:
  - {name: src, type: fixture.counter, params: {frames: 2}}
  - {name: boom, type: fixture.fail, params: {fail_frame: 0, fail_in: finish}}
  - {name: rec, type: fixture.recorder}
connections:
  - {from: src.cloud, to: boom.cloud}
  - {from: boom.cloud, to: rec.a}
)"),
                                    registry(), opt);
  EXPECT_THROW(p.run(), tpsc::fw::RuntimeError);
  EXPECT_EQ(tpsc::test::read_file(out + "/rec.log"), "0:0/null 1:1/null\n");
}

TEST(Scheduler, ConfigureFailureStopsBeforeTheFirstFrame) {
  tpsc::fw::RunOptions opt;
  opt.quiet = true;
  auto p = tpsc::fw::Pipeline::load(write_file("cfg_fail.yaml", R"(nodes:
  - {name: src, type: fixture.counter, params: {frames: 2}}
  - {name: boom, type: fixture.fail, params: {fail_frame: 0, fail_in: invalid}}
connections:
  - {from: src.cloud, to: boom.cloud}
)"),
                                    registry(), opt);
  try {
    p.run();
    FAIL() << "no exception";
  } catch (const tpsc::fw::ConfigError& e) {
    EXPECT_NE(
        std::string(e.what()).find("node 'boom' (fixture.fail): fail_frame and fail_in disagree"),
        std::string::npos)
        << e.what();
  }
}

TEST(Scheduler, StopFlagInterruptsAndFinishes) {
  std::atomic<bool> stop{true};
  tpsc::fw::RunOptions opt;
  opt.stop = &stop;
  opt.quiet = true;
  auto p = tpsc::fw::Pipeline::load(write_file("stop.yaml", kDelayed), registry(), opt);
  EXPECT_THROW(p.run(), tpsc::fw::RuntimeError);
}

TEST(Scheduler, TestCloudIsDeterministicPerSeed) {
  auto a = tpsc::fw::create_component(registry(), "tpsc.source.test_cloud", "{points: 50}", 3);
  auto b = tpsc::fw::create_component(registry(), "tpsc.source.test_cloud", "{points: 50}", 3);
  auto c = tpsc::fw::create_component(registry(), "tpsc.source.test_cloud", "{points: 50}", 4);
  auto cloud = [](std::shared_ptr<tpsc::sdk::Component> n) {
    tpsc::sdk::FrameIO io;
    io.index = 2;
    dynamic_cast<tpsc::sdk::Node&>(*n).process(io);
    return static_cast<const tpsc::sdk::PointCloud*>(io.outputs().at("cloud").data.get())->xyz;
  };
  EXPECT_EQ(cloud(a), cloud(b));
  EXPECT_NE(cloud(a), cloud(c));
}

// Prefetch: Sources without inputs run ahead in their own thread (RunOptions::prefetch,
// `prefetch:` in the pipeline, --set prefetch=N). The run must be the same as without it.
TEST(Scheduler, PrefetchOnAndOffGiveTheSameRun) {
  for (int depth : {0, 1, 2, 5}) {
    tpsc::fw::RunOptions opt;
    opt.prefetch = depth;
    const auto j = run("prefetch_" + std::to_string(depth) + ".yaml", kDelayed, opt);
    EXPECT_EQ(j["prefetch"], depth);
    EXPECT_EQ(j["frames"], 4);
    EXPECT_EQ(j["nodes"]["rec"]["log"], "0:0/null 1:1/0 2:2/1 3:3/2") << "prefetch " << depth;
    EXPECT_EQ(j["stages"]["src"]["calls"], 4);
    EXPECT_GT(j["fps_after_first"].get<double>(), 0.0);
    // The source is called once more (on frame 4, where it ends), as without prefetch.
    EXPECT_EQ(j["nodes"]["src"]["calls"], 5);
    if (depth > 0) {
      EXPECT_EQ(j["prefetch_nodes"], nlohmann::json::array({"src"}));  // rec reads feedback
      EXPECT_TRUE(j["prefetch_wait_ms"].contains("median"));
    }
  }
}

TEST(Scheduler, PrefetchIsOnByDefaultAndSetFromThePipelineOrAnOverride) {
  EXPECT_EQ(run("pf_default.yaml", kDelayed)["prefetch"], 2);
  const std::string off = std::string("prefetch: 0\n") + kDelayed;
  EXPECT_EQ(run("pf_off.yaml", off)["prefetch"], 0);
  tpsc::fw::RunOptions opt;
  opt.overrides = {"prefetch=3"};
  const auto j = run("pf_set.yaml", off, opt);
  EXPECT_EQ(j["prefetch"], 3);
  EXPECT_EQ(j["nodes"]["rec"]["log"], "0:0/null 1:1/0 2:2/1 3:3/2");
  opt.overrides = {"prefetch=-1"};
  EXPECT_THROW(run("pf_bad.yaml", kDelayed, opt), tpsc::fw::ConfigError);
  EXPECT_THROW(run("pf_bad2.yaml", std::string("prefetch: many\n") + kDelayed),
               tpsc::fw::ConfigError);
}

TEST(Scheduler, PrefetchWithFramesLimitCallsTheSourceOnlyForThoseFrames) {
  tpsc::fw::RunOptions opt;
  opt.frames = 2;
  opt.prefetch = 4;
  const auto j = run("pf_frames.yaml", kDelayed, opt);
  EXPECT_EQ(j["frames"], 2);
  EXPECT_EQ(j["nodes"]["src"]["calls"], 2);
}

TEST(Scheduler, NodesFedOnlyByPrefetchedNodesArePrefetchedToo) {
  for (int depth : {0, 2}) {
    tpsc::fw::RunOptions opt;
    opt.prefetch = depth;
    const auto j = run("pf_chain.yaml", R"(nodes:
  - {name: src, type: fixture.counter, params: {frames: 4}}
  - {name: pass, type: fixture.fail, params: {fail_frame: 0, fail_in: none}}
  - {name: rec, type: fixture.recorder}
  - {name: late, type: fixture.recorder}
connections:
  - {from: src.cloud, to: pass.cloud}
  - {from: pass.cloud, to: rec.a}
  - {from: src.cloud, to: late.a}
  - {from: pass.cloud, to: late.b, delay: 1}
)",
                       opt);
    if (depth > 0) {
      EXPECT_EQ(j["prefetch_nodes"], nlohmann::json::array({"src", "pass", "rec"}));
    }
    EXPECT_EQ(j["nodes"]["rec"]["log"], "0:0/null 1:1/null 2:2/null 3:3/null");
    EXPECT_EQ(j["nodes"]["late"]["log"], "0:0/null 1:1/0 2:2/1 3:3/2");
    EXPECT_EQ(j["stages"]["pass"]["calls"], 4);
  }
}

TEST(Scheduler, PipelineWithoutAnInputlessSourceRunsWithoutThePrefetchThread) {
  // Only Sources with no connected input are prefetched; here the only producer reads feedback.
  const auto k = run("pf_nosource.yaml", R"(frames: 3
nodes:
  - {name: rec, type: fixture.recorder}
  - {name: pass, type: fixture.fail, params: {fail_frame: 0, fail_in: none}}
connections:
  - {from: pass.cloud, to: rec.a}
  - {from: pass.cloud, to: pass.cloud, delay: 1}
)");
  EXPECT_EQ(k["prefetch"], 0);
  EXPECT_EQ(k["frames"], 3);
}

TEST(Scheduler, PrefetchedSourceFailureNamesNodeAndFrameAndFinishStillRuns) {
  for (int depth : {0, 2}) {
    const std::string out = tpsc::test::tmp_dir("pf_failing" + std::to_string(depth));
    tpsc::fw::RunOptions opt;
    opt.out_dir = out;
    opt.quiet = true;
    opt.progress = false;
    opt.prefetch = depth;
    auto p = tpsc::fw::Pipeline::load(write_file("pf_fail.yaml", R"(nodes:
  - {name: src, type: fixture.counter, params: {frames: 10, fail_frame: 3}}
  - {name: rec, type: fixture.recorder}
connections:
  - {from: src.cloud, to: rec.a}
)"),
                                      registry(), opt);
    try {
      p.run();
      FAIL() << "no exception";
    } catch (const tpsc::fw::RuntimeError& e) {
      EXPECT_STREQ(e.what(),
                   "node 'src' (type fixture.counter) failed on frame 3: source broke at frame 3");
    }
    EXPECT_EQ(tpsc::test::read_file(out + "/rec.log"), "0:0/null 1:1/null 2:2/null\n");
    const auto j = nlohmann::json::parse(tpsc::test::read_file(out + "/metrics.json"));
    EXPECT_EQ(j["status"], "failed");
    EXPECT_EQ(j["frames"], 3);
    EXPECT_EQ(j["nodes"]["src"]["finished"], 1);
    EXPECT_EQ(j["nodes"]["src"]["calls"], 4);  // the thread stopped at the failure
  }
}

TEST(Scheduler, DownstreamFailureStopsThePrefetchThread) {
  const std::string out = tpsc::test::tmp_dir("pf_down");
  tpsc::fw::RunOptions opt;
  opt.out_dir = out;
  opt.quiet = true;
  opt.prefetch = 2;
  auto p = tpsc::fw::Pipeline::load(write_file("pf_down.yaml", R"(nodes:
  - {name: src, type: fixture.counter, params: {frames: 1000}}
  - {name: boom, type: fixture.fail, params: {fail_frame: 3}}
connections:
  - {from: src.cloud, to: boom.cloud, delay: 1}
)"),
                                    registry(), opt);
  EXPECT_THROW(p.run(), tpsc::fw::RuntimeError);
  const auto j = nlohmann::json::parse(tpsc::test::read_file(out + "/metrics.json"));
  EXPECT_EQ(j["prefetch_nodes"], nlohmann::json::array({"src"}));  // boom reads over a delay
  EXPECT_EQ(j["nodes"]["src"]["finished"], 1);
  // At most `prefetch` + 1 frames beyond the failing one were produced before the thread stopped.
  EXPECT_LE(j["nodes"]["src"]["calls"].get<double>(), 4 + 3);
}

TEST(Scheduler, StopFlagInterruptsAPrefetchedRun) {
  std::atomic<bool> stop{false};
  tpsc::fw::RunOptions opt;
  opt.stop = &stop;
  opt.quiet = true;
  opt.prefetch = 2;
  auto p = tpsc::fw::Pipeline::load(write_file("pf_stop.yaml", R"(nodes:
  - {name: src, type: fixture.counter, params: {frames: 100000000}}
  - {name: rec, type: fixture.recorder}
connections:
  - {from: src.cloud, to: rec.a}
)"),
                                    registry(), opt);
  std::thread t([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    stop = true;
  });
  EXPECT_THROW(p.run(), tpsc::fw::RuntimeError);
  t.join();
}

// A component's string results land in metrics.json as JSON strings: quotes, backslashes and
// control characters (a tab, a CR, \x01) escaped, so the file stays valid and reads back whole.
TEST(Scheduler, ReportedStringsWithControlCharactersAreValidJson) {
  const std::string text = "tab\there \"quoted\" back\\slash cr\r nl\n one\x01 end";
  tpsc::sdk::Report r;
  r.set("note", text);
  ASSERT_EQ(r.entries().size(), 1u);
  const auto parsed = nlohmann::json::parse(r.entries()[0].second);
  ASSERT_TRUE(parsed.is_string());
  EXPECT_EQ(parsed.get<std::string>(), text);
}

// Parallel branches (`parallel: N`): two branches after a source that stays in the frame loop
// (prefetch 0), so the source is a barrier of every frame. The same logs as one after the
// other, the run ends where the source does, every stage timed on every frame.
const char* kBranches = R"(name: branches
prefetch: 0
nodes:
  - {name: src, type: fixture.counter, params: {frames: 5}}
  - {name: left, type: fixture.fail, params: {fail_frame: 0, fail_in: none}}
  - {name: right, type: fixture.fail, params: {fail_frame: 0, fail_in: none}}
  - {name: rec_left, type: fixture.recorder}
  - {name: rec_right, type: fixture.recorder}
connections:
  - {from: src.cloud, to: left.cloud}
  - {from: src.cloud, to: right.cloud}
  - {from: left.cloud, to: rec_left.a}
  - {from: right.cloud, to: rec_right.a}
  - {from: left.cloud, to: rec_right.b, delay: 1}
)";

TEST(Scheduler, ParallelBranchesGiveTheSameRunAsOneAfterTheOther) {
  const auto seq = run("branches_1.yaml", kBranches);
  EXPECT_EQ(seq["parallel"], 1);  // the default
  for (int threads : {2, 3}) {
    tpsc::fw::RunOptions opt;
    opt.overrides = {"parallel=" + std::to_string(threads)};
    const auto par = run("branches_" + std::to_string(threads) + ".yaml", kBranches, opt);
    EXPECT_EQ(par["parallel"], threads);
    EXPECT_EQ(par["frames"], 5);
    EXPECT_EQ(par["nodes"]["rec_left"]["log"], "0:0/null 1:1/null 2:2/null 3:3/null 4:4/null");
    EXPECT_EQ(par["nodes"]["rec_right"]["log"], "0:0/null 1:1/0 2:2/1 3:3/2 4:4/3");
    EXPECT_EQ(par["nodes"]["rec_right"]["log"], seq["nodes"]["rec_right"]["log"]);
    EXPECT_EQ(par["nodes"]["src"]["calls"], 6);  // frame 5: the source ends the run
    for (const char* n : {"src", "left", "right", "rec_left", "rec_right"})
      EXPECT_EQ(par["stages"][n]["calls"], 5) << n;
  }
}

TEST(Scheduler, ParallelChainRunsOneNodeAfterTheOther) {
  // src -> rec is a chain: nothing could run beside anything, so no thread is started.
  tpsc::fw::RunOptions opt;
  opt.overrides = {"parallel=4"};
  const auto j = run("chain_par.yaml", kDelayed, opt);
  EXPECT_EQ(j["parallel"], 1);
  EXPECT_EQ(j["nodes"]["rec"]["log"], "0:0/null 1:1/0 2:2/1 3:3/2");
}

TEST(Scheduler, ParallelBranchExceptionNamesNodeAndFrameAndFinishStillRuns) {
  std::string yaml = kBranches;
  const std::string right =
      "{name: right, type: fixture.fail, params: {fail_frame: 0, fail_in: none}}";
  yaml.replace(yaml.find(right), right.size(),
               "{name: right, type: fixture.fail, params: {fail_frame: 3, fail_in: process}}");
  const std::string out = tpsc::test::tmp_dir("branch_failing");
  tpsc::fw::RunOptions opt;
  opt.out_dir = out;
  opt.quiet = true;
  opt.progress = false;
  opt.overrides = {"parallel=2"};
  auto p = tpsc::fw::Pipeline::load(write_file("branch_fail.yaml", yaml), registry(), opt);
  try {
    p.run();
    FAIL() << "no exception";
  } catch (const tpsc::fw::RuntimeError& e) {
    EXPECT_STREQ(e.what(), "node 'right' (type fixture.fail) failed on frame 3: boom at frame 3");
  }
  const auto j = nlohmann::json::parse(tpsc::test::read_file(out + "/metrics.json"));
  EXPECT_EQ(j["status"], "failed");
  EXPECT_EQ(j["frames"], 3);
  EXPECT_EQ(j["nodes"]["right"]["finished"], 1);
  EXPECT_EQ(j["nodes"]["left"]["finished"], 1);
  EXPECT_EQ(tpsc::test::read_file(out + "/rec_right.log"), "0:0/null 1:1/0 2:2/1\n");
}

TEST(Scheduler, BadParallelValuesAreConfigurationErrors) {
  tpsc::fw::RunOptions opt;
  for (const char* v : {"parallel=0", "parallel=65", "parallel=true", "parallel=-2"}) {
    opt.overrides = {v};
    EXPECT_THROW(run("par_bad.yaml", kBranches, opt), tpsc::fw::ConfigError) << v;
  }
  EXPECT_THROW(run("par_bad2.yaml", std::string("parallel: all\n") + kBranches),
               tpsc::fw::ConfigError);
}
