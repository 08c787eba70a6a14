// Plugin `tpsc_cuda`: the GPU likelihoods (kind Likelihood, with the device facet
// sdk::CudaLikelihood) and the GPU particle filter node `tpsc.cuda.filter.particle`, with the
// ports and parameters of `tpsc.filter.particle` (plus `fallback`), so that switching a pipeline
// to the GPU is one line of YAML. Either filter takes either kind of likelihood.
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "tpsc/cuda_plugin/cuda_plugin.h"
#include "tpsc/filter/node_support.h"
#include "tpsc/likelihood/schema.h"
#include "tpsc/sdk/sdk.h"

namespace {

using namespace tpsc;
using cuda_plugin::Variant;
using sdk::ParamSpec;

class CudaFilterNode : public sdk::Node {
 public:
  void configure(const sdk::Config& config) override {
    const sdk::Params& p = config.params;
    name_ = config.name;
    log_ = config.log;
    start_ = std::make_unique<filter::StartPose>(p, name_, config.log);
    detection_ = std::make_unique<filter::TrackDetection>(config);
    const filter::FilterOptions o = filter::options_from_params(p, config.seed, name_);
    auto lik = config.component<sdk::LikelihoodModel>("likelihood");
    std::string why;
    if (cuda::device_available(&why)) {
      gpu_ = std::make_unique<cuda_plugin::CudaParticleFilter>(o, lik);
      device_ = cuda::device_description();
      mem_free_at_start_ = cuda::mem_info().free;  // after the context exists
      log_(sdk::LogLevel::Info, name_ + ": on " + device_);
      if (!gpu_->device_likelihood())
        log_(sdk::LogLevel::Info,
             name_ + ": likelihood " + p.get_string("likelihood") +
                 " has no GPU implementation; it is evaluated on the host, each weighting "
                 "downloads the particles and uploads their likelihoods");
      return;
    }
    if (p.get_string("fallback") != "cpu")
      throw std::invalid_argument("no CUDA device: " + why + " (" + name_ +
                                  "; set 'fallback: cpu' to run the CPU filter instead)");
    // A GPU model runs as the CPU model of the same variant and parameters; any other model
    // is a host model already.
    std::shared_ptr<sdk::LikelihoodModel> cpu_lik = lik;
    if (auto* own = dynamic_cast<cuda_plugin::CudaLikelihoodModel*>(lik.get()))
      cpu_lik = std::make_shared<cuda_plugin::CpuLikelihoodAdapter>(
          cuda_plugin::to_cpu(own->variant()), own->cpu_settings());
    cpu_ = std::make_unique<filter::ParticleFilter>(o, cpu_lik);
    device_ = "cpu (fallback: " + why + ")";
    log_(sdk::LogLevel::Warn, name_ + ": no CUDA device (" + why +
                                  "); fallback: cpu, running the CPU particle filter with the "
                                  "CPU likelihood of the same parameters");
  }

  bool process(sdk::FrameIO& io) override {
    auto model = io.input<sdk::ObjectModel>("model");
    if (model && model.get() != model_seen_) {
      if (gpu_)
        gpu_->set_model(*model);
      else
        cpu_->set_model(*model);
      detection_->set_model(*model);
      model_seen_ = model.get();
    }
    if (!model_seen_)
      throw std::runtime_error(name_ + ": no object model on input 'model' at frame " +
                               std::to_string(io.index));
    const bool started = gpu_ ? filter::start_or_restart(*gpu_, *start_, *detection_, io)
                              : filter::start_or_restart(*cpu_, *start_, *detection_, io);
    if (!started) return true;
    auto cloud = io.input<sdk::PointCloud>("cloud");
    auto cons = io.input<sdk::ConstraintSet>("constraints");
    sdk::Estimate e;
    if (gpu_) {
      e = gpu_->step(io.index, io.stamp, cloud.get(), cons.get());
      const auto& t = gpu_->last_timings();
      stats_.add(e, t.predict_ms, t.weight_ms, t.resample_ms, t.passes);
      grid_ms_ += t.upload_grid_ms;
      estimate_ms_ += t.estimate_ms;
      step_ms_ += t.step_ms;
    } else {
      e = cpu_->step(io.index, io.stamp, cloud.get(), cons.get());
      const auto& t = cpu_->last_timings();
      stats_.add(e, t.predict_ms, t.weight_ms, t.resample_ms, t.passes);
    }
    detection_->observe(e);
    io.output<sdk::Estimate>("estimate", std::move(e));
    return true;
  }

  void finish(sdk::Report& r) override {
    r.set("device", device_);
    stats_.report(r);
    detection_->report(r);
    const int frames = stats_.frames();
    if (frames == 0 || !gpu_) return;
    r.set("ms.upload_grid", grid_ms_ / frames);
    r.set("ms.estimate", estimate_ms_ / frames);
    r.set("ms.step", step_ms_ / frames);
    r.set("point_evaluations", static_cast<double>(gpu_->point_evaluations()));
    const cuda::MemInfo m = cuda::mem_info();
    r.set("gpu_memory_mb", (static_cast<double>(mem_free_at_start_) - m.free) / 1048576.0);
    r.set("gpu_memory_in_use_mb", static_cast<double>(m.total - m.free) / 1048576.0);
  }

 private:
  std::string name_;
  std::function<void(sdk::LogLevel, const std::string&)> log_;
  std::unique_ptr<filter::StartPose> start_;
  std::unique_ptr<filter::TrackDetection> detection_;
  std::unique_ptr<cuda_plugin::CudaParticleFilter> gpu_;
  std::unique_ptr<filter::ParticleFilter> cpu_;
  std::string device_;
  std::size_t mem_free_at_start_ = 0;
  const sdk::ObjectModel* model_seen_ = nullptr;
  filter::FilterStats stats_;
  double grid_ms_ = 0, estimate_ms_ = 0, step_ms_ = 0;
};

// The parameters of tpsc.filter.particle (plugins/filter), with a GPU likelihood by default, plus
// fallback.
std::vector<ParamSpec> filter_params() {
  filter::FilterSchemaOptions schema;
  schema.default_likelihood = "tpsc.cuda.likelihood.point";
  schema.likelihood_description =
      "likelihood model (a type name or {type, params}); one without a GPU implementation "
      "(tpsc.likelihood.*) is evaluated on the host";
  schema.max_particles = 1e7;
  schema.kld_note = " (runs on the host: downloads the weighted set each frame)";
  std::vector<ParamSpec> p = filter::filter_params(schema);
  p.insert(p.begin() + 1,
           ParamSpec::string("fallback", "none",
                             "without a usable GPU: 'none' fails at configuration (exit 2), 'cpu' "
                             "runs the CPU filter with the CPU likelihood of the same parameters")
               .one_of({"none", "cpu"}));
  return p;
}

sdk::ComponentInfo likelihood_info(const char* type, Variant v, const char* desc) {
  sdk::ComponentInfo i;
  i.type = type;
  i.kind = sdk::ComponentKind::Likelihood;
  i.description = desc;
  // The CPU likelihood's parameters, so that they carry over unchanged; `threads` is unused here.
  i.params = lik::likelihood_params(
      cuda_plugin::to_cpu(v),
      {"ignored on the GPU (CPU compatibility)",
       "scene neighbour structure, as tpsc.likelihood.*: field (per-cell candidate, one "
       "lookup; the CPU field's candidates, built on the GPU) | dense or hash (exact: the "
       "GPU's hashed uniform grid)"});
  i.factory = [v]() -> std::unique_ptr<sdk::Component> {
    return std::make_unique<cuda_plugin::CudaLikelihoodModel>(v);
  };
  return i;
}

}  // namespace

TPSC_PLUGIN("tpsc_cuda", "0.1.0", registry) {
  registry.add(likelihood_info("tpsc.cuda.likelihood.point", Variant::Point,
                               "GPU point term D_p (same definition as tpsc.likelihood.point)"));
  registry.add(likelihood_info("tpsc.cuda.likelihood.color", Variant::Color,
                               "GPU colour term D_c (same definition as tpsc.likelihood.color)"));
  registry.add(likelihood_info("tpsc.cuda.likelihood.fused", Variant::Fused,
                               "GPU fused D_f = (1 - alpha_c) D_p + alpha_c D_c"));
  sdk::ComponentInfo info;
  info.type = "tpsc.cuda.filter.particle";
  info.kind = sdk::ComponentKind::Filter;
  info.description =
      "tpsc.filter.particle on the GPU: particles and the scene grid stay on the device; one "
      "cloud upload and one estimate download per frame";
  info.params = filter_params();
  info.inputs = filter::filter_inputs();
  info.outputs = filter::filter_outputs();
  info.factory = sdk::make_component<CudaFilterNode>;
  info.check = filter::check_filter_params;
  registry.add(std::move(info));
}
