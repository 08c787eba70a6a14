// CudaParticleFilter: filter::ParticleFilter::step (plugins/filter) line for line, with the
// particle stages on the GPU. Per frame: one upload of the cloud (in the likelihood's prepare),
// one download of the estimate reduction; nothing else crosses the bus (KLD sampling, when on,
// also downloads the previous weighted set: it runs on the host, as in the CPU filter).
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "tpsc/cuda_plugin/cuda_plugin.h"
#include "tpsc/sdk/geometry.h"
#include "tpsc/sdk/random.h"

namespace tpsc::cuda_plugin {

namespace geom = sdk::geom;
namespace rng = sdk::rng;

namespace {
using Clock = std::chrono::steady_clock;
// The CPU filter's Philox streams that are not frame numbers (plugins/filter).
constexpr std::uint32_t kKldStream = 0xFFFFFFF1u;
enum Ev { kStart, kResampled, kPredicted, kGridBuilt, kWeighted, kReduced, kEvents };
}  // namespace

CudaParticleFilter::CudaParticleFilter(filter::FilterOptions options,
                                       std::shared_ptr<sdk::CudaLikelihood> likelihood)
    : opt_(options), likelihood_(std::move(likelihood)) {
  if (!likelihood_) throw std::invalid_argument("CUDA particle filter: no likelihood model");
  if (opt_.particles < 1) throw std::invalid_argument("particles must be >= 1");
  if (opt_.min_particles < 1 || opt_.max_particles < opt_.min_particles)
    throw std::invalid_argument("need 1 <= min_particles <= max_particles");
  cuda::require_device();
  alpha_base_ = alpha_c_ = likelihood_->color_weight();
}

CudaParticleFilter::~CudaParticleFilter() = default;

int CudaParticleFilter::target_particles(int free_dof) const {
  if (!opt_.adapt_particles && !opt_.kld) return opt_.particles;
  const int f = std::clamp(free_dof, 0, 6);
  const double k =
      opt_.min_particles + (opt_.max_particles - opt_.min_particles) * static_cast<double>(f) / 6.0;
  return static_cast<int>(std::lround(k));
}

void CudaParticleFilter::initialize(const sdk::Pose& pose) {
  sdk::ParticleSet ps;
  filter::spread_initial_particles(opt_, pose, ps);
  if (!gpu_) {
    gpu_ = std::make_unique<cuda::ParticleFilterGpu>();
    ev_ = std::make_unique<cuda::EventTimer>(kEvents);
  }
  // Everything runs on the likelihood's stream (it exists once the model was set).
  if (!likelihood_->stream())
    throw std::logic_error("CUDA particle filter: set_model() before initialize()");
  gpu_->set_stream(likelihood_->stream());
  gpu_->set_particles(ps);
  alpha_c_ = alpha_base_;
  likelihood_->set_color_weight(alpha_c_);
  noise_gain_ = particle_gain_ = 1.0;
  good_streak_ = 0;
  have_prev_ = false;
  for (int k = 0; k < 3; ++k) vel_t_[k] = vel_r_[k] = 0.0;
  initialized_ = true;
}

int CudaParticleFilter::kld_particles(int frame) const {
  // filter::ParticleFilter::kld_particles on the downloaded weighted set.
  sdk::ParticleSet ps;
  std::vector<double> w;
  gpu_->get_particles(ps);
  gpu_->get_weights(w);
  std::vector<std::uint32_t> idx;
  const double u = rng::uniform(opt_.seed, static_cast<std::uint32_t>(frame), kKldStream);
  filter::systematic_resample(w, u, static_cast<std::size_t>(opt_.max_particles), idx);
  std::vector<std::array<int, 6>> bins;
  bins.reserve(idx.size());
  std::uint32_t prev = std::numeric_limits<std::uint32_t>::max();
  for (std::uint32_t i : idx) {
    if (i == prev) continue;
    prev = i;
    std::array<int, 6> b{};
    for (int k = 0; k < 3; ++k)
      b[k] = static_cast<int>(std::floor(ps.t[3 * i + k] / opt_.kld_bin_t));
    double r[3];
    const double q[4] = {ps.q[4 * i], ps.q[4 * i + 1], ps.q[4 * i + 2], ps.q[4 * i + 3]};
    geom::rotvec_from_quat(q, r);
    for (int k = 0; k < 3; ++k) b[3 + k] = static_cast<int>(std::floor(r[k] / opt_.kld_bin_r));
    bins.push_back(b);
  }
  std::sort(bins.begin(), bins.end());
  const int k = static_cast<int>(std::unique(bins.begin(), bins.end()) - bins.begin());
  const double n = filter::kld_bound(k, opt_.kld_epsilon, opt_.kld_delta);
  return static_cast<int>(
      std::clamp(std::ceil(n), double(opt_.min_particles), double(opt_.max_particles)));
}

void CudaParticleFilter::adapt(sdk::TrackState state) {
  if (!opt_.adapt_color) return;
  if (state != sdk::TrackState::Tracking) {
    good_streak_ = 0;
    alpha_c_ = std::min(std::max(opt_.color_max, alpha_base_), alpha_c_ + opt_.color_step);
    noise_gain_ = std::min(opt_.noise_gain_max, noise_gain_ + opt_.noise_gain_step);
    particle_gain_ = std::min(opt_.particle_gain_max, particle_gain_ + 0.25);
  } else if (++good_streak_ >= opt_.recovery_frames) {
    alpha_c_ = std::max(alpha_base_, alpha_c_ - opt_.color_decay);
    noise_gain_ = std::max(1.0, noise_gain_ - opt_.noise_gain_step);
    particle_gain_ = std::max(1.0, particle_gain_ - 0.25);
  }
  likelihood_->set_color_weight(alpha_c_);
  alpha_c_ = likelihood_->color_weight();
  if (alpha_c_ < alpha_base_) alpha_base_ = alpha_c_;
}

sdk::Estimate CudaParticleFilter::step(int frame, double stamp, const sdk::PointCloud* cloud,
                                       const sdk::ConstraintSet* constraints) {
  if (!initialized_) throw std::logic_error("CUDA particle filter stepped before initialize()");
  const auto wall0 = Clock::now();
  const sdk::Subspace sub = constraints ? constraints->subspace : sdk::Subspace{};
  const int free_dof = sub.free_dof();
  void* s = likelihood_->stream();
  ev_->record(kStart, s);

  // 1. Particle count, resampling of the previous weighted set into it.
  int K = opt_.kld ? kld_particles(frame) : target_particles(free_dof);
  K = std::max(1, static_cast<int>(std::lround(K * particle_gain_)));
  gpu_->resample(static_cast<std::size_t>(K), opt_.seed, static_cast<std::uint32_t>(frame));
  ev_->record(kResampled, s);

  // 2./3. Prediction with projection and the adapted noise.
  cuda::Drift drift;
  drift.on = opt_.velocity > 0.0 ? 1 : 0;
  {
    const double g = opt_.velocity;
    const double vr[3] = {g * vel_r_[0], g * vel_r_[1], g * vel_r_[2]};
    for (int k = 0; k < 3; ++k) drift.t[k] = g * vel_t_[k];
    geom::quat_from_rotvec(vr, drift.q);
  }
  gpu_->predict(sub, opt_.noise_t * noise_gain_, opt_.noise_r * noise_gain_, opt_.seed,
                static_cast<std::uint32_t>(frame), drift);
  ev_->record(kPredicted, s);

  // 5. Weighting (the CPU filter's cleaning of non-finite points, then one upload).
  const sdk::PointCloud* scene = cloud;
  if (scene) scene = filter::finite_points(*scene, clean_);
  bool have = scene && !scene->empty();
  if (have) {
    likelihood_->prepare(*scene);
    ev_->record(kGridBuilt, s);
    likelihood_->evaluate_device(gpu_->d_t(), gpu_->d_q(), gpu_->size(), gpu_->d_log_likelihood(),
                                 gpu_->d_distance(), gpu_->d_evals());
  } else {
    ev_->record(kGridBuilt, s);
  }
  ev_->record(kWeighted, s);
  gpu_->reduce(have);
  ev_->record(kReduced, s);
  const cuda::EstimateStats st = gpu_->estimate();  // the one download
  if (!st.valid) have = false;
  const double log_best = have ? st.max_ll : -std::numeric_limits<double>::infinity();

  sdk::Estimate e;
  e.index = frame;
  e.stamp = stamp;
  e.world_from_object.t = {st.t[0], st.t[1], st.t[2]};
  e.world_from_object.q = {st.q[0], st.q[1], st.q[2], st.q[3]};
  e.particles = K;
  e.effective_sample_size = st.ess;
  e.best_likelihood = have ? std::exp(log_best) : 0.0;
  e.mean_distance = have ? st.best_distance : 1.0;
  e.free_dof = free_dof;
  if (constraints) e.constraints = constraints->active;
  const double ess_frac = e.effective_sample_size / K;
  if (!have || log_best < std::log(opt_.lost_likelihood) || ess_frac < opt_.lost_ess)
    e.state = sdk::TrackState::Lost;
  else if (log_best < std::log(opt_.degraded_likelihood) || ess_frac < opt_.degraded_ess)
    e.state = sdk::TrackState::Degraded;
  else
    e.state = sdk::TrackState::Tracking;
  e.color_weight = alpha_c_;
  // Velocity of the estimate (used only with velocity > 0), as in filter::ParticleFilter.
  if (e.state == sdk::TrackState::Lost) {
    have_prev_ = false;
    for (int k = 0; k < 3; ++k) vel_t_[k] = vel_r_[k] = 0.0;
  } else {
    if (have_prev_) {
      const auto& p = prev_;
      const auto& c = e.world_from_object;
      const Eigen::Quaterniond qp(p.q[3], p.q[0], p.q[1], p.q[2]),
          qc(c.q[3], c.q[0], c.q[1], c.q[2]);
      const Eigen::Quaterniond dq = qc * qp.conjugate();
      const double dqa[4] = {dq.x(), dq.y(), dq.z(), dq.w()};
      double w[3];
      geom::rotvec_from_quat(dqa, w);
      for (int k = 0; k < 3; ++k) {
        vel_t_[k] = 0.6 * (c.t[k] - p.t[k]) + 0.4 * vel_t_[k];
        vel_r_[k] = 0.6 * w[k] + 0.4 * vel_r_[k];
      }
    }
    prev_ = e.world_from_object;
    have_prev_ = true;
  }
  adapt(e.state);

  last_.resample_ms = ev_->elapsed_ms(kStart, kResampled);
  last_.predict_ms = ev_->elapsed_ms(kResampled, kPredicted);
  last_.upload_grid_ms = ev_->elapsed_ms(kPredicted, kGridBuilt);
  last_.weight_ms = ev_->elapsed_ms(kPredicted, kWeighted);
  last_.estimate_ms = ev_->elapsed_ms(kWeighted, kReduced);
  last_.step_ms = std::chrono::duration<double, std::milli>(Clock::now() - wall0).count();
  return e;
}

}  // namespace tpsc::cuda_plugin
