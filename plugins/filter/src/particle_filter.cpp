#include "tpsc/filter/particle_filter.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "tpsc/sdk/geometry.h"
#include "tpsc/sdk/motion.h"
#include "tpsc/sdk/random.h"

namespace tpsc::filter {

namespace geom = sdk::geom;
namespace rng = sdk::rng;

namespace {
using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}
// Philox streams that are not frame numbers.
constexpr std::uint32_t kInitStream = 0xFFFFFFF0u;
constexpr std::uint32_t kKldStream = 0xFFFFFFF1u;
}  // namespace

std::uint32_t pass_stream(int frame, int pass) {
  return static_cast<std::uint32_t>(frame) ^ (static_cast<std::uint32_t>(pass) << 28);
}

double normalize_log_weights(const std::vector<double>& logw, std::vector<double>& w) {
  const std::size_t n = logw.size();
  w.assign(n, 0.0);
  if (n == 0) return -std::numeric_limits<double>::infinity();
  double mx = -std::numeric_limits<double>::infinity();
  for (double v : logw)
    if (std::isfinite(v)) mx = std::max(mx, v);
  if (!std::isfinite(mx)) {
    w.assign(n, 1.0 / static_cast<double>(n));
    return -std::numeric_limits<double>::infinity();
  }
  double s = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    w[i] = std::isfinite(logw[i]) ? std::exp(logw[i] - mx) : 0.0;
    s += w[i];
  }
  for (double& v : w) v /= s;
  return mx + std::log(s);
}

double effective_sample_size(const std::vector<double>& w) {
  double s = 0.0;
  for (double v : w) s += v * v;
  return s > 0.0 ? 1.0 / s : 0.0;
}

void systematic_resample(const std::vector<double>& w, double u, std::size_t n,
                         std::vector<std::uint32_t>& out) {
  out.resize(n);
  if (n == 0 || w.empty()) return;
  const double step = 1.0 / static_cast<double>(n);
  double c = w[0];
  std::size_t i = 0;
  const std::size_t last = w.size() - 1;
  for (std::size_t j = 0; j < n; ++j) {
    const double pos = (u + static_cast<double>(j)) * step;
    while (pos >= c && i < last) c += w[++i];
    out[j] = static_cast<std::uint32_t>(i);
  }
}

Eigen::Quaterniond average_quaternions(const float* q, const std::vector<double>& w) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  for (std::size_t i = 0; i < w.size(); ++i) {
    if (w[i] == 0.0) continue;
    const Eigen::Vector4d v(q[4 * i], q[4 * i + 1], q[4 * i + 2], q[4 * i + 3]);
    M.noalias() += w[i] * v * v.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(M);
  Eigen::Vector4d v = es.eigenvectors().col(3);  // eigenvalues ascending
  if (v[3] < 0) v = -v;
  Eigen::Quaterniond out(v[3], v[0], v[1], v[2]);
  if (!(out.norm() > 0.5)) return Eigen::Quaterniond::Identity();
  out.normalize();
  return out;
}

std::array<double, 36> pose_covariance(const sdk::ParticleSet& particles,
                                       const std::vector<double>& w, const sdk::Pose& estimate) {
  std::array<double, 36> c{};
  const Eigen::Vector3d te(estimate.t[0], estimate.t[1], estimate.t[2]);
  const Eigen::Quaterniond qe_inv =
      Eigen::Quaterniond(estimate.q[3], estimate.q[0], estimate.q[1], estimate.q[2])
          .normalized()
          .conjugate();
  const std::size_t n = std::min(particles.size(), w.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (w[i] == 0.0) continue;
    const float* t = &particles.t[3 * i];
    const float* q = &particles.q[4 * i];
    Eigen::Quaterniond dq = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized() * qe_inv;
    if (dq.w() < 0) dq.coeffs() = -dq.coeffs();  // the shortest of the two rotations
    const Eigen::AngleAxisd aa(dq);
    Eigen::Matrix<double, 6, 1> d;
    d.head<3>() = Eigen::Vector3d(t[0], t[1], t[2]) - te;
    d.tail<3>() = aa.angle() * aa.axis();
    for (int r = 0; r < 6; ++r)
      for (int k = 0; k < 6; ++k) c[static_cast<std::size_t>(6 * r + k)] += w[i] * d[r] * d[k];
  }
  return c;
}

double normal_quantile(double p) {
  if (!(p > 0.0)) return -std::numeric_limits<double>::infinity();
  if (!(p < 1.0)) return std::numeric_limits<double>::infinity();
  // Acklam's coefficients.
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,  -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01, -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  const double plow = 0.02425, phigh = 1 - plow;
  double x;
  if (p < plow) {
    const double q = std::sqrt(-2 * std::log(p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  } else if (p <= phigh) {
    const double q = p - 0.5, r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
  } else {
    const double q = std::sqrt(-2 * std::log(1 - p));
    x = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  // One Halley step: Phi(x) = erfc(-x/sqrt2)/2.
  for (int it = 0; it < 2; ++it) {
    const double e = 0.5 * std::erfc(-x / std::sqrt(2.0)) - p;
    const double u = e * std::sqrt(2 * M_PI) * std::exp(x * x / 2);
    x = x - u / (1 + x * u / 2);
  }
  return x;
}

double kld_bound(int k, double epsilon, double delta) {
  if (k <= 1) return 1.0;
  const double z = normal_quantile(1.0 - delta);
  const double a = 2.0 / (9.0 * (k - 1));
  const double chi = 1.0 - a + std::sqrt(a) * z;
  return (k - 1) / (2.0 * epsilon) * chi * chi * chi;
}

Eigen::Quaterniond quat_from_rpy(double roll, double pitch, double yaw) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()));
}

// ---------------------------------------------------------------------------------------------

void spread_initial_particles(const FilterOptions& opt, const sdk::Pose& pose,
                              sdk::ParticleSet& out) {
  spread_initial_particles(opt, std::vector<sdk::Pose>{pose}, out);
}

void spread_initial_particles(const FilterOptions& opt, const std::vector<sdk::Pose>& seeds,
                              sdk::ParticleSet& out) {
  if (seeds.empty()) throw std::invalid_argument("spread_initial_particles: no seed pose");
  const int n = (opt.adapt_particles || opt.kld) ? opt.max_particles : opt.particles;
  out.resize(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const sdk::Pose& pose = seeds[static_cast<std::size_t>(i) % seeds.size()];
    const double q0[4] = {pose.q[0], pose.q[1], pose.q[2], pose.q[3]};
    float xi[8];
    rng::normal4(opt.seed, kInitStream, static_cast<std::uint32_t>(i), 0, xi);
    rng::normal4(opt.seed, kInitStream, static_cast<std::uint32_t>(i), 1, xi + 4);
    const double dr[3] = {opt.init_spread_r * xi[3], opt.init_spread_r * xi[4],
                          opt.init_spread_r * xi[5]};
    double dq[4], q[4];
    geom::quat_from_rotvec(dr, dq);
    geom::quat_mul(dq, q0, q);
    geom::quat_normalize(q);
    for (int k = 0; k < 3; ++k)
      out.t[3 * i + k] = static_cast<float>(pose.t[k] + opt.init_spread_t * xi[k]);
    for (int k = 0; k < 4; ++k) out.q[4 * i + k] = static_cast<float>(q[k]);
  }
}

int target_particles(const FilterOptions& opt, int free_dof) {
  if (!opt.adapt_particles && !opt.kld) return opt.particles;
  const int f = std::clamp(free_dof, 0, 6);
  const double k =
      opt.min_particles + (opt.max_particles - opt.min_particles) * static_cast<double>(f) / 6.0;
  return static_cast<int>(std::lround(k));
}

int kld_particles(const FilterOptions& opt, int frame, const sdk::ParticleSet& particles,
                  const std::vector<double>& weights) {
  // k = number of histogram bins (translation bin_t, rotation-vector bin_r) that the posterior
  // occupies, counted over a max_particles systematic resample of the weighted set. Fox's
  // sequential version grows k while it draws; ours takes the full support at once, which is the
  // larger k and hence the conservative (larger) n, and keeps the draws parallel and
  // thread-count independent.
  std::vector<std::uint32_t> idx;
  const double u = rng::uniform(opt.seed, static_cast<std::uint32_t>(frame), kKldStream);
  systematic_resample(weights, u, static_cast<std::size_t>(opt.max_particles), idx);
  std::vector<std::array<int, 6>> bins;
  bins.reserve(idx.size());
  std::uint32_t prev = std::numeric_limits<std::uint32_t>::max();
  for (std::uint32_t i : idx) {
    if (i == prev) continue;  // systematic output is sorted: duplicates are adjacent
    prev = i;
    std::array<int, 6> b{};
    for (int k = 0; k < 3; ++k)
      b[k] = static_cast<int>(std::floor(particles.t[3 * i + k] / opt.kld_bin_t));
    double w[3];
    const double q[4] = {particles.q[4 * i], particles.q[4 * i + 1], particles.q[4 * i + 2],
                         particles.q[4 * i + 3]};
    geom::rotvec_from_quat(q, w);
    for (int k = 0; k < 3; ++k) b[3 + k] = static_cast<int>(std::floor(w[k] / opt.kld_bin_r));
    bins.push_back(b);
  }
  std::sort(bins.begin(), bins.end());
  const int k = static_cast<int>(std::unique(bins.begin(), bins.end()) - bins.begin());
  const double n = kld_bound(k, opt.kld_epsilon, opt.kld_delta);
  return static_cast<int>(
      std::clamp(std::ceil(n), double(opt.min_particles), double(opt.max_particles)));
}

const sdk::PointCloud* finite_points(const sdk::PointCloud& scene, sdk::PointCloud& buffer) {
  const bool nrm = scene.has_normals(), col = scene.has_colors();
  const bool sen = scene.sensor.size() == scene.size();
  bool finite = true;
  for (float v : scene.xyz)
    if (!std::isfinite(v)) {
      finite = false;
      break;
    }
  if (finite) return &scene;
  buffer = sdk::PointCloud{};
  buffer.frame_id = scene.frame_id;
  buffer.stamp = scene.stamp;
  buffer.viewpoints = scene.viewpoints;
  for (std::size_t i = 0; i < scene.size(); ++i) {
    const float* p = &scene.xyz[3 * i];
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) continue;
    if (nrm) {
      const float* m = &scene.normal[3 * i];
      if (!std::isfinite(m[0]) || !std::isfinite(m[1]) || !std::isfinite(m[2])) continue;
    }
    buffer.xyz.insert(buffer.xyz.end(), p, p + 3);
    if (nrm)
      buffer.normal.insert(buffer.normal.end(), &scene.normal[3 * i], &scene.normal[3 * i] + 3);
    if (col) buffer.rgb.insert(buffer.rgb.end(), &scene.rgb[3 * i], &scene.rgb[3 * i] + 3);
    if (sen) buffer.sensor.push_back(scene.sensor[i]);
  }
  return &buffer;
}

ParticleFilter::ParticleFilter(FilterOptions options,
                               std::shared_ptr<sdk::LikelihoodModel> likelihood)
    : opt_(options), likelihood_(std::move(likelihood)) {
  if (!likelihood_) throw std::invalid_argument("particle filter: no likelihood model");
  book_ = TrackBookkeeping(opt_, likelihood_->color_weight());
}

void ParticleFilter::set_model(const sdk::ObjectModel& model) { likelihood_->set_model(model); }

void ParticleFilter::initialize(const sdk::Pose& pose) { initialize(std::vector<sdk::Pose>{pose}); }

void ParticleFilter::initialize(const std::vector<sdk::Pose>& seeds) {
  spread_initial_particles(opt_, seeds, particles_);
  const int n = static_cast<int>(particles_.size());
  weights_.assign(static_cast<std::size_t>(n), 1.0 / n);
  likelihood_->set_color_weight(book_.restart());
  initialized_ = true;
}

void ParticleFilter::resample_to(int frame, std::size_t n, int pass) {
  const double u =
      rng::uniform(opt_.seed, static_cast<std::uint32_t>(frame), static_cast<std::uint32_t>(pass));
  systematic_resample(weights_, u, n, idx_);
  scratch_.resize(n);
  for (std::size_t j = 0; j < n; ++j) {
    const std::size_t i = idx_[j];
    for (int k = 0; k < 3; ++k) scratch_.t[3 * j + k] = particles_.t[3 * i + k];
    for (int k = 0; k < 4; ++k) scratch_.q[4 * j + k] = particles_.q[4 * i + k];
  }
  std::swap(scratch_, particles_);
  weights_.assign(n, 1.0 / static_cast<double>(n));
}

void ParticleFilter::predict(int frame, int pass, const sdk::motion::Step& motion) {
  const long n = static_cast<long>(particles_.size());
  float* T = particles_.t.data();
  float* Q = particles_.q.data();
  const std::uint64_t seed = opt_.seed;
  const std::uint32_t stream = pass_stream(frame, pass);
#pragma omp parallel for schedule( \
    static) if (n >= 4096)  // ~0.4 us per particle: threads only pay off for large K
  for (long i = 0; i < n; ++i)
    sdk::motion::predict_particle(motion, seed, stream, static_cast<std::uint32_t>(i), T + 3 * i,
                                  Q + 4 * i);
}

bool ParticleFilter::weigh(double& log_best, std::size_t& best) {
  result_.log_likelihood.clear();
  result_.distance.clear();
  likelihood_->evaluate(particles_, result_);
  if (result_.log_likelihood.size() != particles_.size())
    throw std::runtime_error("likelihood returned " +
                             std::to_string(result_.log_likelihood.size()) + " values for " +
                             std::to_string(particles_.size()) + " particles");
  logw_.resize(particles_.size());
  log_best = -std::numeric_limits<double>::infinity();
  best = 0;
  for (std::size_t i = 0; i < particles_.size(); ++i) {
    const double v = result_.log_likelihood[i];
    logw_[i] = std::isfinite(v) ? v : -std::numeric_limits<double>::infinity();
    if (logw_[i] > log_best) {
      log_best = logw_[i];
      best = i;
    }
  }
  normalize_log_weights(logw_, weights_);
  return std::isfinite(log_best);
}

sdk::Pose ParticleFilter::mean_pose() const {
  sdk::Pose p;
  const std::size_t n = particles_.size();
  double t[3] = {0, 0, 0};
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) t[k] += weights_[i] * particles_.t[3 * i + k];
  const Eigen::Quaterniond q = average_quaternions(particles_.q.data(), weights_);
  p.t = {t[0], t[1], t[2]};
  p.q = {q.x(), q.y(), q.z(), q.w()};
  return p;
}

sdk::Estimate ParticleFilter::step(int frame, double stamp, const sdk::PointCloud* cloud,
                                   const sdk::ConstraintSet* constraints) {
  if (!initialized_) throw std::logic_error("particle filter stepped before initialize()");
  const sdk::Subspace sub = constraints ? constraints->subspace : sdk::Subspace{};
  const int free_dof = sub.free_dof();
  last_ = FilterTimings{};

  // 1. Particle count for this frame, and resampling of the previous weighted set into it.
  auto t0 = Clock::now();
  const int K = book_.particle_count(opt_.kld ? kld_particles(opt_, frame, particles_, weights_)
                                              : target_particles(free_dof));
  resample_to(frame, static_cast<std::size_t>(K), 0);
  last_.resample_ms += ms_since(t0);

  // 2./3. Prediction with projection and the adapted noise.
  t0 = Clock::now();
  const sdk::motion::Step motion = book_.motion(sub, stamp);
  predict(frame, 0, motion);
  last_.predict_ms += ms_since(t0);

  // 5. Weighting, and the refinement passes of a frame whose likelihood dropped.
  t0 = Clock::now();
  const sdk::PointCloud* scene = cloud;
  if (scene) scene = finite_points(*scene, clean_);
  FrameMeasurement m;
  m.particles = K;
  std::size_t best = 0;
  double refine_ms = 0;  // resampling and prediction of the refinement passes
  if (scene && !scene->empty()) {
    likelihood_->prepare(*scene);
    for (int pass = 0; pass == 0 || book_.wants_refinement(m, pass - 1); ++pass) {
      if (pass > 0) {
        const auto t1 = Clock::now();
        resample_to(frame, static_cast<std::size_t>(K), pass);
        predict(frame, pass, book_.refinement(motion, m, pass));
        refine_ms += ms_since(t1);
      }
      m.weighted = weigh(m.log_best, best);
      m.best_distance = m.weighted && best < result_.distance.size() ? result_.distance[best] : 1.0;
      if (pass == 0) m.first_distance = m.best_distance;
      m.passes = pass + 1;
    }
  }
  last_.passes = m.passes;
  last_.weight_ms = ms_since(t0) - refine_ms;
  last_.predict_ms += refine_ms;

  // 4.-6. Estimate, state, velocity and the adaptation for the next frame.
  m.mean = mean_pose();
  m.effective_sample_size = effective_sample_size(weights_);
  sdk::Estimate e = book_.conclude(frame, stamp, m, free_dof, constraints, [this](double alpha_c) {
    likelihood_->set_color_weight(alpha_c);
    return likelihood_->color_weight();
  });
  // About the estimate as concluded (a lost track's anchor included), from the last weighting.
  e.covariance = pose_covariance(particles_, weights_, e.world_from_object);
  return e;
}

}  // namespace tpsc::filter
