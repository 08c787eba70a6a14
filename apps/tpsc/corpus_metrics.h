// The per-run robustness metrics of `tpsc eval --corpus` (docs/robustness.md), computed from the
// per-frame rows the evaluation sink writes (<out>/evaluation/errors.csv). No framework: the
// metrics' unit tests compile this file alone.
#pragma once

#include <string>
#include <vector>

namespace tpsc::cli::corpus {

// Thresholds of the state metrics [mm, deg].
inline constexpr double kWrongTrackingMm = 10.0, kWrongTrackingDeg = 5.0;  // "tracking" but off
inline constexpr double kFalseAlarmMm = 5.0, kFalseAlarmDeg = 2.0;  // "lost"/"degraded" but on
// A jump is recovered at the first frame starting this many consecutive tracked frames.
inline constexpr int kRecoveryRun = 3;

// One row of errors.csv: a frame with an estimate and a valid ground truth.
struct ScoredFrame {
  int frame = 0;  // the pipeline's frame index
  double stamp = 0;
  double et_mm = 0, er_deg = 0;  // error norms after the symmetry removal
  bool tracked = false;          // the evaluation's: < 2 cm and < 10 deg
  std::string state;             // tracking | degraded | lost
};

// Reads errors.csv by its header's column names; false with a one-line error naming the file
// and line.
bool read_errors_csv(const std::string& path, std::vector<ScoredFrame>& out, std::string& error);

// The recording's frame number of a scored frame: stamp * rate, rounded. A sequence's frame i
// is stamped i / rate, and a dropped frame takes its number with it, so event frame numbers
// (events.yaml) stay right after drops, where the pipeline's own index runs behind.
int recording_frame(const ScoredFrame& f, double rate_hz);

// Frames from `jump_frame` until the first scored frame at or after it that starts kRecoveryRun
// consecutive tracked scored frames: 0 when the tracker never let go. -1 when no frame does
// ("never"); -2 when fewer than kRecoveryRun scored frames follow the jump (not scored).
int recovery_frames(const std::vector<ScoredFrame>& frames, double rate_hz, int jump_frame);
inline constexpr int kNeverRecovered = -1, kJumpNotScored = -2;

// Frame counts behind the tracked share, state precision and false alarms; additive over runs.
struct StateCounts {
  int frames = 0;          // scored frames
  int tracked = 0;         // the evaluation's tracked
  int tracking = 0;        // labelled `tracking`
  int tracking_wrong = 0;  // labelled `tracking` with an error > 10 mm or > 5 deg
  int flagged = 0;         // labelled `degraded` or `lost`
  int false_alarms = 0;    // flagged with an error <= 5 mm and <= 2 deg

  StateCounts& operator+=(const StateCounts& o);
  double tracked_share() const;         // tracked / frames (NaN without frames)
  double wrong_tracking_share() const;  // tracking_wrong / tracking (0 without `tracking`)
  double false_alarm_share() const;     // false_alarms / frames (NaN without frames)
};
StateCounts count_states(const std::vector<ScoredFrame>& frames);

// The start without ground truth (tpsc eval --corpus --start detect): the scored frame
// `frame` (the pipeline's index) within kStartMm and kStartDeg. False when that frame has no
// estimate.
inline constexpr int kStartFrame = 5;
inline constexpr double kStartMm = 5.0, kStartDeg = 3.0;
bool started_within(const std::vector<ScoredFrame>& frames, int frame = kStartFrame);

// Median of the finite values (NaN when there is none).
double median(std::vector<double> v);

}  // namespace tpsc::cli::corpus
