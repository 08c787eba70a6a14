// Plugin tpsc_likelihood: the CPU likelihood models as sdk::LikelihoodModel components.
#include "tpsc/sdk/plugin.h"

#include <functional>
#include <memory>
#include <string>

#include "tpsc/likelihood/likelihood.h"
#include "tpsc/likelihood/schema.h"

namespace {

using tpsc::lik::Likelihood;
using tpsc::lik::Settings;
using tpsc::lik::Variant;
using tpsc::sdk::ParamSpec;

class Model final : public tpsc::sdk::LikelihoodModel {
 public:
  explicit Model(Variant v) : variant_(v) {}
  void configure(const tpsc::sdk::Config& config) override {
    const auto& p = config.params;
    Settings s;
    s.radius = static_cast<float>(p.get_double("radius"));
    s.beta = static_cast<float>(p.get_double("beta"));
    s.sigma = static_cast<float>(p.get_double("sigma"));
    if (p.has("hue_bins")) s.hue_bins = static_cast<int>(p.get_int("hue_bins"));
    if (p.has("sat_bins")) s.sat_bins = static_cast<int>(p.get_int("sat_bins"));
    if (p.has("alpha_c")) s.alpha_c = p.get_double("alpha_c");
    s.threads = static_cast<int>(p.get_int("threads"));
    s.structure = tpsc::lik::parse_structure(p.get_string("structure"));
    s.field_cell = static_cast<float>(p.get_double("field_cell"));
    s.min_visible = static_cast<float>(p.get_double("min_visible"));
    log_ = config.log;
    name_ = config.name;
    if (variant_ == Variant::Point) s.alpha_c = 0.0;
    if (variant_ == Variant::Color) s.alpha_c = 1.0;
    impl_ = std::make_unique<Likelihood>(variant_, s);
  }
  void set_model(const tpsc::sdk::ObjectModel& model) override { impl().set_model(model); }
  void prepare(const tpsc::sdk::PointCloud& scene) override {
    impl().prepare(scene);
    if (impl_->settings().structure == tpsc::lik::Structure::Field &&
        impl_->active_structure() != tpsc::lik::Structure::Field && !warned_) {
      warned_ = true;
      log_(tpsc::sdk::LogLevel::Info,
           name_ + ": scene bounding box too large for the field (> " +
               std::to_string(impl_->settings().field_max_bytes >> 20) +
               " MB at field_cell); exact dense grid used for such frames (uncropped scene)");
    }
  }
  void evaluate(const tpsc::sdk::ParticleSet& particles, Result& out) override {
    impl().evaluate(particles, out);
  }
  double color_weight() const override {
    return variant_ == Variant::Point ? 0.0 : (impl_ ? impl_->settings().alpha_c : 1.0);
  }
  void set_color_weight(double alpha_c) override {
    if (variant_ != Variant::Fused) return;
    impl().set_alpha_c(alpha_c < 0.0 ? 0.0 : (alpha_c > 1.0 ? 1.0 : alpha_c));
  }
  void finish(tpsc::sdk::Report& report) override {
    if (!impl_) return;
    report.set("structure", std::string(tpsc::lik::to_string(impl_->settings().structure)));
    report.set("model_points", static_cast<double>(impl_->model_points()));
    if (impl_->settings().structure == tpsc::lik::Structure::Field) {
      report.set("field_cell", static_cast<double>(impl_->field().cell_size()));
      report.set("field_fallback_frames", static_cast<double>(impl_->field_fallbacks()));
    }
  }

 private:
  Likelihood& impl() {
    if (!impl_) impl_ = std::make_unique<Likelihood>(variant_, Settings{});
    return *impl_;
  }
  Variant variant_;
  std::unique_ptr<Likelihood> impl_;
  std::function<void(tpsc::sdk::LogLevel, const std::string&)> log_ = [](tpsc::sdk::LogLevel,
                                                                         const std::string&) {};
  std::string name_;
  bool warned_ = false;
};

tpsc::sdk::ComponentInfo info(const char* type, Variant v, const char* desc) {
  tpsc::sdk::ComponentInfo i;
  i.type = type;
  i.kind = tpsc::sdk::ComponentKind::Likelihood;
  i.description = desc;
  i.params = tpsc::lik::likelihood_params(
      v, {"OpenMP threads for evaluate() (0 = all)",
          "scene neighbour structure: field (per-cell nearest candidate, one lookup; d within "
          "field_cell*sqrt(3) of exact) | dense (exact, cell-offset grid over the bounding box) | "
          "hash (exact, hashed voxel grid)"});
  i.factory = [v]() -> std::unique_ptr<tpsc::sdk::Component> { return std::make_unique<Model>(v); };
  return i;
}

}  // namespace

TPSC_PLUGIN("tpsc_likelihood", "1.0.0", registry) {
  registry.add(info("tpsc.likelihood.point", Variant::Point,
                    "point term D_p: nearest scene point within r, normal agreement, visibility"));
  registry.add(info("tpsc.likelihood.color", Variant::Color,
                    "colour term D_c: hue/saturation histograms, Bhattacharyya distance"));
  registry.add(
      info("tpsc.likelihood.fused", Variant::Fused, "fused D_f = (1 - alpha_c) D_p + alpha_c D_c"));
}
