// Plugin tpsc_model: node `tpsc.source.model` emits an object model every frame.
#include <memory>

#include "tpsc/model/model.h"
#include "tpsc/sdk/sdk.h"

namespace {

using namespace tpsc;

class ModelNode : public sdk::Node {
 public:
  static sdk::ComponentInfo info() {
    sdk::ComponentInfo i;
    i.type = "tpsc.source.model";
    i.kind = sdk::ComponentKind::Source;
    i.description =
        "Object model (primitives, surface sample, symmetry, environment constraints) from a "
        "built-in name or a model YAML file (docs/models.md); the same model every frame, never "
        "exhausted.";
    i.params = {
        sdk::ParamSpec::string("object", "juice",
                               "built-in model name (box, juice, milk, kinectbox, soda_can, ball, "
                               "woodbox) or a path to a model .yaml; ignored when file is set"),
        sdk::ParamSpec::string("file", "", "model YAML file (relative to the pipeline file)"),
    };
    i.outputs = {
        sdk::port<sdk::ObjectModel>("model", "the object model, same pointer every frame")};
    i.factory = sdk::make_component<ModelNode>;
    return i;
  }

  void configure(const sdk::Config& config) override {
    std::string file = config.params.has("file") ? config.params.get_string("file") : "";
    model::Model m;
    try {
      if (!file.empty()) {
        if (file[0] != '/' && !config.pipeline_dir.empty()) file = config.pipeline_dir + "/" + file;
        m = model::load_model_file(file);
      } else {
        m = model::load_model(config.params.get_string("object"), config.data_path);
      }
    } catch (const model::ModelError& e) {
      throw std::runtime_error(config.name + ": " + e.what());
    }
    config.log(sdk::LogLevel::Info,
               config.name + ": model '" + m.object.name + "' from " + m.source + ", " +
                   std::to_string(m.object.primitives.size()) + " primitives, " +
                   std::to_string(m.object.surface.size()) + " surface points, " +
                   std::to_string(m.object.symmetry_rotation_axes.size()) + " symmetry axes");
    model_ = std::make_shared<const sdk::ObjectModel>(std::move(m.object));
  }

  bool process(sdk::FrameIO& io) override {
    io.output<sdk::ObjectModel>("model", model_);
    return true;
  }

  void finish(sdk::Report& report) override {
    if (!model_) return;
    report.set("object", model_->name);
    report.set("surface_points", static_cast<double>(model_->surface.size()));
    report.set("symmetry_axes", static_cast<double>(model_->symmetry_rotation_axes.size()));
  }

 private:
  std::shared_ptr<const sdk::ObjectModel> model_;
};

}  // namespace

TPSC_PLUGIN("tpsc_model", "1.0.0", registry) { registry.add(ModelNode::info()); }
