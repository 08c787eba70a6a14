// The particle filter's options (plugin parameters, method.md §5), shared by the CPU filter
// (filter::ParticleFilter), its host-side bookkeeping (filter::TrackBookkeeping) and the CUDA
// filter.
#pragma once

#include <cstdint>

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
  // Process noise w_def (per axis standard deviation, per frame), and the initial spread.
  double noise_t = 0.004;
  double noise_r = 0.03;
  // (beyond) Constant-velocity drift: each particle is moved by `velocity` times the smoothed
  // frame-to-frame motion of the estimate before the projection and the noise. 0 = the paper's
  // pure Brownian motion. Reset to zero while the track is lost.
  double velocity = 0.0;
  double init_spread_t = 0.005;
  double init_spread_r = 0.03;
  // Tracking state: best likelihood (exp(-D^2/sigma) of the best particle) and ESS (fraction
  // of K) thresholds.
  double degraded_likelihood = 1e-8;
  double lost_likelihood = 1e-20;
  double degraded_ess = 0.0;
  double lost_ess = 0.0;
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
