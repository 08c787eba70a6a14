// CudaParticleFilter: filter::ParticleFilter::step (plugins/filter) stage for stage, with the
// particle stages on the GPU; the host-side bookkeeping (particle count, KLD, state, velocity,
// recovery adaptation) is the CPU filter's own code (filter::TrackBookkeeping,
// filter::target_particles, filter::kld_particles in tpsc_filter_core). Per frame: one upload of
// the cloud (in the likelihood's prepare), one download of the estimate reduction; nothing else
// crosses the bus (KLD sampling, when on, also downloads the previous weighted set: it runs on
// the host, as in the CPU filter). A likelihood without the device facet (a CPU model) is
// evaluated on the host instead: each weighting then downloads the particles and uploads K
// log-likelihoods and distances.
#include <chrono>
#include <limits>
#include <stdexcept>
#include <string>

#include "tpsc/cuda_plugin/cuda_plugin.h"

namespace tpsc::cuda_plugin {

namespace {
using Clock = std::chrono::steady_clock;
enum Ev { kStart, kResampled, kPredicted, kGridBuilt, kWeighted, kReduced, kEvents };
}  // namespace

CudaParticleFilter::CudaParticleFilter(filter::FilterOptions options,
                                       std::shared_ptr<sdk::LikelihoodModel> likelihood)
    : opt_(options), likelihood_(std::move(likelihood)) {
  if (!likelihood_) throw std::invalid_argument("CUDA particle filter: no likelihood model");
  book_ = filter::TrackBookkeeping(opt_, likelihood_->color_weight());  // checks the counts
  cuda::require_device();
  device_ = dynamic_cast<sdk::CudaLikelihood*>(likelihood_.get());
  if (!device_) own_stream_ = std::make_unique<cuda::Stream>();
}

void* CudaParticleFilter::stream() const {
  return device_ ? device_->stream() : own_stream_->get();
}

CudaParticleFilter::~CudaParticleFilter() = default;

void CudaParticleFilter::initialize(const sdk::Pose& pose) {
  initialize(std::vector<sdk::Pose>{pose});
}

void CudaParticleFilter::initialize(const std::vector<sdk::Pose>& seeds) {
  sdk::ParticleSet ps;
  filter::spread_initial_particles(opt_, seeds, ps);
  if (!gpu_) {
    gpu_ = std::make_unique<cuda::ParticleFilterGpu>();
    ev_ = std::make_unique<cuda::EventTimer>(kEvents);
  }
  // Everything runs on the likelihood's stream (it exists once the model was set).
  if (!stream()) throw std::logic_error("CUDA particle filter: set_model() before initialize()");
  gpu_->set_stream(stream());
  gpu_->set_particles(ps);
  likelihood_->set_color_weight(book_.restart());
  initialized_ = true;
}

int CudaParticleFilter::kld_particles(int frame) const {
  // The CPU filter's count on the downloaded weighted set.
  sdk::ParticleSet ps;
  std::vector<double> w;
  gpu_->get_particles(ps);
  gpu_->get_weights(w);
  return filter::kld_particles(opt_, frame, ps, w);
}

sdk::Estimate CudaParticleFilter::step(int frame, double stamp, const sdk::PointCloud* cloud,
                                       const sdk::ConstraintSet* constraints) {
  if (!initialized_) throw std::logic_error("CUDA particle filter stepped before initialize()");
  const auto wall0 = Clock::now();
  const sdk::Subspace sub = constraints ? constraints->subspace : sdk::Subspace{};
  const int free_dof = sub.free_dof();
  void* s = stream();
  ev_->record(kStart, s);

  // 1. Particle count, resampling of the previous weighted set into it.
  const int K = book_.particle_count(opt_.kld ? kld_particles(frame) : target_particles(free_dof));
  const auto fr = static_cast<std::uint32_t>(frame);
  gpu_->resample(static_cast<std::size_t>(K), opt_.seed, fr, 0);
  ev_->record(kResampled, s);

  // 2./3. Prediction with projection and the adapted noise.
  const sdk::motion::Step motion = book_.motion(sub, stamp);
  gpu_->predict(motion, opt_.seed, filter::pass_stream(frame, 0));
  ev_->record(kPredicted, s);

  // 5. Weighting (the CPU filter's cleaning of non-finite points, then one upload), and the
  // refinement passes the CPU filter makes, each with its own download of the reduction.
  const sdk::PointCloud* scene = cloud;
  if (scene) scene = filter::finite_points(*scene, clean_);
  const bool have = scene && !scene->empty();
  if (have) likelihood_->prepare(*scene);
  ev_->record(kGridBuilt, s);
  filter::FrameMeasurement m;
  m.particles = K;
  cuda::EstimateStats st;
  for (int pass = 0; pass == 0 || book_.wants_refinement(m, pass - 1); ++pass) {
    if (pass > 0) {
      gpu_->resample(static_cast<std::size_t>(K), opt_.seed, fr, static_cast<std::uint32_t>(pass));
      gpu_->predict(book_.refinement(motion, m, pass), opt_.seed, filter::pass_stream(frame, pass));
    }
    if (have) weigh();
    ev_->record(kWeighted, s);
    gpu_->reduce(have);
    ev_->record(kReduced, s);
    st = gpu_->estimate();  // the download of this pass
    m.weighted = have && st.valid;
    m.log_best = m.weighted ? st.max_ll : -std::numeric_limits<double>::infinity();
    m.best_distance = m.weighted ? st.best_distance : 1.0;
    if (pass == 0) m.first_distance = m.best_distance;
    m.passes = pass + 1;
  }

  // Estimate, state, velocity and the adaptation for the next frame: the CPU filter's code.
  m.mean.t = {st.t[0], st.t[1], st.t[2]};
  m.mean.q = {st.q[0], st.q[1], st.q[2], st.q[3]};
  m.effective_sample_size = st.ess;
  const sdk::Estimate e =
      book_.conclude(frame, stamp, m, free_dof, constraints, [this](double alpha_c) {
        likelihood_->set_color_weight(alpha_c);
        return likelihood_->color_weight();
      });

  last_.resample_ms = ev_->elapsed_ms(kStart, kResampled);
  last_.predict_ms = ev_->elapsed_ms(kResampled, kPredicted);
  last_.upload_grid_ms = ev_->elapsed_ms(kPredicted, kGridBuilt);
  last_.weight_ms = ev_->elapsed_ms(kPredicted, kWeighted);
  last_.estimate_ms = ev_->elapsed_ms(kWeighted, kReduced);
  last_.step_ms = std::chrono::duration<double, std::milli>(Clock::now() - wall0).count();
  last_.passes = m.passes;
  return e;
}

void CudaParticleFilter::weigh() {
  if (device_) {
    device_->evaluate_device(gpu_->d_t(), gpu_->d_q(), gpu_->size(), gpu_->d_log_likelihood(),
                             gpu_->d_distance(), gpu_->d_evals());
    return;
  }
  gpu_->get_particles(host_particles_);  // synchronous
  const std::size_t n = host_particles_.size();
  likelihood_->evaluate(host_particles_, host_result_);
  if (host_result_.log_likelihood.size() != n || host_result_.distance.size() != n)
    throw std::runtime_error("likelihood returned " +
                             std::to_string(host_result_.log_likelihood.size()) + " values for " +
                             std::to_string(n) + " particles");
  host_evals_ += host_result_.point_evaluations;
  // Pageable sources: the copies have read them when they return.
  cuda::copy_to_device(gpu_->d_log_likelihood(), host_result_.log_likelihood.data(),
                       n * sizeof(float), stream());
  cuda::copy_to_device(gpu_->d_distance(), host_result_.distance.data(), n * sizeof(float),
                       stream());
}

}  // namespace tpsc::cuda_plugin
