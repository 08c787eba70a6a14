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

  // A new track (the filter's initialize()): alpha_c back to its base, gains 1, no velocity.
  // Returns the colour weight to hand to the likelihood.
  double restart();

  // K for this frame: `requested` (target_particles or kld_particles) times the particle gain of
  // the recovery adaptation, rounded, at least 1.
  int particle_count(int requested) const;
  // Process noise w_def (noise_t, noise_r) times the noise gain of the recovery adaptation.
  double noise_t() const { return opt_.noise_t * noise_gain_; }
  double noise_r() const { return opt_.noise_r * noise_gain_; }
  // (beyond) Constant-velocity drift for this frame's prediction: `velocity` times the smoothed
  // frame-to-frame motion of the estimate, as a translation `t` and a world-frame rotation `q`
  // (x y z w). drifts() is false for velocity 0 (then t = 0 and q = identity).
  bool drifts() const { return opt_.velocity > 0.0; }
  void drift(double t[3], double q[4]) const;

  // Tracking state: lost without a weighted cloud, or when the best log-likelihood is below
  // log(lost_likelihood), or ESS/K below lost_ess; degraded below log(degraded_likelihood) or
  // degraded_ess; tracking otherwise.
  sdk::TrackState classify(bool weighted, double log_best, double ess_fraction) const;

  // Ends the frame: the estimate (the weight it was evaluated with, its state), then the
  // velocity from the previous estimate (reset while lost) and the recovery adaptation for the
  // next frame, which hands the new colour weight to `likelihood` (adapt_color only).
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

 private:
  void update_velocity(const sdk::Estimate& e);

  FilterOptions opt_;
  // Recovery adaptation.
  double alpha_base_ = 0.0, alpha_c_ = 0.0;
  double noise_gain_ = 1.0, particle_gain_ = 1.0;
  int good_streak_ = 0;  // tracking frames in a row
  // Velocity model.
  bool have_prev_ = false;
  sdk::Pose prev_;
  double vel_t_[3] = {0, 0, 0};
  double vel_r_[3] = {0, 0, 0};  // world-frame rotation vector per frame
};

}  // namespace tpsc::filter
