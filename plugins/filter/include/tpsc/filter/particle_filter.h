// The adaptive particle filter of method.md §5 (Algorithm 1), without any framework dependency:
// the plugin `tpsc.particle_filter` is a thin wrapper, and tests drive this class directly with a
// real likelihood component or an analytic one.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tpsc/sdk/component.h"
#include "tpsc/sdk/types.h"

namespace tpsc::filter {

// ---- Building blocks (pure functions, unit-tested one by one) -------------------------------

// Normalizes log weights in place into probabilities (log-sum-exp). Non-finite entries count as
// weight 0; if every entry is non-finite the result is uniform. Returns log(sum exp(logw)) (or
// -inf when all were non-finite).
double normalize_log_weights(const std::vector<double>& logw, std::vector<double>& w);

// 1 / sum w_i^2 for normalized weights.
double effective_sample_size(const std::vector<double>& w);

// Systematic (low-variance) resampling: n indices into `w` (normalized), from one uniform draw
// u in [0, 1): positions (u + j) / n. Index i appears floor or ceil of n * w_i times.
void systematic_resample(const std::vector<double>& w, double u, std::size_t n,
                         std::vector<std::uint32_t>& out);

// Weighted average of unit quaternions (x y z w, float SoA as in ParticleSet) by the eigenvector
// method (Markley et al. 2007): the eigenvector of the largest eigenvalue of sum w_i q_i q_i^T.
// Insensitive to the sign of each q_i, hence to yaw wrap-around. Returned with w >= 0.
Eigen::Quaterniond average_quaternions(const float* q, const std::vector<double>& w);

// Inverse of the standard normal CDF (Acklam's rational approximation refined by one Halley
// step on erfc; |error| < 1e-12 on (0, 1)). normal_quantile(0.99) = 2.3263478740...
double normal_quantile(double p);

// Fox (2003) KLD bound: the number of samples such that, with probability 1 - delta, the K-L
// divergence between the sample-based maximum likelihood estimate and the true posterior over k
// occupied bins is below epsilon:
//   n = (k-1)/(2 eps) * (1 - 2/(9(k-1)) + sqrt(2/(9(k-1))) * z_{1-delta})^3,
// with z_{1-delta} the UPPER 1-delta quantile of N(0,1) (2.326 for delta = 0.01). PCL's
// KLDAdaptiveParticleFilterTracker instead feeds delta (0.99) to a routine that evaluates the
// normal CDF, i.e. uses z = Phi(0.99) = 0.839, and underestimates n. Returns 1 for k <= 1.
double kld_bound(int k, double epsilon, double delta);

// Euler angles (roll about x, pitch about y, yaw about z; R = Rz(yaw) Ry(pitch) Rx(roll)).
Eigen::Quaterniond quat_from_rpy(double roll, double pitch, double yaw);

// `scene` itself when all its points and normals are finite, else `buffer` filled with the
// finite points and their attributes (and the scene's frame, stamp and viewpoints).
const sdk::PointCloud* finite_points(const sdk::PointCloud& scene, sdk::PointCloud& buffer);

// ---- The filter -------------------------------------------------------------------------------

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

// The initial particle set around `pose` (init_spread_t/r, Philox draws keyed by the seed), of
// max_particles when K adapts, else `particles`: one definition for the CPU and CUDA filters.
void spread_initial_particles(const FilterOptions& opt, const sdk::Pose& pose,
                              sdk::ParticleSet& out);

struct FilterTimings {
  double predict_ms = 0, weight_ms = 0, resample_ms = 0;
};

class ParticleFilter {
 public:
  ParticleFilter(FilterOptions options, std::shared_ptr<sdk::LikelihoodModel> likelihood);

  void set_model(const sdk::ObjectModel& model);
  // Spreads the particles around `pose` (init_spread); the next step() starts from them.
  void initialize(const sdk::Pose& pose);
  bool initialized() const { return initialized_; }

  // One frame of Algorithm 1. `cloud` may be null or empty and `constraints` null
  // (unconstrained); then the filter predicts only and reports `lost`.
  sdk::Estimate step(int frame, double stamp, const sdk::PointCloud* cloud,
                     const sdk::ConstraintSet* constraints);

  const sdk::ParticleSet& particles() const { return particles_; }
  const std::vector<double>& weights() const { return weights_; }
  const FilterTimings& last_timings() const { return last_; }
  double color_weight() const { return alpha_c_; }
  double noise_gain() const { return noise_gain_; }
  const FilterOptions& options() const { return opt_; }

  // Exposed for tests: the count the particle adaptation asks for this frame.
  int target_particles(int free_dof) const;

 private:
  void resample_to(int frame, std::size_t n);
  void predict(int frame, const sdk::Subspace& sub);
  int kld_particles(int frame) const;
  void adapt(sdk::TrackState state);
  sdk::Pose mean_pose() const;

  FilterOptions opt_;
  std::shared_ptr<sdk::LikelihoodModel> likelihood_;
  bool initialized_ = false;
  sdk::ParticleSet particles_;
  std::vector<double> weights_;  // normalized, of particles_
  std::vector<double> logw_;
  std::vector<std::uint32_t> idx_;
  sdk::ParticleSet scratch_;
  sdk::PointCloud clean_;  // the cloud without non-finite points, when it had some
  sdk::LikelihoodModel::Result result_;
  // Adaptation state.
  double alpha_base_ = 0.0, alpha_c_ = 0.0;
  double noise_gain_ = 1.0, particle_gain_ = 1.0;
  int good_streak_ = 0;
  FilterTimings last_;
  // Velocity model state.
  bool have_prev_ = false;
  sdk::Pose prev_;
  double vel_t_[3] = {0, 0, 0};
  double vel_r_[3] = {0, 0, 0};  // world-frame rotation vector per frame
};

}  // namespace tpsc::filter
