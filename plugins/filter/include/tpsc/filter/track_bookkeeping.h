// The particle filter's host-side bookkeeping between frames (method.md §5.5-5.6, docs/filter.md
// steps 4-6): the track state from the best likelihood and the ESS, the recovery adaptation
// (colour weight, noise gain, particle gain), and the estimate's velocity for the (beyond)
// constant-velocity drift. It never touches a particle: filter::ParticleFilter (CPU) and
// cuda_plugin::CudaParticleFilter (GPU) both call it with what their particle stages measured,
// so that the two filters take the same decisions from the same numbers, with one definition.
#pragma once

#include <functional>
#include <limits>

#include "tpsc/filter/filter_options.h"
#include "tpsc/sdk/motion.h"
#include "tpsc/sdk/types.h"

namespace tpsc::filter {

// What the particle stages of one frame measured.
struct FrameMeasurement {
  sdk::Pose mean;                    // the weighted mean pose: the estimate
  int particles = 0;                 // K of this frame
  double effective_sample_size = 0;  // 1 / sum w_i^2
  // A likelihood was evaluated and its best value is finite; false for a null, empty or
  // all-non-finite cloud (the weights stayed uniform).
  bool weighted = false;
  double log_best = -std::numeric_limits<double>::infinity();  // max log-likelihood
  double best_distance = 1.0;                                  // D of the best particle
  int passes = 1;               // weightings this frame: 1 + refinement passes
  double first_distance = 1.0;  // D of the best particle of the first weighting
};

// Hands a colour weight to the filter's likelihood and returns the weight it took (the model
// clamps it; models without colour keep 0).
using ColorWeightSink = std::function<double(double requested)>;

class TrackBookkeeping {
 public:
  TrackBookkeeping() = default;
  // `color_weight`: the likelihood's configured alpha_c, the floor the adaptation decays back to.
  // Throws std::invalid_argument on particle counts the filter cannot honour (particles < 1, or
  // not 1 <= min_particles <= max_particles).
  TrackBookkeeping(const FilterOptions& options, double color_weight);

  // A new track (the filter's initialize()): alpha_c back to its base, gains 1, no velocity, no
  // reference level. Returns the colour weight to hand to the likelihood.
  double restart();

  // K for this frame: `requested` (target_particles or kld_particles) times the particle gain of
  // the recovery adaptation, rounded, at least 1.
  int particle_count(int requested) const;
  // Process noise w_def of this frame: noise_t / noise_r times the noise gain of the recovery
  // adaptation, and with motion "adaptive" widened by the innovation (up to noise_t_max/r_max).
  double noise_t() const;
  double noise_r() const;

  // The motion of this frame's prediction (sdk/motion.h) under the solver's subspace `sub`, for
  // a frame stamped `stamp`: the drift is `velocity` times the estimate's smoothed velocity over
  // the time since the last estimate; "adaptive" adds the stop/free/wide shares and, while lost,
  // the widening search from the anchor (the last good pose moved along its velocity).
  sdk::motion::Step motion(const sdk::Subspace& sub, double stamp) const;
  // Refinement pass `pass` (1, 2, ...) of a frame whose first prediction was `first` and whose
  // weightings so far measured `m`: no drift, refine_scale x the noise; when the first weighting
  // found nothing like the object (its best distance rose lost_rise above the running level: a
  // sudden move), pass 1 is a search first (the lost search's share and spread around the
  // particles), then the passes refine.
  sdk::motion::Step refinement(const sdk::motion::Step& first, const FrameMeasurement& m,
                               int pass) const;
  // Whether a weighted frame measured `m` gets another refinement pass (motion "adaptive"): up to
  // refine_passes while its best distance is above the running level, two more after a search.
  bool wants_refinement(const FrameMeasurement& m, int passes_done) const;

  // Tracking state of a frame (see docs/filter.md "State"): lost without a weighted cloud, or
  // when the best likelihood is below lost_likelihood, or ESS/K below lost_ess, or the best
  // distance rose lost_rise above its running level; degraded likewise with the degraded_*
  // thresholds; tracking otherwise.
  sdk::TrackState classify(const FrameMeasurement& m) const;

  // Ends the frame: the estimate (the weight it was evaluated with, its state, its velocity and
  // the next search radius), then the velocity, innovation and reference level from it, and the
  // recovery adaptation for the next frame, which hands the new colour weight to `likelihood`
  // (adapt_color only).
  sdk::Estimate conclude(int frame, double stamp, const FrameMeasurement& m, int free_dof,
                         const sdk::ConstraintSet* constraints, const ColorWeightSink& likelihood);

  // The recovery adaptation alone (method.md §5.6, adapt_color): every degraded/lost frame raises
  // alpha_c by color_step up to max(color_max, base), the noise gain by noise_gain_step up to
  // noise_gain_max and the particle gain by 0.25 up to particle_gain_max; from the
  // recovery_frames-th tracking frame in a row on, each tracking frame lowers them by color_decay,
  // noise_gain_step and 0.25, down to the base and 1. A likelihood that takes less colour than
  // the base lowers the base. No-op (the likelihood is not called) with adapt_color off.
  void adapt(sdk::TrackState state, const ColorWeightSink& likelihood);

  double color_weight() const { return alpha_c_; }
  double base_color_weight() const { return alpha_base_; }
  double noise_gain() const { return noise_gain_; }
  double particle_gain() const { return particle_gain_; }
  int lost_frames() const { return lost_frames_; }
  double reference_distance() const { return ref_distance_; }

 private:
  bool adaptive() const { return opt_.motion == "adaptive"; }
  bool found_nothing(double distance) const;  // the first weighting's sudden-move test
  void anchor(double stamp, double t[3], double q[4]) const;  // the search's centre while lost
  // w_def from its floor: times the noise gain ("fixed"), or widened by the innovation up to the
  // ceiling ("adaptive").
  double spread(double floor, double ceiling, double innovation) const;
  double elapsed(double stamp) const;  // since the last estimate, s (a frame when unknown)
  void drift_over(double dt, double t[3], double q[4]) const;
  void update_motion(const sdk::Estimate& e);
  void update_reference(const sdk::Estimate& e, double best_distance);
  double search_radius(const sdk::Estimate& e) const;

  FilterOptions opt_;
  // Recovery adaptation.
  double alpha_base_ = 0.0, alpha_c_ = 0.0;
  double noise_gain_ = 1.0, particle_gain_ = 1.0;
  int good_streak_ = 0;  // tracking frames in a row
  // Velocity model (per second, world frame) and the innovation (per frame, smoothed peak).
  bool have_prev_ = false;
  bool prev_tracking_ = false;  // the previous estimate was `tracking`
  sdk::Pose prev_;
  double prev_stamp_ = 0.0;
  double frame_dt_ = 1.0 / 30.0;  // the last frame interval
  double vel_t_[3] = {0, 0, 0};
  double vel_r_[3] = {0, 0, 0};  // world-frame rotation vector per second
  bool have_velocity_ = false;   // vel_t_/vel_r_ hold a measured motion (not the reset's zero)
  double innov_t_ = 0.0, innov_r_ = 0.0;
  // State reference and the search while lost.
  bool have_ref_ = false;
  double ref_distance_ = 0.0;  // running level of the best distance while tracking
  int lost_frames_ = 0;
  bool have_good_ = false;
  sdk::Pose good_;  // the last tracking estimate
  double good_stamp_ = 0.0;
  double good_vel_t_[3] = {0, 0, 0};
};

}  // namespace tpsc::filter
