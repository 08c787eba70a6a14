// Each fault of the tpsc_faults plugin in the real only3d chain through the real `tpsc run`, and
// what the host must do with it (docs/reliability.md, "Fault injection"): skip the frame, mark
// it degraded, or stop with exit 1 naming the node. Never a crash, never a wrong pose written.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "fault_util.h"

namespace {
using namespace tpsc::test;

const std::string kEvalNode = "  - name: evaluation\n";
std::pair<std::string, std::string> node_before_evaluation(const std::string& yaml) {
  return {kEvalNode, yaml + kEvalNode};
}
// The estimate through `node` (a fault.nan) on its way to the evaluation.
std::pair<std::string, std::string> estimate_through(const std::string& node) {
  return {"  - {from: filter.estimate, to: evaluation.estimate}",
          "  - {from: filter.estimate, to: " + node + ".estimate}\n  - {from: " + node +
              ".estimate, to: evaluation.estimate}"};
}
// The voxelized cloud through `node` (fault.stall, fault.throw) on its way to the normals.
std::pair<std::string, std::string> cloud_through(const std::string& node) {
  return {"  - {from: voxel.cloud, to: normals.cloud}", "  - {from: voxel.cloud, to: " + node +
                                                            ".cloud}\n  - {from: " + node +
                                                            ".cloud, to: normals.cloud}"};
}

TEST(Faults, NanEstimateIsDroppedNeverWrittenAndTheFrameCountedDegraded) {
  for (const std::string what : {"translation", "quaternion"}) {
    const std::string p = only3d_with(
        "nan_" + what, 20,
        {node_before_evaluation("  - name: nan\n    type: fault.nan\n    params: {frames: [5, 9], "
                                "what: " +
                                what + "}\n"),
         estimate_through("nan")});
    const std::string out = tmp_dir("nan_" + what);
    const Cmd c = tpsc_cmd(fault_args() + "run " + quote(p) + " --out " + quote(out) + " -q");
    ASSERT_EQ(c.rc, 0) << c.err;
    EXPECT_NE(c.err.find("node 'nan' (type fault.nan) output a non-finite pose"), std::string::npos)
        << c.err;
    const auto rows = tum_rows(out + "/evaluation/trajectory.txt");  // all finite
    EXPECT_EQ(rows.size(), 18u);
    for (const auto& r : rows) {
      EXPECT_NE(std::lround(r[0] * 30), 5);
      EXPECT_NE(std::lround(r[0] * 30), 9);
    }
    const auto m = metrics(out);
    EXPECT_EQ(m["faults"]["nonfinite_estimates"]["nan"], 2);
    EXPECT_EQ(m["faults"]["frames_degraded"], 2);
    EXPECT_EQ(m["faults"]["frames_skipped"], 0);
    EXPECT_EQ(m["frames"], 20);
  }
}

TEST(Faults, NodePastItsDeadlineSkipsTheFrameAndIsCounted) {
  const std::string p = only3d_with(
      "stall_skip", 20,
      {node_before_evaluation("  - name: stall\n    type: fault.stall\n    deadline_ms: 100\n"
                              "    params: {frames: [12], sleep_ms: 400}\n"),
       cloud_through("stall")});
  const std::string out = tmp_dir("stall_skip");
  const Cmd c = tpsc_cmd(fault_args() + "run " + quote(p) + " --out " + quote(out) + " -q");
  ASSERT_EQ(c.rc, 0) << c.err;
  EXPECT_NE(c.err.find("node 'stall' (type fault.stall) missed its deadline on frame 12"),
            std::string::npos)
      << c.err;
  const auto frames = csv_frames(out + "/evaluation/errors.csv");
  EXPECT_EQ(frames.size(), 19u);
  EXPECT_EQ(std::count(frames.begin(), frames.end(), 12), 0);
  EXPECT_EQ(tum_rows(out + "/evaluation/trajectory.txt").size(), 19u);
  const auto m = metrics(out);
  EXPECT_EQ(m["faults"]["frames_skipped"], 1);
  EXPECT_EQ(m["faults"]["deadline_missed"]["stall"], 1);
  EXPECT_EQ(m["stages"]["stall"]["deadline_ms"], 100.0);
  EXPECT_EQ(m["status"], "ok");
}

TEST(Faults, PipelineDeadlineWithOnDeadlineFailStopsWithExit1NamingTheNode) {
  // The pipeline's deadline holds for every node; generous, so that only the stall misses it
  // (an ASan build renders a synthetic frame in up to ~1.5 s on 2 loaded cores).
  const std::string p =
      only3d_with("stall_fail", 20,
                  {{"\nnodes:", "\ndeadline_ms: 5000\non_deadline: fail\nnodes:"},
                   node_before_evaluation("  - name: stall\n    type: fault.stall\n"
                                          "    params: {frames: [8], sleep_ms: 6000}\n"),
                   cloud_through("stall")});
  const std::string out = tmp_dir("stall_fail");
  const Cmd c = tpsc_cmd(fault_args() + "run " + quote(p) + " --out " + quote(out) + " -q");
  EXPECT_EQ(c.rc, 1) << c.err;
  const std::string err = single_error_line(c.err);
  EXPECT_NE(err.find("node 'stall' (type fault.stall) missed its deadline on frame 8"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("deadline_ms 5000 (on_deadline: fail)"), std::string::npos) << err;
  EXPECT_EQ(tum_rows(out + "/evaluation/trajectory.txt").size(), 8u);  // frames 0-7, complete
  const auto m = metrics(out);
  EXPECT_EQ(m["status"], "failed");
  EXPECT_EQ(m["frames"], 8);
}

TEST(Faults, DeadlineOnTheCommandLineOverridesThePipeline) {
  const std::string p =
      only3d_with("stall_set", 12,
                  {node_before_evaluation("  - name: stall\n    type: fault.stall\n"
                                          "    params: {frames: [5], sleep_ms: 6000}\n"),
                   cloud_through("stall")});
  const std::string out = tmp_dir("stall_set");
  const Cmd c = tpsc_cmd(fault_args() + "run " + quote(p) + " --out " + quote(out) +
                         " -q --set deadline_ms=5000 --set on_deadline=fail");
  EXPECT_EQ(c.rc, 1) << c.err;
  EXPECT_NE(single_error_line(c.err).find("node 'stall'"), std::string::npos);
}

TEST(Faults, BadDeadlineSettingsAreConfigurationErrors) {
  const std::string p = only3d_with(
      "bad_deadline", 5, {{"  - name: filter\n", "  - name: filter\n    deadline_ms: -3\n"}});
  Cmd c = tpsc_cmd(fault_args() + "run " + quote(p) + " -q");
  EXPECT_EQ(c.rc, 2);
  EXPECT_NE(single_error_line(c.err).find("bad_deadline.yaml:"), std::string::npos) << c.err;
  EXPECT_NE(c.err.find("'deadline_ms' must be a positive number"), std::string::npos) << c.err;
  const std::string q = only3d_with("bad_policy", 5, {{"\nnodes:", "\non_deadline: skp\nnodes:"}});
  c = tpsc_cmd(fault_args() + "validate " + quote(q));
  EXPECT_EQ(c.rc, 2);
  EXPECT_NE(single_error_line(c.err).find("'on_deadline' must be skip or fail, got 'skp' (did "
                                          "you mean 'skip'?)"),
            std::string::npos)
      << c.err;
}

TEST(Faults, DuplicateAndBackwardStampsSkipTheFrameWithAndWithoutPrefetch) {
  // fault.clock, first in the file, stamps every frame: frame 6 repeats frame 5's stamp,
  // frame 10 goes back a second.
  const std::string p = only3d_with("stamps", 20,
                                    {{"\nnodes:\n",
                                      "\nnodes:\n  - name: clock\n    type: fault.clock\n"
                                      "    params: {rate_hz: 10, duplicate: [6], back: [10]}\n"}});
  for (const char* prefetch : {"0", "2"}) {
    const std::string out = tmp_dir(std::string("stamps_") + prefetch);
    const Cmd c = tpsc_cmd(fault_args() + "run " + quote(p) + " --out " + quote(out) +
                           " -q --prefetch " + prefetch);
    ASSERT_EQ(c.rc, 0) << c.err;
    EXPECT_NE(c.err.find("frame 6: stamp 0.5 is not after the previous frame's 0.5"),
              std::string::npos)
        << c.err;
    const auto rows = tum_rows(out + "/evaluation/trajectory.txt");
    ASSERT_EQ(rows.size(), 18u);
    for (std::size_t k = 1; k < rows.size(); ++k) EXPECT_GT(rows[k][0], rows[k - 1][0]);
    const auto frames = csv_frames(out + "/evaluation/errors.csv");
    EXPECT_EQ(std::count(frames.begin(), frames.end(), 6), 0);
    EXPECT_EQ(std::count(frames.begin(), frames.end(), 10), 0);
    const auto m = metrics(out);
    EXPECT_EQ(m["faults"]["stamp_not_increasing"], 2);
    EXPECT_EQ(m["faults"]["frames_skipped"], 2);
  }
}

TEST(Faults, ThrowingNodeStopsWithExit1NamingNodeAndFrameOutputsKept) {
  const std::string p = only3d_with(
      "throw", 20,
      {node_before_evaluation("  - name: boom\n    type: fault.throw\n    params: {frame: 7}\n"),
       cloud_through("boom")});
  const std::string out = tmp_dir("throw");
  const Cmd c = tpsc_cmd(fault_args() + "run " + quote(p) + " --out " + quote(out) + " -q");
  EXPECT_EQ(c.rc, 1);
  EXPECT_EQ(single_error_line(c.err),
            "tpsc: error: node 'boom' (type fault.throw) failed on frame 7: injected fault on "
            "frame 7");
  EXPECT_EQ(tum_rows(out + "/evaluation/trajectory.txt").size(), 7u);
  EXPECT_EQ(csv_frames(out + "/evaluation/errors.csv").size(), 7u);
  const auto m = metrics(out);
  EXPECT_EQ(m["status"], "failed");
  EXPECT_NE(m["error"].get<std::string>().find("node 'boom'"), std::string::npos);
}

// pipelines/multi_object.yaml, plots off, with `node` (a map on one line, named `fault`) spliced
// into the soda can's branch between its crop and its detector. Written to <tmp>/<name>.yaml.
std::string multi_object_with(const std::string& name, const std::string& node) {
  std::string y = read_file(std::string(TPSC_SOURCE_DIR) + "/pipelines/multi_object.yaml");
  const std::string edge = "  - {from: crop_soda_can.cloud, to: detector_soda_can.cloud}";
  const auto at = y.find(edge);
  EXPECT_NE(at, std::string::npos);
  if (at != std::string::npos)
    y.replace(at, edge.size(),
              "  - {from: crop_soda_can.cloud, to: fault.cloud}\n"
              "  - {from: fault.cloud, to: detector_soda_can.cloud}");
  const auto nat = y.find("  # ---- juice\n");
  EXPECT_NE(nat, std::string::npos);
  if (nat != std::string::npos) y.insert(nat, "  - " + node + "\n");
  y = std::regex_replace(y, std::regex("type: tpsc.sink.evaluation, params: \\{"),
                         "type: tpsc.sink.evaluation, params: {plots: false, ");
  return write_file(name + ".yaml", y);
}

// A node that throws in one of the per-object branches of pipelines/multi_object.yaml run with
// `parallel: 2` (the other objects' chains run beside it): the same exit 1 and one line naming
// the node and the frame, every finish() run (the other objects' files complete up to there).
TEST(Faults, ThrowingNodeInAParallelBranchStopsWithExit1NamingTheNode) {
  const std::string p =
      multi_object_with("throw_parallel", "{name: fault, type: fault.throw, params: {frame: 6}}");
  const std::string out = tmp_dir("throw_parallel");
  const Cmd c = tpsc_cmd(fault_args() + "run " + quote(p) + " --out " + quote(out) +
                         " --frames 12 --set parallel=2 -q");
  EXPECT_EQ(c.rc, 1);
  EXPECT_EQ(single_error_line(c.err),
            "tpsc: error: node 'fault' (type fault.throw) failed on frame 6: injected fault on "
            "frame 6");
  const auto m = metrics(out);
  EXPECT_EQ(m["status"], "failed");
  EXPECT_EQ(m["parallel"], 2);
  EXPECT_NE(m["error"].get<std::string>().find("node 'fault'"), std::string::npos);
  EXPECT_EQ(m["frames"], 6);
  // Frames 0-5 of every object, and of frame 6 at most what ran beside the failing node.
  for (const char* o : {"box", "soda_can", "juice"}) {
    const auto rows = tum_rows(out + "/evaluation/" + std::string(o) + "/trajectory.txt");
    EXPECT_GE(rows.size(), 6u) << o;
    EXPECT_LE(rows.size(), 7u) << o;
  }
}

// A node past its deadline in a parallel branch skips the frame, is counted, and the run goes
// on; the nodes after it in its branch never see that frame.
TEST(Faults, NodePastItsDeadlineInAParallelBranchSkipsTheFrame) {
  const std::string p = multi_object_with(
      "stall_parallel",
      "{name: fault, type: fault.stall, deadline_ms: 100, params: {frames: [4], sleep_ms: 400}}");
  const std::string out = tmp_dir("stall_parallel");
  const Cmd c = tpsc_cmd(fault_args() + "run " + quote(p) + " --out " + quote(out) +
                         " --frames 10 --set parallel=2 -q");
  ASSERT_EQ(c.rc, 0) << c.err;
  EXPECT_NE(c.err.find("node 'fault' (type fault.stall) missed its deadline on frame 4"),
            std::string::npos)
      << c.err;
  const auto m = metrics(out);
  EXPECT_EQ(m["parallel"], 2);
  EXPECT_EQ(m["faults"]["deadline_missed"]["fault"], 1);
  EXPECT_EQ(m["faults"]["frames_skipped"], 1);
  EXPECT_EQ(m["frames"], 9);
  const auto can = tum_rows(out + "/evaluation/soda_can/trajectory.txt");
  EXPECT_EQ(can.size(), 9u);
  for (const auto& r : can) EXPECT_NE(std::lround(r[0] * 30), 4);
}

TEST(Faults, LostFramesAndALostCameraKeepTrackingWithFinitePoses) {
  // Frames 8 and 9 never arrive; camera 1 is missing on frames 14-16. The filter predicts
  // through the gap (state lost or degraded there) and tracks again after it.
  const std::string p = only3d_with(
      "drop", 24,
      {node_before_evaluation("  - name: drop\n    type: fault.drop\n    params: {frames: [8, 9], "
                              "camera_frames: [14, 15, 16], camera: 1}\n"),
       {"  - {from: source.frame, to: fuse.frame}",
        "  - {from: source.frame, to: drop.frame}\n  - {from: drop.frame, to: fuse.frame}"}});
  const std::string out = tmp_dir("drop");
  const Cmd c = tpsc_cmd(fault_args() + "run " + quote(p) + " --out " + quote(out) + " -q");
  ASSERT_EQ(c.rc, 0) << c.err;
  EXPECT_EQ(tum_rows(out + "/evaluation/trajectory.txt").size(), 24u);  // every one finite
  const auto rows = lines(read_file(out + "/evaluation/errors.csv"));
  ASSERT_EQ(rows.size(), 25u);
  // The error of the last frame (column et_mm), back to tracking after both faults.
  std::vector<std::string> cols;
  std::stringstream ss(rows.back());
  for (std::string f; std::getline(ss, f, ',');) cols.push_back(f);
  ASSERT_GE(cols.size(), 13u);
  EXPECT_LT(std::stod(cols[9]), 10.0) << rows.back();
  EXPECT_EQ(cols[12], "tracking") << rows.back();
  EXPECT_EQ(metrics(out)["faults"]["frames_skipped"], 0);
}

}  // namespace
