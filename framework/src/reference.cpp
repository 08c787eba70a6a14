// Component reference text (`tpsc inspect`) and the generated YAML reference (Markdown).
#include <fmt/format.h>

#include <algorithm>
#include <cctype>

#include "internal.h"

namespace tpsc::fw {

namespace {

std::string range_or_choices(const sdk::ParamSpec& p) {
  std::string out;
  if (p.min && p.max)
    out = fmt::format("[{:g}, {:g}]", *p.min, *p.max);
  else if (p.min)
    out = fmt::format(">= {:g}", *p.min);
  else if (p.max)
    out = fmt::format("<= {:g}", *p.max);
  if (!p.choices.empty()) {
    std::string c;
    for (const auto& s : p.choices) c += (c.empty() ? "" : " | ") + s;
    out += (out.empty() ? "" : ", ") + c;
  }
  if ((p.type == sdk::ParamType::DoubleList || p.type == sdk::ParamType::StringList) &&
      p.list_size >= 0)
    out += (out.empty() ? "" : ", ") + fmt::format("{} values", p.list_size);
  if (p.type == sdk::ParamType::Component)
    out += (out.empty() ? "" : ", ") + std::string("a ") + p.component_kind + " component";
  return out;
}

std::string type_text(const sdk::ParamSpec& p) { return sdk::to_string(p.type); }

std::string default_text(const sdk::ParamSpec& p) {
  if (p.required) return "required";
  if (!p.default_value) return "(none)";
  return detail::format_value(*p.default_value);
}

std::string md_escape(std::string s) {
  std::string o;
  for (char c : s) {
    if (c == '|')
      o += "\\|";
    else if (c == '\n')
      o += ' ';
    else
      o += c;
  }
  return o;
}

}  // namespace

std::string component_example(const sdk::ComponentInfo& info) {
  std::string node = info.type;
  const auto dot = node.rfind('.');
  if (dot != std::string::npos) node = node.substr(dot + 1);
  std::string params;
  for (const auto& p : info.params) {
    if (!p.required && !p.default_value) continue;
    std::string v = p.required ? "..." : detail::format_value(*p.default_value);
    // format_value writes the empty string as "", already YAML; others that YAML would misread
    // are quoted.
    if (p.type == sdk::ParamType::String && !p.required && v != "\"\"" &&
        v.find_first_of(":{}[],#&*!|>'\"%@`") != std::string::npos)
      v = "'" + v + "'";
    params += (params.empty() ? "" : ", ") + p.key + ": " + v;
  }
  if (!sdk::is_node_kind(info.kind))
    return fmt::format("<parameter>: {{type: {}, params: {{{}}}}}", info.type, params);
  std::string out = fmt::format("- name: {}\n  type: {}", node, info.type);
  if (!params.empty()) out += "\n  params: {" + params + "}";
  return out;
}

namespace {

// One type's section of docs/yaml-reference.md.
std::string describe_markdown(const sdk::ComponentInfo& info) {
  std::string o = fmt::format("### `{}`\n\n", info.type);
  o += fmt::format("Kind: **{}**{}. {}\n\n", sdk::to_string(info.kind),
                   sdk::is_node_kind(info.kind) ? " (pipeline node)"
                                                : " (held by a node through a component parameter)",
                   md_escape(info.description));
  if (info.params.empty()) {
    o += "Parameters: none.\n\n";
  } else {
    o += "| parameter | type | default | range / choices | description |\n";
    o += "|---|---|---|---|---|\n";
    for (const auto& p : info.params)
      o += fmt::format("| `{}` | {} | `{}` | {} | {} |\n", p.key, type_text(p), default_text(p),
                       md_escape(range_or_choices(p)), md_escape(p.description));
    o += "\n";
  }
  auto ports = [&](const char* title, const std::vector<sdk::PortSpec>& v) {
    if (v.empty()) return;
    o += fmt::format("{}:\n\n| port | type | | description |\n|---|---|---|---|\n", title);
    for (const auto& p : v)
      o += fmt::format("| `{}` | {} | {} | {} |\n", p.name, p.type, p.optional ? "optional" : "",
                       md_escape(p.description));
    o += "\n";
  };
  ports("Inputs", info.inputs);
  ports("Outputs", info.outputs);
  return o + "```yaml\n" + component_example(info) + "\n```\n\n";
}

// What `tpsc inspect TYPE` prints.
std::string describe_text(const sdk::ComponentInfo& info) {
  std::string o = fmt::format("{}  ({})\n", info.type, sdk::to_string(info.kind));
  if (!info.description.empty()) o += "  " + info.description + "\n";
  o += "parameters:\n";
  if (info.params.empty()) o += "  (none)\n";
  std::size_t w = 4;
  for (const auto& p : info.params) w = std::max(w, p.key.size());
  for (const auto& p : info.params) {
    const std::string rc = range_or_choices(p);
    o += fmt::format("  {:<{}}  {:<14}  default {:<12}{}{}\n", p.key, w, type_text(p),
                     default_text(p), rc.empty() ? "" : "  " + rc,
                     p.description.empty() ? "" : "  -- " + p.description);
  }
  auto ports = [&](const char* title, const std::vector<sdk::PortSpec>& v) {
    o += fmt::format("{}:\n", title);
    if (v.empty()) o += "  (none)\n";
    for (const auto& p : v)
      o += fmt::format("  {:<14} {:<14}{}{}\n", p.name, p.type, p.optional ? " (optional)" : "",
                       p.description.empty() ? "" : "  -- " + p.description);
  };
  ports("inputs", info.inputs);
  ports("outputs", info.outputs);
  o += "example:\n";
  const std::string ex = component_example(info);
  std::size_t start = 0;
  while (start < ex.size()) {
    std::size_t end = ex.find('\n', start);
    if (end == std::string::npos) end = ex.size();
    o += "  " + ex.substr(start, end - start) + "\n";
    start = end + 1;
  }
  return o;
}

}  // namespace

std::string describe_component(const sdk::ComponentInfo& info, bool markdown) {
  return markdown ? describe_markdown(info) : describe_text(info);
}

std::string yaml_reference_markdown(const PluginRegistry& registry) {
  std::string o =
      "# YAML reference\n\n"
      "<!-- Generated by `tpsc inspect --markdown` from the components' parameter schemas. Do not\n"
      "     edit by hand: run `tpsc inspect --markdown > docs/yaml-reference.md` (the ctest\n"
      "     `framework.yaml_reference_up_to_date` fails when this file is stale). -->\n\n"
      "A pipeline file is a YAML map:\n\n"
      "```yaml\n"
      "name: basic              # optional; default: the file name\n"
      "seed: 1                  # optional; --seed overrides; every component gets the same seed\n"
      "frames: 10               # optional; --frames overrides; sources may end the run earlier\n"
      "nodes:                   # required, executed in topological order\n"
      "  - name: source         # unique; letters, digits, '_' and '-'\n"
      "    type: tpsc.source.test_cloud\n"
      "    params: {points: 1000}\n"
      "connections:            # output port -> input port; types must match\n"
      "  - {from: source.cloud, to: crop.cloud}\n"
      "  - {from: a.out, to: b.feedback, delay: 1}   # previous frame's value (null on frame 0)\n"
      "```\n\n"
      "Unknown keys are errors. A component parameter takes a type name or "
      "`{type: ..., params: {...}}`. `--set node.param=value` (and "
      "`--set node.component.param=value`) overrides a parameter and is validated the same "
      "way.\n\n"
      "## Component types\n\n";
  for (const auto& t : registry.types()) {
    const auto* info = registry.find(t);
    o += fmt::format(
        "- [`{}`](#{}) ({})\n", t,
        [&] {
          std::string a;
          for (char c : t)
            if (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-') a += c;
          return a;
        }(),
        sdk::to_string(info->kind));
  }
  o += "\n";
  for (const auto& t : registry.types()) o += describe_component(*registry.find(t), true);
  while (o.size() > 1 && o[o.size() - 1] == '\n' && o[o.size() - 2] == '\n') o.pop_back();
  return o;
}

}  // namespace tpsc::fw
