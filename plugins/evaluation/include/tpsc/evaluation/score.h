// Scoring math of method.md §9, shared by the `tpsc.sink.evaluation` sink and `tpsc score`.
#pragma once

#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "tpsc/sdk/types.h"

namespace tpsc::eval {

struct StampedPose {
  double stamp = 0.0;
  sdk::Pose pose;
};

// TUM trajectory files: "t tx ty tz qx qy qz qw" per line, '#' comments. Throws
// std::runtime_error "file:line: message" on malformed lines, non-finite numbers or zero
// quaternions. Quaternions are normalized on read.
std::vector<StampedPose> read_tum(const std::string& path);
// One line with fixed precision (stamp 6 decimals, translation 6, quaternion 8).
void write_tum_line(std::FILE* f, double stamp, const sdk::Pose& pose);
std::string tum_line(double stamp, const sdk::Pose& pose);

// Pairs of (gt, est) indices whose stamps differ by at most max_dt; each estimate is matched to
// the nearest ground-truth stamp, each ground truth used once at most. Both inputs may be in
// any order; the output follows the estimate order.
std::vector<std::pair<std::size_t, std::size_t>> associate(const std::vector<StampedPose>& gt,
                                                           const std::vector<StampedPose>& est,
                                                           double max_dt);

struct Symmetry {
  std::vector<sdk::Vec3> rotation_axes;     // object frame
  std::vector<sdk::Vec3> translation_axes;  // object frame
};

struct FrameError {
  double stamp = 0.0;
  double t[3] = {0, 0, 0};  // est - gt, world frame, metres (symmetric translation removed)
  double r[3] = {0, 0, 0};  // rotation vector of R_gt^T R_est, object frame, radians, with the
                            // rotation about the symmetry axes removed (swing part)
  double sym_r = 0.0;       // angle removed about symmetry axes, radians
  double sym_t = 0.0;       // translation removed along symmetry axes, metres
  double t_norm = 0.0;      // |t|
  double r_angle = 0.0;     // |r|
  bool tracked = false;     // t_norm < 2 cm and r_angle < 10 deg
};

constexpr double kTrackedTranslation = 0.02;
constexpr double kTrackedRotationDeg = 10.0;

FrameError frame_error(const sdk::Pose& gt, const sdk::Pose& est, const Symmetry& sym = {},
                       double stamp = 0.0);

struct Summary {
  int frames = 0;
  double rms_mm[3] = {0, 0, 0};   // x y z
  double rms_deg[3] = {0, 0, 0};  // roll pitch yaw
  double rms_deg_symmetry = 0.0;
  double rms_mm_symmetry = 0.0;
  double mean_t_mm = 0.0, max_t_mm = 0.0;
  double mean_r_deg = 0.0, max_r_deg = 0.0;
  double tracked_fraction = 0.0;
};
Summary summarize(const std::vector<FrameError>& errors);

// The summary of frames added one at a time, in constant memory (a sink of a run of any length).
class SummaryAccumulator {
 public:
  void add(const FrameError& e);
  Summary summary() const;

 private:
  int frames_ = 0, tracked_ = 0;
  double st_[3] = {0, 0, 0}, sr_[3] = {0, 0, 0}, ssr_ = 0, sst_ = 0;
  double sum_t_mm_ = 0, sum_r_deg_ = 0, max_t_mm_ = 0, max_r_deg_ = 0;
};

// Scores two trajectories: association, per-frame errors, summary.
struct ScoreResult {
  std::vector<FrameError> errors;
  Summary summary;
  std::size_t gt_poses = 0, est_poses = 0;
};
ScoreResult score(const std::vector<StampedPose>& gt, const std::vector<StampedPose>& est,
                  const Symmetry& sym = {}, double max_dt = 0.02);

// JSON object text for a summary ({"frames":..,"rms_mm":{"x":..},...}).
std::string summary_json(const Summary& s);
// Human-readable multi-line text.
std::string summary_text(const Summary& s);

}  // namespace tpsc::eval
