// tpsc validate PIPELINE [--set k=v]...: loads plugins and checks the whole pipeline (YAML, keys,
// types, values, each component's rules between its parameters, ports, graph); instantiates
// nothing and runs no frame.
#include <cstdio>
#include <memory>

#include "common.h"

namespace {

struct ValidateArgs {
  std::string pipeline;
  std::vector<std::string> sets;
};

tpsc::cli::CommandRegistrar reg("validate", [](CLI::App& app, int& rc) {
  auto a = std::make_shared<ValidateArgs>();
  auto* sub = app.add_subcommand("validate", "Check a pipeline without running it");
  sub->add_option("pipeline", a->pipeline, "Pipeline YAML file")->required();
  sub->add_option("--set", a->sets, "Override a parameter: node.param=value (repeatable)")
      ->type_name("NODE.PARAM=VALUE")
      ->allow_extra_args(false)
      ->take_all();
  sub->callback([a, &rc] {
    tpsc::cli::guarded(rc, [&] {
      tpsc::fw::RunOptions opt;
      opt.overrides = a->sets;
      auto pipeline = tpsc::fw::Pipeline::load(a->pipeline, tpsc::cli::registry(), opt);
      std::printf("ok: %zu nodes, %zu connections\n", pipeline.node_names().size(),
                  pipeline.connection_count());
      return tpsc::cli::kOk;
    });
  });
});

}  // namespace
