// Plugin `tpsc_filter`: node `tpsc.filter.particle`, a thin wrapper around ParticleFilter.
#include <memory>
#include <optional>
#include <string>

#include "tpsc/filter/node_support.h"
#include "tpsc/filter/particle_filter.h"
#include "tpsc/sdk/sdk.h"

namespace {

using namespace tpsc;

class ParticleFilterNode : public sdk::Node {
 public:
  void configure(const sdk::Config& config) override {
    name_ = config.name;
    start_ = std::make_unique<filter::StartPose>(config.params, name_, config.log);
    detection_ = std::make_unique<filter::TrackDetection>(config);
    filter_ = std::make_unique<filter::ParticleFilter>(
        filter::options_from_params(config.params, config.seed, name_),
        config.component<sdk::LikelihoodModel>("likelihood"));
  }

  bool process(sdk::FrameIO& io) override {
    auto model = io.input<sdk::ObjectModel>("model");
    if (model && model.get() != model_seen_) {
      filter_->set_model(*model);
      detection_->set_model(*model);
      model_seen_ = model.get();
    }
    if (!model_seen_)
      throw std::runtime_error(name_ + ": no object model on input 'model' at frame " +
                               std::to_string(io.index));
    if (!filter::start_or_restart(*filter_, *start_, *detection_, io)) return true;
    auto cloud = io.input<sdk::PointCloud>("cloud");
    auto cons = io.input<sdk::ConstraintSet>("constraints");
    sdk::Estimate e = filter_->step(io.index, io.stamp, cloud.get(), cons.get());
    const auto& t = filter_->last_timings();
    stats_.add(e, t.predict_ms, t.weight_ms, t.resample_ms, t.passes);
    detection_->observe(e);
    io.output<sdk::Estimate>("estimate", std::move(e));
    return true;
  }

  void finish(sdk::Report& r) override {
    stats_.report(r);
    detection_->report(r);
  }

 private:
  std::string name_;
  std::unique_ptr<filter::StartPose> start_;
  std::unique_ptr<filter::TrackDetection> detection_;
  std::unique_ptr<filter::ParticleFilter> filter_;
  const sdk::ObjectModel* model_seen_ = nullptr;
  filter::FilterStats stats_;
};

}  // namespace

TPSC_PLUGIN("tpsc_filter", "0.1.0", registry) {
  sdk::ComponentInfo info;
  info.type = "tpsc.filter.particle";
  info.kind = sdk::ComponentKind::Filter;
  info.description =
      "Adaptive particle filter (method.md §5): projected Brownian prediction, log-space "
      "weighting, systematic resampling, Markley quaternion mean; K, noise and alpha_c adapt";
  info.params = filter::filter_params();
  info.inputs = filter::filter_inputs();
  info.outputs = filter::filter_outputs();
  info.factory = sdk::make_component<ParticleFilterNode>;
  info.check = filter::check_filter_params;
  registry.add(std::move(info));
}
