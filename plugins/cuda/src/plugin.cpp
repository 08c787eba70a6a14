// Plugin `tpsc_cuda`: the GPU likelihoods (kind CudaLikelihood) and the GPU particle filter node
// `tpsc.cuda.particle_filter`, with the ports and parameters of `tpsc.particle_filter` (plus
// `fallback`), so that switching a pipeline to the GPU is one line of YAML.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include "tpsc/cuda_plugin/cuda_plugin.h"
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
    filter::FilterOptions o;
    o.seed = config.seed;
    o.particles = static_cast<int>(p.get_int("particles"));
    o.adapt_particles = p.get_bool("adapt_particles");
    o.min_particles = static_cast<int>(p.get_int("min_particles"));
    o.max_particles = static_cast<int>(p.get_int("max_particles"));
    o.kld = p.get_bool("kld");
    o.kld_bin_t = p.get_double("kld_bin_t");
    o.kld_bin_r = p.get_double("kld_bin_r");
    o.kld_epsilon = p.get_double("kld_epsilon");
    o.kld_delta = p.get_double("kld_delta");
    o.noise_t = p.get_double("noise_t");
    o.noise_r = p.get_double("noise_r");
    o.velocity = p.get_double("velocity");
    o.init_spread_t = p.get_double("init_spread_t");
    o.init_spread_r = p.get_double("init_spread_r");
    o.degraded_likelihood = p.get_double("degraded_likelihood");
    o.lost_likelihood = p.get_double("lost_likelihood");
    o.degraded_ess = p.get_double("degraded_ess");
    o.lost_ess = p.get_double("lost_ess");
    o.adapt_color = p.get_bool("adapt_color");
    o.color_max = p.get_double("color_max");
    o.color_step = p.get_double("color_step");
    o.color_decay = p.get_double("color_decay");
    o.noise_gain_max = p.get_double("noise_gain_max");
    o.particle_gain_max = p.get_double("particle_gain_max");
    o.recovery_frames = static_cast<int>(p.get_int("recovery_frames"));
    if (o.min_particles > o.max_particles)
      throw std::invalid_argument(name_ + ": min_particles (" + std::to_string(o.min_particles) +
                                  ") > max_particles (" + std::to_string(o.max_particles) + ")");
    if (o.lost_likelihood > o.degraded_likelihood)
      throw std::invalid_argument(name_ + ": lost_likelihood must be <= degraded_likelihood");
    init_ = p.get_string("init");
    const auto& ip = p.get_list("initial_pose");
    const auto& off = p.get_list("init_offset");
    for (int i = 0; i < 6; ++i) {
      initial_pose_[i] = ip[i];
      init_offset_[i] = off[i];
    }
    auto lik = config.component<sdk::CudaLikelihood>("likelihood");
    std::string why;
    if (cuda::device_available(&why)) {
      gpu_ = std::make_unique<cuda_plugin::CudaParticleFilter>(o, lik);
      device_ = cuda::device_description();
      mem_free_at_start_ = cuda::mem_info().free;  // after the context exists
      log_(sdk::LogLevel::Info, name_ + ": on " + device_);
      return;
    }
    if (p.get_string("fallback") != "cpu")
      throw std::invalid_argument("no CUDA device: " + why + " (" + name_ +
                                  "; set 'fallback: cpu' to run the CPU filter instead)");
    auto* own = dynamic_cast<cuda_plugin::CudaLikelihoodModel*>(lik.get());
    if (!own)
      throw std::invalid_argument("no CUDA device: " + why + " (" + name_ +
                                  ": fallback: cpu needs a tpsc.cuda.likelihood.* model)");
    auto cpu_lik = std::make_shared<cuda_plugin::CpuLikelihoodAdapter>(
        cuda_plugin::to_cpu(own->variant()), own->cpu_settings());
    cpu_ = std::make_unique<filter::ParticleFilter>(o, cpu_lik);
    device_ = "cpu (fallback: " + why + ")";
    log_(sdk::LogLevel::Warn, name_ + ": no CUDA device (" + why +
                                  "); fallback: cpu, running the CPU particle filter and the "
                                  "CPU likelihood tpsc.likelihood.* with the same parameters");
  }

  bool process(sdk::FrameIO& io) override {
    auto model = io.input<sdk::ObjectModel>("model");
    if (model && model.get() != model_seen_) {
      if (gpu_)
        gpu_->set_model(*model);
      else
        cpu_->set_model(*model);
      model_seen_ = model.get();
    }
    if (!model_seen_)
      throw std::runtime_error(name_ + ": no object model on input 'model' at frame " +
                               std::to_string(io.index));
    const bool initialized = gpu_ ? gpu_->initialized() : cpu_->initialized();
    if (!initialized) {
      sdk::Pose start;
      if (init_ == "groundtruth") {
        auto gt = io.input<sdk::GroundTruth>("groundtruth");
        if (!gt || !gt->valid) {
          if (!warned_gt_)
            log_(sdk::LogLevel::Warn, name_ + ": init=groundtruth but frame " +
                                          std::to_string(io.index) +
                                          " has no valid ground truth; waiting");
          warned_gt_ = true;
          return true;
        }
        start = gt->world_from_object;
        const Eigen::Quaterniond q0(start.q[3], start.q[0], start.q[1], start.q[2]);
        const Eigen::Quaterniond q =
            (q0 * filter::quat_from_rpy(init_offset_[3], init_offset_[4], init_offset_[5]))
                .normalized();
        for (int k = 0; k < 3; ++k) start.t[k] += init_offset_[k];
        start.q = {q.x(), q.y(), q.z(), q.w()};
      } else {
        const Eigen::Quaterniond q =
            filter::quat_from_rpy(initial_pose_[3], initial_pose_[4], initial_pose_[5]);
        start.t = {initial_pose_[0], initial_pose_[1], initial_pose_[2]};
        start.q = {q.x(), q.y(), q.z(), q.w()};
      }
      if (gpu_)
        gpu_->initialize(start);
      else
        cpu_->initialize(start);
    }
    auto cloud = io.input<sdk::PointCloud>("cloud");
    auto cons = io.input<sdk::ConstraintSet>("constraints");
    sdk::Estimate e;
    if (gpu_) {
      e = gpu_->step(io.index, io.stamp, cloud.get(), cons.get());
      const auto& t = gpu_->last_timings();
      predict_ms_ += t.predict_ms;
      weight_ms_ += t.weight_ms;
      resample_ms_ += t.resample_ms;
      grid_ms_ += t.upload_grid_ms;
      estimate_ms_ += t.estimate_ms;
      step_ms_ += t.step_ms;
    } else {
      e = cpu_->step(io.index, io.stamp, cloud.get(), cons.get());
      const auto& t = cpu_->last_timings();
      predict_ms_ += t.predict_ms;
      weight_ms_ += t.weight_ms;
      resample_ms_ += t.resample_ms;
    }
    ++frames_;
    kmin_ = std::min(kmin_, e.particles);
    kmax_ = std::max(kmax_, e.particles);
    ksum_ += e.particles;
    ++states_[static_cast<int>(e.state)];
    color_max_seen_ = std::max(color_max_seen_, e.color_weight);
    io.output<sdk::Estimate>("estimate", std::move(e));
    return true;
  }

  void finish(sdk::Report& r) override {
    r.set("device", device_);
    r.set("frames", frames_);
    if (frames_ == 0) return;
    r.set("particles.min", kmin_);
    r.set("particles.avg", ksum_ / frames_);
    r.set("particles.max", kmax_);
    r.set("states.tracking", states_[0]);
    r.set("states.degraded", states_[1]);
    r.set("states.lost", states_[2]);
    r.set("ms.predict", predict_ms_ / frames_);
    r.set("ms.weight", weight_ms_ / frames_);
    r.set("ms.resample", resample_ms_ / frames_);
    if (gpu_) {
      r.set("ms.upload_grid", grid_ms_ / frames_);
      r.set("ms.estimate", estimate_ms_ / frames_);
      r.set("ms.step", step_ms_ / frames_);
      r.set("point_evaluations", static_cast<double>(gpu_->point_evaluations()));
      const cuda::MemInfo m = cuda::mem_info();
      r.set("gpu_memory_mb", (static_cast<double>(mem_free_at_start_) - m.free) / 1048576.0);
      r.set("gpu_memory_in_use_mb", static_cast<double>(m.total - m.free) / 1048576.0);
    }
    r.set("color_weight_max", color_max_seen_);
  }

 private:
  std::string name_;
  std::function<void(sdk::LogLevel, const std::string&)> log_;
  std::unique_ptr<cuda_plugin::CudaParticleFilter> gpu_;
  std::unique_ptr<filter::ParticleFilter> cpu_;
  std::string device_;
  std::size_t mem_free_at_start_ = 0;
  const sdk::ObjectModel* model_seen_ = nullptr;
  std::string init_;
  double initial_pose_[6] = {};
  double init_offset_[6] = {};
  bool warned_gt_ = false;
  int frames_ = 0;
  int kmin_ = std::numeric_limits<int>::max(), kmax_ = 0;
  double ksum_ = 0;
  int states_[3] = {0, 0, 0};
  double predict_ms_ = 0, weight_ms_ = 0, resample_ms_ = 0, grid_ms_ = 0, estimate_ms_ = 0,
         step_ms_ = 0;
  double color_max_seen_ = 0;
};

// The parameters of tpsc.particle_filter (plugins/filter), with a CUDA likelihood, plus fallback.
std::vector<ParamSpec> filter_params() {
  const filter::FilterOptions d;
  return {
      ParamSpec::component("likelihood", "cuda_likelihood", "tpsc.cuda.likelihood.point",
                           "GPU likelihood model (a type name or {type, params})"),
      ParamSpec::string("fallback", "none",
                        "without a usable GPU: 'none' fails at configuration (exit 2), 'cpu' "
                        "runs the CPU filter with the CPU likelihood of the same parameters")
          .one_of({"none", "cpu"}),
      ParamSpec::integer("particles", d.particles, "fixed particle count K (no adaptation)")
          .range(1, 1e7),
      ParamSpec::boolean("adapt_particles", d.adapt_particles,
                         "K = min + (max - min) * free_dof / 6 (method.md §5.4)"),
      ParamSpec::integer("min_particles", d.min_particles, "lower bound of adapted K")
          .range(1, 1e7),
      ParamSpec::integer("max_particles", d.max_particles, "upper bound of adapted K")
          .range(1, 1e7),
      ParamSpec::boolean("kld", d.kld,
                         "KLD sampling (Fox 2003) between min and max particles (runs on the "
                         "host: downloads the weighted set each frame)"),
      ParamSpec::real("kld_bin_t", d.kld_bin_t, "KLD bin size, translation [m]").range(1e-5, 1),
      ParamSpec::real("kld_bin_r", d.kld_bin_r, "KLD bin size, rotation [rad]").range(1e-4, 3.2),
      ParamSpec::real("kld_epsilon", d.kld_epsilon, "KLD error bound epsilon").range(1e-4, 1),
      ParamSpec::real("kld_delta", d.kld_delta, "KLD: bound holds with probability 1 - delta")
          .range(1e-6, 0.5),
      ParamSpec::real("noise_t", d.noise_t, "process noise w_def, translation [m/frame, 1 sigma]")
          .range(0, 1),
      ParamSpec::real("noise_r", d.noise_r, "process noise w_def, rotation [rad/frame, 1 sigma]")
          .range(0, 3.2),
      ParamSpec::real("velocity", d.velocity,
                      "(beyond) constant-velocity drift gain: 0 = Brownian motion (paper), 1 = "
                      "move particles by the smoothed last estimate motion")
          .range(0, 1.5),
      ParamSpec::real("init_spread_t", d.init_spread_t, "initial particle spread [m, 1 sigma]")
          .range(0, 1),
      ParamSpec::real("init_spread_r", d.init_spread_r, "initial particle spread [rad, 1 sigma]")
          .range(0, 3.2),
      ParamSpec::string("init", "groundtruth",
                        "initial pose: 'pose' (initial_pose) or 'groundtruth' (first valid GT "
                        "pose plus init_offset)")
          .one_of({"pose", "groundtruth"}),
      ParamSpec::list("initial_pose", {0, 0, 0, 0, 0, 0}, "x y z [m] roll pitch yaw [rad]").size(6),
      ParamSpec::list("init_offset", {0, 0, 0, 0, 0, 0},
                      "added to the ground-truth start: dx dy dz [m, world] droll dpitch dyaw "
                      "[rad, object frame]")
          .size(6),
      ParamSpec::real("degraded_likelihood", d.degraded_likelihood,
                      "best likelihood below this: degraded")
          .range(0, 1),
      ParamSpec::real("lost_likelihood", d.lost_likelihood, "best likelihood below this: lost")
          .range(0, 1),
      ParamSpec::real("degraded_ess", d.degraded_ess, "ESS / K below this: degraded").range(0, 1),
      ParamSpec::real("lost_ess", d.lost_ess, "ESS / K below this: lost").range(0, 1),
      ParamSpec::boolean("adapt_color", d.adapt_color,
                         "raise alpha_c, noise and K while degraded/lost, decay after recovery"),
      ParamSpec::real("color_max", d.color_max, "alpha_c ceiling while recovering").range(0, 1),
      ParamSpec::real("color_step", d.color_step, "alpha_c increase per bad frame").range(0, 1),
      ParamSpec::real("color_decay", d.color_decay, "alpha_c decrease per good frame").range(0, 1),
      ParamSpec::real("noise_gain_max", d.noise_gain_max, "noise multiplier ceiling").range(1, 100),
      ParamSpec::real("particle_gain_max", d.particle_gain_max, "particle multiplier ceiling")
          .range(1, 100),
      ParamSpec::integer("recovery_frames", d.recovery_frames,
                         "tracking frames in a row before the adaptation decays")
          .range(1, 1000),
  };
}

std::vector<ParamSpec> likelihood_params(Variant v) {
  std::vector<ParamSpec> p;
  p.push_back(ParamSpec::real("radius", 0.01, "search radius r [m]: nearest scene point within r")
                  .range(1e-4, 1.0));
  p.push_back(ParamSpec::real("beta", 0.5, "weight of the normal term (1 - n_m.n_I)/2 in e")
                  .range(0.0, 10.0));
  p.push_back(ParamSpec::real("sigma", 0.01, "log-likelihood = -D^2 / sigma").range(1e-9, 1e9));
  if (v != Variant::Point) {
    p.push_back(ParamSpec::integer("hue_bins", 8, "hue bins of the colour histogram").range(1, 64));
    p.push_back(
        ParamSpec::integer("sat_bins", 8, "saturation bins of the colour histogram").range(1, 64));
  }
  if (v == Variant::Fused)
    p.push_back(
        ParamSpec::real("alpha_c", 0.3, "colour weight: D_f = (1-a) D_p + a D_c").range(0.0, 1.0));
  // Accepted so that a CPU likelihood's parameters carry over unchanged; unused on the GPU.
  p.push_back(
      ParamSpec::integer("threads", 0, "ignored on the GPU (CPU compatibility)").range(0, 1024));
  p.push_back(ParamSpec::string("structure", "dense",
                                "ignored on the GPU, which always builds its hashed uniform grid "
                                "(CPU compatibility)")
                  .one_of({"dense", "hash"}));
  return p;
}

sdk::ComponentInfo likelihood_info(const char* type, Variant v, const char* desc) {
  sdk::ComponentInfo i;
  i.type = type;
  i.kind = sdk::ComponentKind::CudaLikelihood;
  i.description = desc;
  i.params = likelihood_params(v);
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
  info.type = "tpsc.cuda.particle_filter";
  info.kind = sdk::ComponentKind::Filter;
  info.description =
      "tpsc.particle_filter on the GPU: particles and the scene grid stay on the device; one "
      "cloud upload and one estimate download per frame";
  info.params = filter_params();
  info.inputs = {
      sdk::port<sdk::PointCloud>("cloud", "preprocessed scene cloud, world frame"),
      sdk::port<sdk::ObjectModel>("model", "tracked object model"),
      sdk::port<sdk::ConstraintSet>("constraints",
                                    "projection and noise bases (unconstrained when absent)", true),
      sdk::port<sdk::GroundTruth>("groundtruth", "only for init: groundtruth", true),
  };
  info.outputs = {sdk::port<sdk::Estimate>("estimate", "pose estimate and filter state")};
  info.factory = sdk::make_component<CudaFilterNode>;
  registry.add(std::move(info));
}
