// Pipelines: the public face of the three parts in pipeline_config.cpp (YAML, --set),
// pipeline_graph.cpp (ports, order, cycles) and pipeline_runtime.cpp (the executor).
#include "pipeline_def.h"

namespace tpsc::fw {

struct Pipeline::Impl {
  detail::PipelineDef def;
};

Pipeline::Pipeline() : impl_(std::make_unique<Impl>()) {}
Pipeline::Pipeline(Pipeline&&) noexcept = default;
Pipeline& Pipeline::operator=(Pipeline&&) noexcept = default;
Pipeline::~Pipeline() = default;

Pipeline Pipeline::load(const std::string& path, const PluginRegistry& registry,
                        const RunOptions& options) {
  Pipeline p;
  p.impl_->def = detail::load_pipeline(path, registry, options);
  return p;
}

std::vector<std::string> Pipeline::node_names() const {
  std::vector<std::string> v;
  for (int i : impl_->def.order) v.push_back(impl_->def.nodes[i].name);
  return v;
}
const std::string& Pipeline::name() const { return impl_->def.name; }
const std::string& Pipeline::path() const { return impl_->def.path; }
std::size_t Pipeline::connection_count() const { return impl_->def.conns.size(); }
std::uint64_t Pipeline::seed() const { return impl_->def.seed; }

RunResult Pipeline::run() { return detail::run_pipeline(impl_->def); }

}  // namespace tpsc::fw
