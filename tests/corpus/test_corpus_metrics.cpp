// The robustness metrics of `tpsc eval --corpus` (apps/tpsc/corpus_metrics.h) on hand-made runs.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "corpus_metrics.h"

namespace {
namespace corpus = tpsc::cli::corpus;
constexpr double kRate = 30.0;

// Frames 0..n-1 at 30 Hz, tracked where `pattern` has '1' (e.g. "1110011").
std::vector<corpus::ScoredFrame> run_of(const std::string& pattern) {
  std::vector<corpus::ScoredFrame> out;
  for (std::size_t i = 0; i < pattern.size(); ++i) {
    corpus::ScoredFrame f;
    f.frame = static_cast<int>(i);
    f.stamp = i / kRate;
    f.tracked = pattern[i] == '1';
    f.et_mm = f.tracked ? 1.0 : 50.0;
    f.er_deg = f.tracked ? 0.5 : 20.0;
    f.state = "tracking";
    out.push_back(f);
  }
  return out;
}

corpus::ScoredFrame frame(double et_mm, double er_deg, const std::string& state) {
  corpus::ScoredFrame f;
  f.et_mm = et_mm;
  f.er_deg = er_deg;
  f.state = state;
  f.tracked = et_mm < 20 && er_deg < 10;
  return f;
}

TEST(CorpusMetrics, RecoveryCountsFramesUntilTheFirstOfThreeConsecutiveTrackedFrames) {
  // Tracked 0-4, lost 5-7, tracked 8-9 (only two), lost 10, tracked from 11 on.
  const auto frames = run_of("11111000110111111");
  EXPECT_EQ(corpus::recovery_frames(frames, kRate, 5), 6);
}

TEST(CorpusMetrics, RecoveryIsZeroWhenTheTrackerNeverLetsGo) {
  EXPECT_EQ(corpus::recovery_frames(run_of("1111111111"), kRate, 4), 0);
}

TEST(CorpusMetrics, RecoveryIsNeverWhenNoThreeConsecutiveFramesAreTracked) {
  EXPECT_EQ(corpus::recovery_frames(run_of("11110110110110"), kRate, 4), corpus::kNeverRecovered);
}

TEST(CorpusMetrics, JumpWithFewerThanThreeFramesAfterItIsNotScored) {
  EXPECT_EQ(corpus::recovery_frames(run_of("1111111111"), kRate, 8), corpus::kJumpNotScored);
  EXPECT_EQ(corpus::recovery_frames(run_of("1111111111"), kRate, 7), 0);
}

TEST(CorpusMetrics, RecoveryCountsRecordedFramesAcrossDroppedFrames) {
  // Recorded frames 12 and 13 were dropped: the pipeline's index runs two behind the stamps.
  auto frames = run_of("1111111111000111");
  for (std::size_t i = 12; i < frames.size(); ++i) frames[i].stamp = (i + 2) / kRate;
  // Jump at recorded frame 10 (pipeline 10); tracked again from pipeline 13 = recorded 15.
  EXPECT_EQ(corpus::recording_frame(frames[13], kRate), 15);
  EXPECT_EQ(corpus::recovery_frames(frames, kRate, 10), 5);
}

TEST(CorpusMetrics, WrongTrackingIsTrackingFramesBeyond10mmOr5Degrees) {
  const std::vector<corpus::ScoredFrame> frames = {
      frame(1, 1, "tracking"),    frame(10, 5, "tracking"),   // at the limits: right
      frame(10.5, 1, "tracking"), frame(1, 5.5, "tracking"),  // beyond one of them: wrong
      frame(30, 30, "lost"),                                  // flagged frames do not count here
  };
  const corpus::StateCounts c = corpus::count_states(frames);
  EXPECT_EQ(c.frames, 5);
  EXPECT_EQ(c.tracking, 4);
  EXPECT_EQ(c.tracking_wrong, 2);
  EXPECT_DOUBLE_EQ(c.wrong_tracking_share(), 0.5);
}

TEST(CorpusMetrics, FalseAlarmsAreFlaggedFramesWithin5mmAnd2DegreesOverAllFrames) {
  const std::vector<corpus::ScoredFrame> frames = {
      frame(5, 2, "lost"),       frame(1, 1, "degraded"),  // flagged yet right: false alarms
      frame(5.5, 1, "degraded"), frame(1, 2.5, "lost"),    // flagged and off: right to flag
      frame(1, 1, "tracking"),
  };
  const corpus::StateCounts c = corpus::count_states(frames);
  EXPECT_EQ(c.flagged, 4);
  EXPECT_EQ(c.false_alarms, 2);
  EXPECT_DOUBLE_EQ(c.false_alarm_share(), 2.0 / 5.0);
  EXPECT_EQ(c.tracked, 5);
}

TEST(CorpusMetrics, CountsAddUpOverRuns) {
  corpus::StateCounts a = corpus::count_states({frame(1, 1, "tracking"), frame(50, 1, "lost")});
  a += corpus::count_states({frame(12, 1, "tracking")});
  EXPECT_EQ(a.frames, 3);
  EXPECT_EQ(a.tracked, 2);
  EXPECT_EQ(a.tracking_wrong, 1);
  EXPECT_DOUBLE_EQ(a.tracked_share(), 2.0 / 3.0);
}

TEST(CorpusMetrics, MedianSkipsNonFiniteValues) {
  EXPECT_DOUBLE_EQ(corpus::median({3, 1, std::nan(""), 2}), 2.0);
  EXPECT_DOUBLE_EQ(corpus::median({4, 1, 3, 2}), 2.5);
  EXPECT_TRUE(std::isnan(corpus::median({std::nan("")})));
}

TEST(CorpusMetrics, ErrorsCsvIsReadByColumnNameAndABadRowIsNamed) {
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("tpsc_corpus_errors_" + std::to_string(getpid()) + ".csv"))
                               .string();
  std::ofstream(path) << "frame,stamp,ex_mm,et_mm,er_deg,tracked,state,particles\n"
                         "0,0.000000,0.1,1.5,0.2,1,tracking,300\n"
                         "1,0.033333,0.1,25.0,0.2,0,lost,600\n";
  std::vector<corpus::ScoredFrame> rows;
  std::string error;
  ASSERT_TRUE(corpus::read_errors_csv(path, rows, error)) << error;
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].frame, 1);
  EXPECT_DOUBLE_EQ(rows[1].et_mm, 25.0);
  EXPECT_FALSE(rows[1].tracked);
  EXPECT_EQ(rows[1].state, "lost");

  std::ofstream(path, std::ios::app) << "2,0.066667,0.1,x,0.2,1,tracking,300\n";
  EXPECT_FALSE(corpus::read_errors_csv(path, rows, error));
  EXPECT_NE(error.find(path + ":4: malformed row"), std::string::npos) << error;

  std::ofstream(path) << "frame,stamp,tracked\n";
  EXPECT_FALSE(corpus::read_errors_csv(path, rows, error));
  EXPECT_NE(error.find("no column 'et_mm'"), std::string::npos) << error;
  std::filesystem::remove(path);
}

}  // namespace
