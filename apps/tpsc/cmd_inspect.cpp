// tpsc inspect TYPE [--markdown] | tpsc inspect --markdown: one component's schema and ports, or
// the YAML reference of every loaded type (the text of docs/yaml-reference.md).
#include <cstdio>
#include <memory>

#include "common.h"

namespace {

struct InspectArgs {
  std::string type;
  bool markdown = false;
};

tpsc::cli::CommandRegistrar reg("inspect", [](CLI::App& app, int& rc) {
  auto a = std::make_shared<InspectArgs>();
  auto* sub = app.add_subcommand("inspect", "Show a component type's parameters and ports");
  sub->add_option("type", a->type, "Component type (omit with --markdown: all types)");
  sub->add_flag("--markdown", a->markdown, "Markdown output (the YAML reference)");
  sub->callback([a, &rc] {
    tpsc::cli::guarded(rc, [&]() -> int {
      auto& reg = tpsc::cli::registry();
      if (a->type.empty()) {
        if (!a->markdown)
          throw CLI::ValidationError("inspect", "give a component TYPE, or --markdown for all");
        std::fputs(tpsc::fw::yaml_reference_markdown(reg).c_str(), stdout);
        return tpsc::cli::kOk;
      }
      const auto* info = reg.find(a->type);
      if (!info) {
        throw tpsc::fw::ConfigError(tpsc::fw::unknown_type_message(reg, a->type));
      }
      std::string text = tpsc::fw::describe_component(*info, a->markdown);
      if (!a->markdown) text += "plugin: " + reg.plugin_of(a->type) + "\n";
      std::fputs(text.c_str(), stdout);
      return tpsc::cli::kOk;
    });
  });
});

}  // namespace
