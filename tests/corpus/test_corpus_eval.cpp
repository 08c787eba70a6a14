// `tpsc eval --corpus` as CI runs it: the real command on the CI slice of the robustness corpus
// (tests/corpus/ci.yaml) with TPSC and PCL's tracker, checked through its --json report; and its
// exit codes. The slice needs the shared mOSD scenes (skips without tests/data/real).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tpsc/sequence/corpus.h"

namespace {
namespace fs = std::filesystem;
using nlohmann::json;

// The least tracked share TPSC must reach on each sequence of the CI slice: a few points under
// what the shipped defaults measure (100, 92.5, 90.0, 100, 100 %; the CPU filter is
// deterministic for a seed), so that a regression of the robust filter fails here
// (docs/robustness.md). PCL's tracker measured 90.0, 72.5, 47.5, 100, 100 %. The lift-off lost
// one frame (97.5 -> 92.5 %) when the first motion after a start came to be taken whole, a change
// that raised the whole corpus (tune 93.9 -> 94.5 %, holdout 76.2 -> 78.9 %).
const std::map<std::string, double> kCiMinTrackedShare = {{"test0_l20_hand_jump", 0.95},
                                                          {"test24_l20_fast_liftoff", 0.9},
                                                          {"test16_l20_hand_occlusion", 0.85},
                                                          {"test43_l50_slow_drops", 0.98},
                                                          {"synthetic_box_s1.75", 0.98}};

const std::string kSpec = std::string(TPSC_SOURCE_DIR) + "/tests/corpus/ci.yaml";

struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& tag)
      : path(fs::temp_directory_path() / ("tpsc_corpus_" + tag + "_" + std::to_string(getpid()))) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

std::string read_text(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// Runs `tpsc ARGS` with stdout and stderr into `log`; returns the exit status.
int run_tpsc(const std::string& args, const fs::path& log) {
  const std::string cmd =
      std::string("'") + TPSC_BINARY + "' " + args + " >'" + log.string() + "' 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

bool have_data() { return fs::is_directory(TPSC_REALDATA_DIR); }

void expect_finite(const json& j, const std::string& where) {
  ASSERT_TRUE(j.is_number()) << where << " is not a number: " << j.dump();
  EXPECT_TRUE(std::isfinite(j.get<double>())) << where;
}

TEST(CorpusEval, CiSliceRunsEverySequenceWithFiniteNumbersAndTpscTracks) {
  if (!have_data()) GTEST_SKIP() << "no shared data at " << TPSC_REALDATA_DIR;
  tpsc::seq::CorpusSpec spec;
  std::string error;
  ASSERT_TRUE(tpsc::seq::load_corpus_spec(kSpec, TPSC_REALDATA_DIR, spec, error)) << error;
  ASSERT_FALSE(spec.entries.empty());

  TempDir tmp("ci");
  const fs::path report = tmp.path / "report.json", log = tmp.path / "log.txt";
  const int rc =
      run_tpsc("eval --corpus '" + kSpec + "' --data '" TPSC_REALDATA_DIR "' --work '" +
                   (tmp.path / "work").string() + "' --out '" + (tmp.path / "out").string() +
                   "' --trackers tpsc,pcl --json '" + report.string() + "'",
               log);
  ASSERT_EQ(rc, 0) << read_text(log);
  const json j = json::parse(read_text(report));
  ASSERT_EQ(j["sequences"].size(), spec.entries.size()) << read_text(log);

  for (std::size_t i = 0; i < spec.entries.size(); ++i) {
    const json& s = j["sequences"][i];
    const std::string name = spec.entries[i].name;
    EXPECT_EQ(s["name"], name);
    for (const char* tracker : {"tpsc", "pcl"}) {
      const std::string where = name + "/" + tracker;
      const json& t = s["trackers"][tracker];
      ASSERT_EQ(t["status"], "ok") << where << ": " << t.dump();
      EXPECT_GT(t["counts"]["frames"].get<int>(), 0) << where;
      expect_finite(t["tracked_share"], where + " tracked_share");
      for (const char* axis : {"x", "y", "z", "roll", "pitch", "yaw"})
        expect_finite(t["rms"][axis], where + " rms " + axis);
      expect_finite(t["counts"]["wrong_tracking_share"], where + " wrong_tracking_share");
      expect_finite(t["counts"]["false_alarm_share"], where + " false_alarm_share");
      expect_finite(t["ms_per_frame"]["end_to_end"], where + " ms_per_frame");
      EXPECT_GT(t["ms_per_frame"]["end_to_end"].get<double>(), 0.0) << where;
      for (const json& r : t["recoveries"])
        if (r["recovered"].get<bool>()) expect_finite(r["frames"], where + " recovery");
    }
    const double tracked = s["trackers"]["tpsc"]["tracked_share"].get<double>();
    std::printf("[ measured ] %s: tpsc %.1f %% tracked, pcl %.1f %%\n", name.c_str(), 100 * tracked,
                100 * s["trackers"]["pcl"]["tracked_share"].get<double>());
    const auto min = kCiMinTrackedShare.find(name);
    ASSERT_NE(min, kCiMinTrackedShare.end()) << name << ": no threshold for this CI sequence";
    EXPECT_GE(tracked, min->second) << name;
  }
  ASSERT_TRUE(j["targets"].is_object()) << "no targets block";
  // tracked vs PCL, tracked overall, RMS vs PCL, jump recovery, kidnap, wrong tracking, false
  // alarms, speed (the start target only with --start detect).
  for (const auto& [split, targets] : j["targets"].items()) EXPECT_EQ(targets.size(), 8u) << split;
  // Real entries' frames are deleted after their runs (--keep-frames not given).
  for (const auto& e : spec.entries)
    if (e.kind == "real") {
      EXPECT_FALSE(fs::exists(tmp.path / "work" / e.name / "frames")) << e.name;
      EXPECT_TRUE(fs::exists(tmp.path / "work" / e.name / "events.yaml")) << e.name;
    }
}

TEST(CorpusEval, BadUsageExitsTwoWithOneLine) {
  TempDir tmp("usage");
  const fs::path log = tmp.path / "log.txt";
  EXPECT_EQ(run_tpsc("eval --corpus '" + (tmp.path / "missing.yaml").string() + "'", log), 2);
  const std::string text = read_text(log);
  EXPECT_NE(text.find("missing.yaml: cannot read"), std::string::npos) << text;
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1) << text;
  if (!fs::exists(kSpec)) return;
  EXPECT_EQ(run_tpsc("eval --corpus '" + kSpec + "' --trackers tpsc,klt", log), 2);
  EXPECT_NE(read_text(log).find("unknown tracker 'klt'"), std::string::npos) << read_text(log);
}

// A sequence that looks built (its entry.txt) but whose frames are not frames: every tracker's run
// fails, the command goes on, names the entry and the tracker and exits 1.
TEST(CorpusEval, AFailingRunExitsOneNamingEntryAndTracker) {
  if (!have_data()) GTEST_SKIP() << "no shared data at " << TPSC_REALDATA_DIR;
  TempDir tmp("fail");
  const fs::path spec = tmp.path / "spec.yaml", log = tmp.path / "log.txt";
  std::ofstream(spec) << "name: broken\nframes: 20\nentries:\n"
                         "  - {name: box_plain, scene: test0, label: 20, split: tune}\n";
  const fs::path dir = tmp.path / "work" / "box_plain";
  fs::create_directories(dir / "frames");
  std::ofstream(dir / "frames" / "cloud0000.txt") << "not a frame\n";
  std::ofstream(dir / "cameras.yaml")
      << "cameras: [{name: c, pose: [0,0,0,0,0,0,1], path: frames}]\n";
  std::ofstream(dir / "groundtruth.txt") << "0 0 0 0 0 0 0 1\n";
  std::ofstream(dir / "model.yaml") << "name: box\nprimitives: []\n";
  std::ofstream(dir / "events.yaml") << "rate_hz: 30\nframes: 20\njumps: []\ndrops: []\n"
                                        "mean_mm: 1\nmax_mm: 1\nmean_deg: 1\nmax_deg: 1\n";
  tpsc::seq::CorpusSpec loaded;
  std::string error;
  ASSERT_TRUE(tpsc::seq::load_corpus_spec(spec.string(), TPSC_REALDATA_DIR, loaded, error))
      << error;
  std::ofstream(dir / "entry.txt") << tpsc::seq::corpus_entry_fingerprint(loaded.entries.at(0));
  const int rc =
      run_tpsc("eval --corpus '" + spec.string() + "' --data '" TPSC_REALDATA_DIR "' --work '" +
                   (tmp.path / "work").string() + "' --trackers tpsc,pcl --keep-frames",
               log);
  const std::string text = read_text(log);
  EXPECT_EQ(rc, 1) << text;
  EXPECT_NE(text.find("eval: box_plain: tpsc: "), std::string::npos) << text;
  EXPECT_NE(text.find("eval: box_plain: pcl: "), std::string::npos) << text;
}

}  // namespace
