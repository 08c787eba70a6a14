#include <algorithm>
#include <stdexcept>

#include "tpsc/cuda_plugin/cuda_plugin.h"

namespace tpsc::cuda_plugin {

lik::Variant to_cpu(Variant v) {
  switch (v) {
    case Variant::Point:
      return lik::Variant::Point;
    case Variant::Color:
      return lik::Variant::Color;
    case Variant::Fused:
      return lik::Variant::Fused;
  }
  return lik::Variant::Point;
}

CudaLikelihoodModel::CudaLikelihoodModel(Variant v, const cuda::LikelihoodParams& p)
    : v_(v), p_(p) {
  p_.color = v != Variant::Point;
  if (v == Variant::Point) p_.alpha_c = 0.0;
  if (v == Variant::Color) p_.alpha_c = 1.0;
}

CudaLikelihoodModel::~CudaLikelihoodModel() = default;

void CudaLikelihoodModel::configure(const sdk::Config& config) {
  const auto& p = config.params;
  p_.radius = static_cast<float>(p.get_double("radius"));
  p_.beta = static_cast<float>(p.get_double("beta"));
  p_.sigma = static_cast<float>(p.get_double("sigma"));
  if (p.has("hue_bins")) p_.hue_bins = static_cast<int>(p.get_int("hue_bins"));
  if (p.has("sat_bins")) p_.sat_bins = static_cast<int>(p.get_int("sat_bins"));
  if (p.has("alpha_c")) p_.alpha_c = p.get_double("alpha_c");
  if (p.has("structure"))
    p_.field = lik::parse_structure(p.get_string("structure")) == lik::Structure::Field;
  if (p.has("field_cell")) p_.field_cell = static_cast<float>(p.get_double("field_cell"));
  if (p.has("min_visible")) p_.min_visible = static_cast<float>(p.get_double("min_visible"));
  if (v_ == Variant::Point) p_.alpha_c = 0.0;
  if (v_ == Variant::Color) p_.alpha_c = 1.0;
  p_.color = v_ != Variant::Point;
  if (p_.color && p_.hue_bins * p_.sat_bins > 256)
    throw std::invalid_argument(
        config.name + ": hue_bins * sat_bins = " + std::to_string(p_.hue_bins * p_.sat_bins) +
        " > 256 is not supported on the GPU");
}

void CudaLikelihoodModel::ensure_device() {
  if (stream_) return;
  cuda::require_device();  // "no CUDA device: ..."
  stream_ = std::make_unique<cuda::Stream>();
  grid_ = std::make_unique<cuda::SceneGrid>();
  model_ = std::make_unique<cuda::DeviceModel>();
}

void* CudaLikelihoodModel::stream() const { return stream_ ? stream_->get() : nullptr; }

void CudaLikelihoodModel::set_model(const sdk::ObjectModel& model) {
  ensure_device();
  model_->upload(model.surface, p_.hue_bins, p_.sat_bins, stream_->get());
  have_model_ = true;
}

void CudaLikelihoodModel::prepare(const sdk::PointCloud& scene) {
  ensure_device();
  if (p_.field) {
    if (!grid_->build_field(scene, p_.radius, p_.field_cell, p_.field_max_bytes, p_.hue_bins,
                            p_.sat_bins, stream_->get()))
      ++field_fallbacks_;
  } else {
    grid_->build(scene, p_.radius, p_.hue_bins, p_.sat_bins, stream_->get());
  }
}

void CudaLikelihoodModel::evaluate_device(const float* d_t, const float* d_q, std::size_t n,
                                          float* d_ll, float* d_dist, unsigned long long* d_evals) {
  ensure_device();
  if (!have_model_) throw std::logic_error("CUDA likelihood: evaluate before set_model");
  cuda::evaluate_likelihood(*grid_, *model_, p_, d_t, d_q, n, d_ll, d_dist, d_evals,
                            stream_->get());
}

void CudaLikelihoodModel::evaluate(const sdk::ParticleSet& particles,
                                   sdk::LikelihoodModel::Result& out) {
  ensure_device();
  const std::size_t n = particles.size();
  if (particles.q.size() != 4 * n)
    throw std::invalid_argument("ParticleSet: q holds " + std::to_string(particles.q.size()) +
                                " floats for " + std::to_string(n) + " particles");
  out.log_likelihood.resize(n);
  out.distance.resize(n);
  out.point_evaluations = 0;
  if (n == 0) return;
  void* s = stream_->get();
  ht_.reserve(3 * n * sizeof(float));
  hq_.reserve(4 * n * sizeof(float));
  hll_.reserve(n * sizeof(float));
  hdist_.reserve(n * sizeof(float));
  hevals_.reserve(sizeof(unsigned long long));
  const unsigned long long zero = 0;
  cuda::copy_to_device(hevals_.data(), &zero, sizeof zero, s);
  cuda::copy_to_device(ht_.data(), particles.t.data(), 3 * n * sizeof(float), s);
  cuda::copy_to_device(hq_.data(), particles.q.data(), 4 * n * sizeof(float), s);
  evaluate_device(ht_.as<float>(), hq_.as<float>(), n, hll_.as<float>(), hdist_.as<float>(),
                  hevals_.as<unsigned long long>());
  unsigned long long evals = 0;
  cuda::copy_to_host(out.log_likelihood.data(), hll_.data(), n * sizeof(float), s);
  cuda::copy_to_host(out.distance.data(), hdist_.data(), n * sizeof(float), s);
  cuda::copy_to_host(&evals, hevals_.data(), sizeof evals, s);
  cuda::sync(s);
  out.point_evaluations = evals;
}

double CudaLikelihoodModel::color_weight() const { return v_ == Variant::Point ? 0.0 : p_.alpha_c; }

void CudaLikelihoodModel::set_color_weight(double a) {
  if (v_ != Variant::Fused) return;
  p_.alpha_c = std::clamp(a, 0.0, 1.0);
}

lik::Settings CudaLikelihoodModel::cpu_settings() const {
  lik::Settings s;
  s.radius = p_.radius;
  s.beta = p_.beta;
  s.sigma = p_.sigma;
  s.hue_bins = p_.hue_bins;
  s.sat_bins = p_.sat_bins;
  s.alpha_c = p_.alpha_c;
  s.structure = p_.field ? lik::Structure::Field : lik::Structure::Dense;
  s.field_cell = p_.field_cell;
  s.field_max_bytes = p_.field_max_bytes;
  s.min_visible = p_.min_visible;
  return s;
}

std::size_t CudaLikelihoodModel::device_bytes() const { return grid_ ? grid_->device_bytes() : 0; }

void CudaLikelihoodModel::finish(sdk::Report& report) {
  report.set("device", stream_ ? cuda::device_description() : std::string("unused"));
  if (model_) report.set("model_points", static_cast<double>(model_->size()));
  report.set("structure", std::string(p_.field ? "field" : "exact grid"));
  if (p_.field) report.set("field_fallback_frames", static_cast<double>(field_fallbacks_));
}

}  // namespace tpsc::cuda_plugin
