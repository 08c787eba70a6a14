// What every particle-filter node with the parameters of `tpsc.filter.particle` shares (the CPU
// node in plugins/filter and the CUDA node in plugins/cuda): the schema, reading it into
// FilterOptions, the start pose, and the statistics reported at the end of a run.
#pragma once

#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "tpsc/filter/particle_filter.h"
#include "tpsc/sdk/component.h"
#include "tpsc/sdk/pose_detector.h"

namespace tpsc::filter {

struct FilterSchemaOptions {
  std::string default_likelihood = "tpsc.likelihood.point";
  std::string likelihood_description = "likelihood model (a type name or {type, params})";
  double max_particles = 1e6;  // upper bound of every particle-count parameter
  std::string kld_note;        // appended to the kld parameter's description
};

// The parameters of tpsc.filter.particle (defaults from FilterOptions).
std::vector<sdk::ParamSpec> filter_params(const FilterSchemaOptions& schema = {});
// Its ports: cloud, model, optional constraints, primitives and groundtruth in; estimate out.
std::vector<sdk::PortSpec> filter_inputs();
std::vector<sdk::PortSpec> filter_outputs();

// The rules between filter_params() (min_particles <= max_particles, search_t <= search_t_max,
// ...): the nodes' ComponentInfo::check, so that `tpsc validate` catches them. Throws
// sdk::ParamError.
void check_filter_params(const sdk::Params& params);

// FilterOptions from validated parameters; throws sdk::ParamError when check_filter_params()
// fails.
FilterOptions options_from_params(const sdk::Params& params, std::uint64_t seed,
                                  const std::string& node);

// The start-pose parameters (init, initial_pose, init_offset), part of filter_params(); for
// other trackers with the same ports (plugins/pcl_tracker) without `detection`: init is then
// 'pose' or 'groundtruth' only. With it, also 'detect' and 'auto' (TrackDetection).
std::vector<sdk::ParamSpec> start_pose_params(bool detection = false);

// The detector parameters of filter_params(): detector, detect_top, redetect_after(_s).
std::vector<sdk::ParamSpec> detection_params();

// The start pose (params init, initial_pose, init_offset).
class StartPose {
 public:
  StartPose(const sdk::Params& params, std::string node,
            std::function<void(sdk::LogLevel, const std::string&)> log);
  // The pose to initialize from on this frame; nullopt while init=groundtruth has no valid
  // ground truth yet (warned once), and whenever the start is the detector's (detects()).
  std::optional<sdk::Pose> at(const sdk::FrameIO& io);
  // True when this frame's start comes from the global detector: init 'detect', or 'auto'
  // without a valid ground truth on the frame.
  bool detects(const sdk::FrameIO& io) const;

 private:
  std::string node_;
  std::function<void(sdk::LogLevel, const std::string&)> log_;
  std::string mode_;
  double initial_pose_[6] = {};
  double init_offset_[6] = {};
  bool warned_ = false;
};

// The filter's global pose detector (docs/detection.md): the start of init 'detect' (and 'auto'
// without ground truth), and the restart of a track lost for `redetect_after` frames in a row or
// `redetect_after_s` seconds.
class TrackDetection {
 public:
  // Reads detector (absent: no detection), detect_top and redetect_after(_s) from `config`.
  explicit TrackDetection(const sdk::Config& config);
  void set_model(const sdk::ObjectModel& model);
  // A restart is due on a frame stamped `stamp` after `lost_frames` lost estimates in a row:
  // redetect_after of them, or redetect_after_s seconds since the last estimate that was not
  // lost (frames that never came, a gap in the stamps, count as lost time).
  bool restart_due(int lost_frames, double stamp) const {
    if (!detector_ || redetect_after_ <= 0 || lost_frames <= 0) return false;
    return lost_frames >= redetect_after_ ||
           (have_good_ && stamp - last_good_stamp_ >= redetect_after_s_);
  }
  // Every estimate the filter outputs: the last pose (a restart's extra seed) and the time since
  // the last one that was not lost.
  void observe(const sdk::Estimate& e) {
    last_pose_ = e.world_from_object;
    if (e.state == sdk::TrackState::Lost) return;
    have_good_ = true;
    last_good_stamp_ = e.stamp;
  }
  // The poses of the best detect_top hypotheses in this frame's `cloud`, best first (none
  // without a detector or a cloud); `why` names the occasion in the log ("start", "restart").
  std::vector<sdk::Pose> detect(const sdk::FrameIO& io, const char* why);
  // detection.calls, .found, .restarts, .ms_mean, .ms_max
  void report(sdk::Report& r) const;
  void count_restart() { ++restarts_; }
  const sdk::Pose& last_pose() const { return last_pose_; }

 private:
  std::string node_;
  std::function<void(sdk::LogLevel, const std::string&)> log_;
  std::shared_ptr<sdk::PoseDetector> detector_;
  int top_ = 5, redetect_after_ = 0;
  double redetect_after_s_ = 0.5;
  bool have_good_ = false;
  double last_good_stamp_ = 0.0;
  sdk::Pose last_pose_;
  int calls_ = 0, found_ = 0, restarts_ = 0;
  double ms_sum_ = 0, ms_max_ = 0;
  bool warned_ = false;
};

// This frame's start or restart of `filter` (a ParticleFilter or the CUDA filter: initialized(),
// initialize(seeds), lost_frames()). Not yet started: from the start pose, or from the detector's
// hypotheses (StartPose::detects); false while there is none (nothing to step this frame).
// Started and lost for redetect_after frames or redetect_after_s seconds: restarted from the
// detector's hypotheses and the last estimate (TrackDetection::observe), when the detector finds
// any.
template <class Filter>
bool start_or_restart(Filter& filter, StartPose& start, TrackDetection& detection,
                      const sdk::FrameIO& io) {
  if (!filter.initialized()) {
    if (start.detects(io)) {
      const std::vector<sdk::Pose> seeds = detection.detect(io, "start");
      if (seeds.empty()) return false;
      filter.initialize(seeds);
      return true;
    }
    const std::optional<sdk::Pose> pose = start.at(io);
    if (!pose) return false;
    filter.initialize(*pose);
    return true;
  }
  if (detection.restart_due(filter.lost_frames(), io.stamp)) {
    std::vector<sdk::Pose> seeds = detection.detect(io, "restart");
    if (!seeds.empty()) {
      seeds.push_back(detection.last_pose());
      filter.initialize(seeds);
      detection.count_restart();
    }
  }
  return true;
}

// Per-run statistics of the estimates and the stage timings, reported in finish().
class FilterStats {
 public:
  void add(const sdk::Estimate& e, double predict_ms, double weight_ms, double resample_ms,
           int passes);
  int frames() const { return frames_; }
  // frames, particles.*, states.*, ms.*, color_weight_max, refined_frames, max_search_radius
  void report(sdk::Report& r) const;

 private:
  int frames_ = 0;
  int kmin_ = std::numeric_limits<int>::max(), kmax_ = 0;
  double ksum_ = 0;
  int states_[3] = {0, 0, 0};
  double predict_ms_ = 0, weight_ms_ = 0, resample_ms_ = 0;
  double color_max_seen_ = 0;
  int refined_frames_ = 0;
  double search_max_ = 0;
};

}  // namespace tpsc::filter
