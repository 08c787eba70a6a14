// What every particle-filter node with the parameters of `tpsc.particle_filter` shares (the CPU
// node in plugins/filter and the CUDA node in plugins/cuda): the schema, reading it into
// FilterOptions, the start pose, and the statistics reported at the end of a run.
#pragma once

#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "tpsc/filter/particle_filter.h"
#include "tpsc/sdk/component.h"

namespace tpsc::filter {

struct FilterSchemaOptions {
  std::string likelihood_kind = "likelihood";  // ComponentKind name the likelihood must have
  std::string default_likelihood = "tpsc.likelihood.point";
  std::string likelihood_description = "likelihood model (a type name or {type, params})";
  double max_particles = 1e6;  // upper bound of every particle-count parameter
  std::string kld_note;        // appended to the kld parameter's description
};

// The parameters of tpsc.particle_filter (defaults from FilterOptions).
std::vector<sdk::ParamSpec> filter_params(const FilterSchemaOptions& schema = {});
// Its ports: cloud, model, optional constraints, optional groundtruth in; estimate out.
std::vector<sdk::PortSpec> filter_inputs();
std::vector<sdk::PortSpec> filter_outputs();

// FilterOptions from validated parameters; throws std::invalid_argument naming `node` for
// combinations the schema cannot check (min_particles > max_particles, ...).
FilterOptions options_from_params(const sdk::Params& params, std::uint64_t seed,
                                  const std::string& node);

// The start-pose parameters (init, initial_pose, init_offset), part of filter_params(); for
// other trackers with the same ports (plugins/pcl_tracker).
std::vector<sdk::ParamSpec> start_pose_params();

// The start pose (params init, initial_pose, init_offset).
class StartPose {
 public:
  StartPose(const sdk::Params& params, std::string node,
            std::function<void(sdk::LogLevel, const std::string&)> log);
  // The pose to initialize from on this frame; nullopt while init=groundtruth has no valid
  // ground truth yet (warned once).
  std::optional<sdk::Pose> at(const sdk::FrameIO& io);

 private:
  std::string node_;
  std::function<void(sdk::LogLevel, const std::string&)> log_;
  std::string mode_;
  double initial_pose_[6] = {};
  double init_offset_[6] = {};
  bool warned_ = false;
};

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
