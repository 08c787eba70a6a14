// The particle filter's options (plugin parameters, method.md §5), shared by the CPU filter
// (filter::ParticleFilter), its host-side bookkeeping (filter::TrackBookkeeping) and the CUDA
// filter.
#pragma once

#include <cstdint>
#include <string>

namespace tpsc::filter {

struct FilterOptions {
  std::uint64_t seed = 1;
  // Particle count.
  int particles = 500;           // fixed K when no adaptation is on
  bool adapt_particles = false;  // K = min + (max - min) * free_dof / 6
  int min_particles = 150;
  int max_particles = 500;
  bool kld = false;          // KLD sampling (Fox 2003) between min and max
  double kld_bin_t = 0.005;  // bin size, metres
  double kld_bin_r = 0.05;   // bin size, radians (rotation vector components)
  double kld_epsilon = 0.05;
  double kld_delta = 0.01;
  // Process noise w_def (per axis standard deviation, per frame), and the initial spread. With
  // motion "adaptive" these are the floor of the spread the motion gives.
  double noise_t = 0.004;
  double noise_r = 0.03;
  // (beyond) Constant-velocity drift: each particle is moved by `velocity` times the estimate's
  // smoothed velocity over the time since the last frame (from the stamps) before the projection
  // and the noise. 0 = the paper's pure Brownian motion. Reset to zero while the track is lost.
  double velocity = 1.0;
  // (beyond) Motion model, docs/filter.md "Motion". "fixed": the paper's, w_def = noise_t/r and
  // every particle alike. "adaptive": w_def follows the innovation (how far the estimate landed
  // from its prediction), and small shares of the particles keep the other hypotheses alive
  // (stopped, unconstrained, a sudden move), with a refinement pass when the likelihood drops and
  // a widening search around the last good pose while lost.
  std::string motion = "adaptive";
  double noise_t_max = 0.03;     // ceiling of the adaptive spread [m]
  double noise_r_max = 0.25;     // [rad]
  double innovation_gain = 1.0;  // w_def = floor + gain * innovation (per frame)
  double stop_share = 0.2;       // share predicted without the drift, while it drifts
  double free_share = 0.1;       // share predicted without the constraints, while constrained
  double wide_share = 0.05;      // share with wide_gain x w_def while tracking
  double wide_gain = 4.0;
  int refine_passes = 1;        // extra passes (resample, finer noise, weigh) on a dropped frame:
  double refine_rise = 0.0175;  // one whose best distance rose this much above its level
  double refine_scale = 0.5;    // their noise, times the frame's w_def
  // The widening search while lost: the wide share grows to lost_wide_share, its spread from
  // search_t / search_r by search_growth per lost frame up to search_t_max / search_r_max.
  double lost_wide_share = 0.5;
  double search_t = 0.02, search_t_max = 0.2;
  double search_r = 0.15, search_r_max = 0.6;
  double search_growth = 1.25;
  double init_spread_t = 0.005;
  double init_spread_r = 0.03;
  // Tracking state: best likelihood (exp(-D^2/sigma) of the best particle) and ESS (fraction
  // of K) thresholds.
  double degraded_likelihood = 1e-8;
  double lost_likelihood = 1e-20;
  double degraded_ess = 0.0;
  double lost_ess = 0.0;
  // ... and the best distance D's rise above its running level while tracking (0 = off): a
  // pose that explains the scene clearly worse than the track did so far is not 'tracking'.
  double degraded_rise = 0.035;
  double lost_rise = 0.12;
  double reference_rate = 0.1;  // the running level's update per tracking frame (EMA)
  // Colour-weight adaptation (method.md §5.6, paper Fig. 7).
  bool adapt_color = true;
  double color_max = 0.6;       // alpha_c ceiling while recovering
  double color_step = 0.1;      // added per degraded/lost frame
  double color_decay = 0.05;    // removed per tracking frame once recovered, down to the base
  double noise_gain_max = 3.0;  // process-noise multiplier ceiling while recovering
  double noise_gain_step = 0.5;
  double particle_gain_max = 2.0;  // particle-count multiplier ceiling while recovering
  int recovery_frames = 3;         // tracking frames in a row before decaying back
};

}  // namespace tpsc::filter
