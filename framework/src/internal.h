// Framework internals shared by the source files of tpsc_framework (not installed).
#pragma once

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "tpsc/framework/host.h"

namespace tpsc::fw::detail {

// Levenshtein distance, and the closest candidate within a small distance ("" if none).
std::size_t edit_distance(const std::string& a, const std::string& b);
std::string closest(const std::string& word, const std::vector<std::string>& candidates);
// " (did you mean 'x'?)" or "".
std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates);

// Makes a message one line (newlines become "; ").
std::string one_line(std::string s);

// Where a YAML value came from: a file position, or a --set override.
struct Where {
  std::string file;            // empty for overrides / inline strings without a file
  int line = 0, col = 0;       // 1-based; 0 = unknown
  std::string override;        // non-empty: the --set text "node.param=value"
  std::string prefix() const;  // "file:line:col: " or "--set 'x=y': "
  static Where of(const std::string& file, const YAML::Node& n);
  static Where of(const std::string& file, const YAML::Mark& m);
};

[[noreturn]] void fail(const Where& w, const std::string& message);

// A component as written: type plus raw parameter values (not yet validated).
struct RawSpec;
struct RawParam {
  YAML::Node value;               // the YAML value (scalar, sequence or map)
  std::shared_ptr<RawSpec> spec;  // Component params, once expanded (nested --set)
  Where where;                    // of the value
  Where key_where;                // of the key
};
struct RawSpec {
  std::string type;
  Where type_where;
  Where where;  // of the node / component value (for "missing required")
  std::vector<std::pair<std::string, RawParam>> params;  // in file order
  RawParam* find(const std::string& key);
};

// A validated component: schema, values with defaults, held components.
struct Resolved {
  const sdk::ComponentInfo* info = nullptr;
  std::string what;  // "node 'x' (type)" / "component 'x.y' (type)", for messages
  Where where;
  sdk::Params params;
  std::vector<std::pair<std::string, std::shared_ptr<Resolved>>> components;  // by key
};

// Parses a component value ("type.name" or {type: ..., params: {...}}) into a RawSpec.
std::shared_ptr<RawSpec> parse_component_value(const RawParam& p, const std::string& file);
// Parses a `params:` map into spec.params (unknown-key checks happen at validation).
void parse_params_map(const YAML::Node& map, const std::string& file, RawSpec& spec);

// Validates `spec` against its type's schema. `name` is the node name (or "node.param" for a held
// component). `required_kind` (a ComponentKind name) empty = no kind constraint; `must_be_node`:
// the type must be a graph node kind.
std::shared_ptr<Resolved> resolve(const PluginRegistry& registry, RawSpec& spec,
                                  const std::string& name, const std::string& required_kind,
                                  bool must_be_node);

// Instantiates and configures `r` and (first) its held components, recursively. Every created
// component is appended to `created` (name, component) so that finish() can run on it.
struct Created {
  std::string name;  // "<node>" or "<node>.<param>[...]"
  std::shared_ptr<sdk::Component> component;
};
std::shared_ptr<sdk::Component> instantiate(const Resolved& r, const std::string& name,
                                            const sdk::Config& base, std::vector<Created>& created);

// Routes Config::log to spdlog with the component's name.
void install_logger(sdk::Config& config);

std::string format_value(const sdk::ParamValue& v);

}  // namespace tpsc::fw::detail
