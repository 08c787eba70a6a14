// The CUDA plugin's core (plugin tpsc_cuda is a thin wrapper; tests link this directly):
//   - CudaLikelihoodModel: sdk::CudaLikelihood for D_p / D_c / D_f on the GPU;
//   - CudaParticleFilter: the adaptive particle filter of plugins/filter, stage for stage, with
//     the particles and the scene grid on the device (one cloud upload, one estimate download per
//     frame). It takes any sdk::LikelihoodModel: one without the device facet is evaluated on
//     the host (particles down, results up, each weighting).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tpsc/cuda/gpu.h"
#include "tpsc/filter/particle_filter.h"
#include "tpsc/likelihood/likelihood.h"
#include "tpsc/sdk/cuda_likelihood.h"

namespace tpsc::cuda_plugin {

enum class Variant { Point, Color, Fused };

class CudaLikelihoodModel final : public sdk::CudaLikelihood {
 public:
  explicit CudaLikelihoodModel(Variant v, const cuda::LikelihoodParams& p = {});
  ~CudaLikelihoodModel() override;

  // Reads parameters only: the device is touched first by set_model()/prepare(), so that a
  // filter with `fallback: cpu` can still be configured on a machine without a GPU.
  void configure(const sdk::Config& config) override;
  void set_model(const sdk::ObjectModel& model) override;
  void prepare(const sdk::PointCloud& scene) override;
  void evaluate_device(const float* d_t, const float* d_q, std::size_t n, float* d_log_likelihood,
                       float* d_distance, unsigned long long* d_point_evaluations) override;
  void evaluate(const sdk::ParticleSet& particles, sdk::LikelihoodModel::Result& out) override;
  double color_weight() const override;
  void set_color_weight(double alpha_c) override;
  void* stream() const override;
  void finish(sdk::Report& report) override;

  Variant variant() const { return v_; }
  const cuda::LikelihoodParams& params() const { return p_; }
  // The same model on the CPU (fallback, parity tests).
  lik::Settings cpu_settings() const;
  std::size_t device_bytes() const;
  // Structure field: whether the last prepare() used it (false: the frame's field exceeded
  // field_max_bytes and the exact grid was built, as the CPU falls back to dense).
  bool field_active() const { return grid_ && grid_->field_active(); }
  std::uint64_t field_fallbacks() const { return field_fallbacks_; }
  const cuda::SceneGrid* scene_grid() const { return grid_.get(); }

 private:
  void ensure_device();
  std::uint64_t field_fallbacks_ = 0;
  Variant v_;
  cuda::LikelihoodParams p_;
  std::unique_ptr<cuda::Stream> stream_;
  std::unique_ptr<cuda::SceneGrid> grid_;
  std::unique_ptr<cuda::DeviceModel> model_;
  cuda::DeviceBuffer ht_, hq_, hll_, hdist_, hevals_;  // for the host evaluate()
  bool have_model_ = false;
};

lik::Variant to_cpu(Variant v);

// A lik::Likelihood (the CPU model) behind sdk::LikelihoodModel: the CPU fallback's likelihood.
class CpuLikelihoodAdapter final : public sdk::LikelihoodModel {
 public:
  CpuLikelihoodAdapter(lik::Variant v, const lik::Settings& s) : v_(v), impl_(v, s) {}
  void set_model(const sdk::ObjectModel& model) override { impl_.set_model(model); }
  void prepare(const sdk::PointCloud& scene) override { impl_.prepare(scene); }
  void evaluate(const sdk::ParticleSet& particles, Result& out) override {
    impl_.evaluate(particles, out);
  }
  double color_weight() const override {
    return v_ == lik::Variant::Point ? 0.0 : impl_.settings().alpha_c;
  }
  void set_color_weight(double a) override {
    if (v_ == lik::Variant::Fused) impl_.set_alpha_c(a < 0.0 ? 0.0 : (a > 1.0 ? 1.0 : a));
  }

 private:
  lik::Variant v_;
  lik::Likelihood impl_;
};

struct GpuTimings {
  double resample_ms = 0, predict_ms = 0, weight_ms = 0, estimate_ms = 0;  // device (events)
  double upload_grid_ms = 0;  // part of weight_ms: cloud upload + grid build
  double step_ms = 0;         // host wall clock of the whole step
  int passes = 1;             // weightings: 1 + refinement passes
};

class CudaParticleFilter {
 public:
  // Requires a usable device. With an sdk::CudaLikelihood everything runs on its stream, else on
  // a stream of the filter's own.
  CudaParticleFilter(filter::FilterOptions options,
                     std::shared_ptr<sdk::LikelihoodModel> likelihood);
  ~CudaParticleFilter();
  // Whether the likelihood weighs the particles on the device (it has the device facet); false:
  // each weighting downloads the particles, evaluates on the host and uploads the results.
  bool device_likelihood() const { return device_ != nullptr; }

  void set_model(const sdk::ObjectModel& model) { likelihood_->set_model(model); }
  // Same spread and draws as filter::ParticleFilter::initialize; one upload.
  void initialize(const sdk::Pose& pose);
  // Around several seed poses (filter::spread_initial_particles): a new track.
  void initialize(const std::vector<sdk::Pose>& seeds);
  bool initialized() const { return initialized_; }
  int lost_frames() const { return book_.lost_frames(); }
  sdk::Estimate step(int frame, double stamp, const sdk::PointCloud* cloud,
                     const sdk::ConstraintSet* constraints);

  void particles(sdk::ParticleSet& out) const { gpu_->get_particles(out); }  // download (tests)
  void weights(std::vector<double>& out) const { gpu_->get_weights(out); }
  const GpuTimings& last_timings() const { return last_; }
  double color_weight() const { return book_.color_weight(); }
  unsigned long long point_evaluations() const { return gpu_->read_evals() + host_evals_; }
  int target_particles(int free_dof) const { return filter::target_particles(opt_, free_dof); }

 private:
  int kld_particles(int frame) const;  // downloads the weighted set
  void* stream() const;
  // The likelihood of the current particles into the device's log-likelihood and distance
  // arrays (prepare() done).
  void weigh();

  filter::FilterOptions opt_;
  std::shared_ptr<sdk::LikelihoodModel> likelihood_;
  sdk::CudaLikelihood* device_ = nullptr;     // likelihood_'s device facet, or null
  std::unique_ptr<cuda::Stream> own_stream_;  // without the device facet
  sdk::ParticleSet host_particles_;           // without the device facet: the download
  sdk::LikelihoodModel::Result host_result_;  // ... and the host evaluation
  unsigned long long host_evals_ = 0;         // point evaluations counted on the host
  std::unique_ptr<cuda::ParticleFilterGpu> gpu_;
  std::unique_ptr<cuda::EventTimer> ev_;
  bool initialized_ = false;
  sdk::PointCloud clean_;
  // State, recovery adaptation and velocity: filter::ParticleFilter's, in tpsc_filter_core.
  filter::TrackBookkeeping book_;
  GpuTimings last_;
};

}  // namespace tpsc::cuda_plugin
