// The adaptive particle filter of method.md §5 (Algorithm 1), without any framework dependency:
// the plugin `tpsc.filter.particle` is a thin wrapper, and tests drive this class directly with a
// real likelihood component or an analytic one.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tpsc/filter/filter_options.h"
#include "tpsc/filter/track_bookkeeping.h"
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

// The 6x6 covariance of the weighted particle set about `estimate` (row-major; ROS's
// PoseWithCovariance order x, y, z, rotation about world x, y, z):
//   C = sum_i w_i d_i d_i^T,  d_i = (t_i - t_e, log(q_i q_e^-1)),
// with `w` normalized, t_e/q_e the estimate, and log the rotation vector of the shortest rotation
// (world frame, |angle| <= pi). The deviations are taken about the estimate, not about the
// particles' own mean, so a biased set (the lost search around an anchor) reads as wide. Reads
// the particles and weights only: no draws, nothing the estimate depends on.
std::array<double, 36> pose_covariance(const sdk::ParticleSet& particles,
                                       const std::vector<double>& w, const sdk::Pose& estimate);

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

// The Philox stream of a frame's prediction pass: the frame number for the first pass, so that
// the refinement passes draw independently of it and of other frames.
std::uint32_t pass_stream(int frame, int pass);

// The initial particle set around `pose` (init_spread_t/r, Philox draws keyed by the seed), of
// max_particles when K adapts, else `particles`: one definition for the CPU and CUDA filters.
void spread_initial_particles(const FilterOptions& opt, const sdk::Pose& pose,
                              sdk::ParticleSet& out);
// The same around several seeds (a detector's hypotheses): particle i around seeds[i % n]; one
// seed gives the set above. Throws std::invalid_argument without a seed.
void spread_initial_particles(const FilterOptions& opt, const std::vector<sdk::Pose>& seeds,
                              sdk::ParticleSet& out);

// The particle count the particle adaptation asks for at `free_dof` free degrees of freedom:
// `particles` when neither adapt_particles nor kld is on, else
// min + (max - min) * free_dof / 6 (free_dof clamped to 0..6), rounded.
int target_particles(const FilterOptions& opt, int free_dof);

// KLD sampling (kld: true): the particle count for this frame from the previous weighted set
// (`particles` with normalized `weights`). k = the number of histogram bins (translation
// kld_bin_t, rotation-vector kld_bin_r) occupied by a max_particles systematic resample (Philox
// stream 0xFFFFFFF1, keyed by `frame`); n = kld_bound(k), rounded up and clamped to
// [min_particles, max_particles]. The CPU filter passes its own set, the CUDA filter a download.
int kld_particles(const FilterOptions& opt, int frame, const sdk::ParticleSet& particles,
                  const std::vector<double>& weights);

struct FilterTimings {
  double predict_ms = 0, weight_ms = 0, resample_ms = 0;
  int passes = 1;  // weightings: 1 + refinement passes
};

class ParticleFilter {
 public:
  ParticleFilter(FilterOptions options, std::shared_ptr<sdk::LikelihoodModel> likelihood);

  void set_model(const sdk::ObjectModel& model);
  // Spreads the particles around `pose` (init_spread); the next step() starts from them.
  void initialize(const sdk::Pose& pose);
  // Spreads them around several seed poses (spread_initial_particles): a new track.
  void initialize(const std::vector<sdk::Pose>& seeds);
  bool initialized() const { return initialized_; }
  // Lost estimates in a row up to the last step().
  int lost_frames() const { return book_.lost_frames(); }

  // One frame of Algorithm 1. `cloud` may be null or empty and `constraints` null
  // (unconstrained); then the filter predicts only and reports `lost`.
  sdk::Estimate step(int frame, double stamp, const sdk::PointCloud* cloud,
                     const sdk::ConstraintSet* constraints);

  const sdk::ParticleSet& particles() const { return particles_; }
  const std::vector<double>& weights() const { return weights_; }
  const FilterTimings& last_timings() const { return last_; }
  double color_weight() const { return book_.color_weight(); }
  double noise_gain() const { return book_.noise_gain(); }
  const FilterOptions& options() const { return opt_; }

  // Exposed for tests: the count the particle adaptation asks for this frame.
  int target_particles(int free_dof) const { return filter::target_particles(opt_, free_dof); }

 private:
  void resample_to(int frame, std::size_t n, int pass);
  void predict(int frame, int pass, const sdk::motion::Step& motion);
  // Evaluates the likelihood of every particle (prepare() done) into normalized weights; the
  // best log-likelihood and its particle. False when no value is finite.
  bool weigh(double& log_best, std::size_t& best);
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
  TrackBookkeeping book_;  // state, recovery adaptation, velocity (shared with the CUDA filter)
  FilterTimings last_;
};

}  // namespace tpsc::filter
