#include "tpsc/filter/node_support.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <stdexcept>
#include <utility>

namespace tpsc::filter {

using sdk::ParamSpec;

std::vector<ParamSpec> start_pose_params(bool detection) {
  ParamSpec init =
      detection ? ParamSpec::string("init", "auto",
                                    "initial pose: 'pose' (initial_pose), 'groundtruth' (first "
                                    "valid GT pose plus init_offset), 'detect' (the detector's "
                                    "best hypotheses, docs/detection.md) or 'auto' (the ground "
                                    "truth on frames that have one, else 'detect')")
                      .one_of({"pose", "groundtruth", "detect", "auto"})
                : ParamSpec::string("init", "groundtruth",
                                    "initial pose: 'pose' (initial_pose) or 'groundtruth' (first "
                                    "valid GT pose plus init_offset)")
                      .one_of({"pose", "groundtruth"});
  return {
      std::move(init),
      ParamSpec::list("initial_pose", {0, 0, 0, 0, 0, 0}, "x y z [m] roll pitch yaw [rad]").size(6),
      ParamSpec::list("init_offset", {0, 0, 0, 0, 0, 0},
                      "added to the ground-truth start: dx dy dz [m, world] droll dpitch dyaw "
                      "[rad, object frame]")
          .size(6),
  };
}

std::vector<ParamSpec> filter_params(const FilterSchemaOptions& s) {
  const FilterOptions d;
  const double kmax = s.max_particles;
  std::vector<ParamSpec> p = {
      ParamSpec::component("likelihood", "likelihood", s.default_likelihood,
                           s.likelihood_description),
      ParamSpec::integer("particles", d.particles, "fixed particle count K (no adaptation)")
          .range(1, kmax),
      ParamSpec::boolean("adapt_particles", d.adapt_particles,
                         "K = min + (max - min) * free_dof / 6 (method.md §5.4)"),
      ParamSpec::integer("min_particles", d.min_particles, "lower bound of adapted K")
          .range(1, kmax),
      ParamSpec::integer("max_particles", d.max_particles, "upper bound of adapted K")
          .range(1, kmax),
      ParamSpec::boolean("kld", d.kld,
                         "KLD sampling (Fox 2003) between min and max particles" + s.kld_note),
      ParamSpec::real("kld_bin_t", d.kld_bin_t, "KLD bin size, translation [m]").range(1e-5, 1),
      ParamSpec::real("kld_bin_r", d.kld_bin_r, "KLD bin size, rotation [rad]").range(1e-4, 3.2),
      ParamSpec::real("kld_epsilon", d.kld_epsilon, "KLD error bound epsilon").range(1e-4, 1),
      ParamSpec::real("kld_delta", d.kld_delta, "KLD: bound holds with probability 1 - delta")
          .range(1e-6, 0.5),
      ParamSpec::real("noise_t", d.noise_t, "process noise w_def, translation [m/frame, 1 sigma]")
          .range(0, 1),
      ParamSpec::real("noise_r", d.noise_r, "process noise w_def, rotation [rad/frame, 1 sigma]")
          .range(0, 3.2),
      ParamSpec::real("velocity", d.velocity,
                      "(beyond) constant-velocity drift gain: 0 = Brownian motion (paper), 1 = "
                      "move particles by the smoothed last estimate motion")
          .range(0, 1.5),
      ParamSpec::string("motion", d.motion,
                        "'fixed': w_def = noise_t/noise_r for every particle (the paper); "
                        "'adaptive': w_def follows the innovation, with stop/free/wide particle "
                        "shares, refinement passes and a widening search while lost "
                        "(docs/filter.md \"Motion\")")
          .one_of({"fixed", "adaptive"}),
      ParamSpec::real("noise_t_max", d.noise_t_max, "adaptive: ceiling of w_def, translation [m]")
          .range(0, 1),
      ParamSpec::real("noise_r_max", d.noise_r_max, "adaptive: ceiling of w_def, rotation [rad]")
          .range(0, 3.2),
      ParamSpec::real("innovation_gain", d.innovation_gain,
                      "adaptive: w_def = noise + gain * innovation (estimate minus prediction)")
          .range(0, 10),
      ParamSpec::real("stop_share", d.stop_share,
                      "adaptive: share of particles predicted without the drift")
          .range(0, 1),
      ParamSpec::real("free_share", d.free_share,
                      "adaptive: share predicted without the constraints (they may stop holding)")
          .range(0, 1),
      ParamSpec::real("wide_share", d.wide_share,
                      "adaptive: share with wide_gain x w_def (sudden moves)")
          .range(0, 1),
      ParamSpec::real("wide_gain", d.wide_gain, "adaptive: noise multiplier of the wide share")
          .range(1, 100),
      ParamSpec::integer("refine_passes", d.refine_passes,
                         "adaptive: extra passes (resample, finer noise, weigh) when the best "
                         "distance rises above its running level")
          .range(0, 8),
      ParamSpec::real("refine_rise", d.refine_rise,
                      "adaptive: a frame whose best distance rose this much above its running "
                      "level gets the refinement passes")
          .range(0, 1),
      ParamSpec::real("refine_scale", d.refine_scale,
                      "adaptive: the refinement passes' noise, times the frame's w_def")
          .range(0.01, 1),
      ParamSpec::real("lost_wide_share", d.lost_wide_share,
                      "adaptive: wide share while lost (started from the last good pose)")
          .range(0, 1),
      ParamSpec::real("search_t", d.search_t, "adaptive: first lost frame's search spread [m]")
          .range(0, 2),
      ParamSpec::real("search_t_max", d.search_t_max, "adaptive: largest search spread [m]")
          .range(0, 2),
      ParamSpec::real("search_r", d.search_r, "adaptive: first lost frame's search spread [rad]")
          .range(0, 3.2),
      ParamSpec::real("search_r_max", d.search_r_max, "adaptive: largest search spread [rad]")
          .range(0, 3.2),
      ParamSpec::real("search_growth", d.search_growth,
                      "adaptive: the search spread's growth per lost frame")
          .range(1, 10),
      ParamSpec::real("init_spread_t", d.init_spread_t, "initial particle spread [m, 1 sigma]")
          .range(0, 1),
      ParamSpec::real("init_spread_r", d.init_spread_r, "initial particle spread [rad, 1 sigma]")
          .range(0, 3.2),
      ParamSpec::real("degraded_likelihood", d.degraded_likelihood,
                      "best likelihood below this: degraded")
          .range(0, 1),
      ParamSpec::real("lost_likelihood", d.lost_likelihood, "best likelihood below this: lost")
          .range(0, 1),
      ParamSpec::real("degraded_ess", d.degraded_ess, "ESS / K below this: degraded").range(0, 1),
      ParamSpec::real("lost_ess", d.lost_ess, "ESS / K below this: lost").range(0, 1),
      ParamSpec::real("degraded_rise", d.degraded_rise,
                      "best distance D above its running level by more than this: degraded "
                      "(0 = off)")
          .range(0, 1),
      ParamSpec::real("lost_rise", d.lost_rise,
                      "best distance D above its running level by more than this: lost (0 = off)")
          .range(0, 1),
      ParamSpec::real("reference_rate", d.reference_rate,
                      "update of the best distance's running level per tracking frame")
          .range(0, 1),
      ParamSpec::boolean("adapt_color", d.adapt_color,
                         "raise alpha_c, noise and K while degraded/lost, decay after recovery"),
      ParamSpec::real("color_max", d.color_max, "alpha_c ceiling while recovering").range(0, 1),
      ParamSpec::real("color_step", d.color_step, "alpha_c increase per bad frame").range(0, 1),
      ParamSpec::real("color_decay", d.color_decay, "alpha_c decrease per good frame").range(0, 1),
      ParamSpec::real("noise_gain_max", d.noise_gain_max, "noise multiplier ceiling").range(1, 100),
      ParamSpec::real("particle_gain_max", d.particle_gain_max, "particle multiplier ceiling")
          .range(1, 100),
      ParamSpec::integer("recovery_frames", d.recovery_frames,
                         "tracking frames in a row before the adaptation decays")
          .range(1, 1000),
  };
  const std::vector<ParamSpec> start = start_pose_params(true);
  p.insert(p.end(), start.begin(), start.end());
  const std::vector<ParamSpec> detect = detection_params();
  p.insert(p.end(), detect.begin(), detect.end());
  return p;
}

std::vector<ParamSpec> detection_params() {
  return {
      ParamSpec::component("detector", "pose_detector", "tpsc.pose_detector.cascade",
                           "global pose detector for init: detect / auto and the restart after "
                           "redetect_after lost frames (a type name or {type, params})"),
      ParamSpec::integer("detect_top", 5, "hypotheses of the detector that seed the particles")
          .range(1, 100),
      ParamSpec::integer("redetect_after", 15,
                         "lost frames in a row after which the detector looks for the object in "
                         "the whole frame and the track restarts from what it finds (0 = never)")
          .range(0, 1000000),
      ParamSpec::real("redetect_after_s", 0.5,
                      "or: lost, this long [s] after the last estimate that was not lost (a gap "
                      "in the frames counts)")
          .range(0, 1e6),
  };
}

std::vector<sdk::PortSpec> filter_inputs() {
  return {
      sdk::port<sdk::PointCloud>("cloud", "preprocessed scene cloud, world frame"),
      sdk::port<sdk::ObjectModel>("model", "tracked object model"),
      sdk::port<sdk::ConstraintSet>("constraints",
                                    "projection and noise bases (unconstrained "
                                    "when absent)",
                                    true),
      sdk::port<sdk::PrimitiveSet>("primitives",
                                   "scene primitives (the support plane), for the detector", true),
      sdk::port<sdk::GroundTruth>("groundtruth", "only for init: groundtruth / auto", true),
  };
}

std::vector<sdk::PortSpec> filter_outputs() {
  return {sdk::port<sdk::Estimate>("estimate", "pose estimate and filter state")};
}

FilterOptions options_from_params(const sdk::Params& p, std::uint64_t seed,
                                  const std::string& node) {
  FilterOptions o;
  o.seed = seed;
  o.particles = static_cast<int>(p.get_int("particles"));
  o.adapt_particles = p.get_bool("adapt_particles");
  o.min_particles = static_cast<int>(p.get_int("min_particles"));
  o.max_particles = static_cast<int>(p.get_int("max_particles"));
  o.kld = p.get_bool("kld");
  o.kld_bin_t = p.get_double("kld_bin_t");
  o.kld_bin_r = p.get_double("kld_bin_r");
  o.kld_epsilon = p.get_double("kld_epsilon");
  o.kld_delta = p.get_double("kld_delta");
  o.noise_t = p.get_double("noise_t");
  o.noise_r = p.get_double("noise_r");
  o.velocity = p.get_double("velocity");
  o.motion = p.get_string("motion");
  o.noise_t_max = p.get_double("noise_t_max");
  o.noise_r_max = p.get_double("noise_r_max");
  o.innovation_gain = p.get_double("innovation_gain");
  o.stop_share = p.get_double("stop_share");
  o.free_share = p.get_double("free_share");
  o.wide_share = p.get_double("wide_share");
  o.wide_gain = p.get_double("wide_gain");
  o.refine_passes = static_cast<int>(p.get_int("refine_passes"));
  o.refine_rise = p.get_double("refine_rise");
  o.refine_scale = p.get_double("refine_scale");
  o.lost_wide_share = p.get_double("lost_wide_share");
  o.search_t = p.get_double("search_t");
  o.search_t_max = p.get_double("search_t_max");
  o.search_r = p.get_double("search_r");
  o.search_r_max = p.get_double("search_r_max");
  o.search_growth = p.get_double("search_growth");
  o.degraded_rise = p.get_double("degraded_rise");
  o.lost_rise = p.get_double("lost_rise");
  o.reference_rate = p.get_double("reference_rate");
  o.init_spread_t = p.get_double("init_spread_t");
  o.init_spread_r = p.get_double("init_spread_r");
  o.degraded_likelihood = p.get_double("degraded_likelihood");
  o.lost_likelihood = p.get_double("lost_likelihood");
  o.degraded_ess = p.get_double("degraded_ess");
  o.lost_ess = p.get_double("lost_ess");
  o.adapt_color = p.get_bool("adapt_color");
  o.color_max = p.get_double("color_max");
  o.color_step = p.get_double("color_step");
  o.color_decay = p.get_double("color_decay");
  o.noise_gain_max = p.get_double("noise_gain_max");
  o.particle_gain_max = p.get_double("particle_gain_max");
  o.recovery_frames = static_cast<int>(p.get_int("recovery_frames"));
  check_filter_params(p);
  return o;
}

void check_filter_params(const sdk::Params& p) {
  auto order = [&p](const std::string& lo, const std::string& hi) {
    const double a = p.get_double(lo), b = p.get_double(hi);
    if (a <= b) return;
    char text[256];
    std::snprintf(text, sizeof text, "%s (%g) must be <= %s (%g)", lo.c_str(), a, hi.c_str(), b);
    throw sdk::ParamError({lo, hi}, text);
  };
  order("min_particles", "max_particles");
  if (p.get_double("lost_rise") > 0) order("degraded_rise", "lost_rise");
  order("search_t", "search_t_max");
  order("search_r", "search_r_max");
  order("lost_likelihood", "degraded_likelihood");
}

StartPose::StartPose(const sdk::Params& p, std::string node,
                     std::function<void(sdk::LogLevel, const std::string&)> log)
    : node_(std::move(node)), log_(std::move(log)), mode_(p.get_string("init")) {
  const auto& ip = p.get_list("initial_pose");
  const auto& off = p.get_list("init_offset");
  for (int i = 0; i < 6; ++i) {
    initial_pose_[i] = ip[i];
    init_offset_[i] = off[i];
  }
}

bool StartPose::detects(const sdk::FrameIO& io) const {
  if (mode_ == "detect") return true;
  if (mode_ != "auto") return false;
  auto gt = io.input<sdk::GroundTruth>("groundtruth");
  return !gt || !gt->valid;
}

std::optional<sdk::Pose> StartPose::at(const sdk::FrameIO& io) {
  sdk::Pose start;
  if (detects(io)) return std::nullopt;
  if (mode_ == "groundtruth" || mode_ == "auto") {
    auto gt = io.input<sdk::GroundTruth>("groundtruth");
    if (!gt || !gt->valid) {
      if (!warned_)
        log_(sdk::LogLevel::Warn, node_ + ": init=groundtruth but frame " +
                                      std::to_string(io.index) +
                                      " has no valid ground truth; waiting");
      warned_ = true;
      return std::nullopt;
    }
    start = gt->world_from_object;
    const Eigen::Quaterniond q0(start.q[3], start.q[0], start.q[1], start.q[2]);
    const Eigen::Quaterniond q =
        (q0 * quat_from_rpy(init_offset_[3], init_offset_[4], init_offset_[5])).normalized();
    for (int k = 0; k < 3; ++k) start.t[k] += init_offset_[k];
    start.q = {q.x(), q.y(), q.z(), q.w()};
  } else {
    const Eigen::Quaterniond q =
        quat_from_rpy(initial_pose_[3], initial_pose_[4], initial_pose_[5]);
    start.t = {initial_pose_[0], initial_pose_[1], initial_pose_[2]};
    start.q = {q.x(), q.y(), q.z(), q.w()};
  }
  return start;
}

TrackDetection::TrackDetection(const sdk::Config& config) : node_(config.name), log_(config.log) {
  const sdk::Params& p = config.params;
  top_ = static_cast<int>(p.get_int("detect_top"));
  redetect_after_ = static_cast<int>(p.get_int("redetect_after"));
  redetect_after_s_ = p.get_double("redetect_after_s");
  if (config.components.count("detector"))
    detector_ = config.component<sdk::PoseDetector>("detector");
}

void TrackDetection::set_model(const sdk::ObjectModel& model) {
  if (detector_) detector_->set_model(model);
}

std::vector<sdk::Pose> TrackDetection::detect(const sdk::FrameIO& io, const char* why) {
  std::vector<sdk::Pose> poses;
  auto cloud = io.input<sdk::PointCloud>("cloud");
  if (!detector_) {
    if (!warned_)
      log_(sdk::LogLevel::Warn, node_ + ": no detector configured; cannot " + why + " the track");
    warned_ = true;
    return poses;
  }
  if (!cloud || cloud->empty()) return poses;
  auto primitives = io.input<sdk::PrimitiveSet>("primitives");
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<sdk::PoseHypothesis> hyps = detector_->detect(*cloud, primitives.get(), top_);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  ++calls_;
  ms_sum_ += ms;
  ms_max_ = std::max(ms_max_, ms);
  char text[200];
  if (hyps.empty()) {
    std::snprintf(text, sizeof text, "%s: frame %d: %s: no hypothesis (%.1f ms)", node_.c_str(),
                  io.index, why, ms);
  } else {
    ++found_;
    std::snprintf(text, sizeof text,
                  "%s: frame %d: %s: %zu hypotheses, best score %.3f (%s, %.1f ms)", node_.c_str(),
                  io.index, why, hyps.size(), hyps.front().score, hyps.front().cue.c_str(), ms);
  }
  log_(sdk::LogLevel::Info, text);
  for (const auto& h : hyps) poses.push_back(h.world_from_object);
  return poses;
}

void TrackDetection::report(sdk::Report& r) const {
  if (!detector_) return;
  r.set("detection.calls", calls_);
  r.set("detection.found", found_);
  r.set("detection.restarts", restarts_);
  if (calls_ > 0) {
    r.set("detection.ms_mean", ms_sum_ / calls_);
    r.set("detection.ms_max", ms_max_);
  }
}

void FilterStats::add(const sdk::Estimate& e, double predict_ms, double weight_ms,
                      double resample_ms, int passes) {
  ++frames_;
  if (passes > 1) ++refined_frames_;
  search_max_ = std::max(search_max_, e.search_radius);
  kmin_ = std::min(kmin_, e.particles);
  kmax_ = std::max(kmax_, e.particles);
  ksum_ += e.particles;
  ++states_[static_cast<int>(e.state)];
  predict_ms_ += predict_ms;
  weight_ms_ += weight_ms;
  resample_ms_ += resample_ms;
  color_max_seen_ = std::max(color_max_seen_, e.color_weight);
}

void FilterStats::report(sdk::Report& r) const {
  r.set("frames", frames_);
  if (frames_ == 0) return;
  r.set("particles.min", kmin_);
  r.set("particles.avg", ksum_ / frames_);
  r.set("particles.max", kmax_);
  r.set("states.tracking", states_[0]);
  r.set("states.degraded", states_[1]);
  r.set("states.lost", states_[2]);
  r.set("ms.predict", predict_ms_ / frames_);
  r.set("ms.weight", weight_ms_ / frames_);
  r.set("ms.resample", resample_ms_ / frames_);
  r.set("color_weight_max", color_max_seen_);
  r.set("refined_frames", refined_frames_);
  r.set("max_search_radius", search_max_);
}

}  // namespace tpsc::filter
