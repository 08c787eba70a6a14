// Parameter values as written in YAML, checked against a component's ParamSpec schema; component
// instantiation.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <boost/filesystem.hpp>
#include <cctype>
#include <cmath>

#include "internal.h"
#include "tpsc/framework/process.h"

namespace tpsc::fw {
namespace detail {

namespace {

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string show(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Null:
      return "nothing";
    case YAML::NodeType::Scalar:
      return "'" + n.Scalar() + "'";
    case YAML::NodeType::Sequence:
      return "a list";
    case YAML::NodeType::Map:
      return "a map";
    default:
      return "an undefined value";
  }
}

std::string join(const std::vector<std::string>& v, const char* sep = ", ") {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : sep) + s;
  return out;
}

std::string range_text(const sdk::ParamSpec& s) {
  if (s.min && s.max) return fmt::format("[{:g}, {:g}]", *s.min, *s.max);
  if (s.min) return fmt::format(">= {:g}", *s.min);
  if (s.max) return fmt::format("<= {:g}", *s.max);
  return {};
}

void check_range(const sdk::ParamSpec& s, double v, const Where& w, const std::string& what,
                 const std::string& label) {
  if ((s.min && v < *s.min) || (s.max && v > *s.max))
    fail(w, fmt::format("{}: {} {:g} is out of range {}", what, label, v, range_text(s)));
}

double to_double(const YAML::Node& n, const Where& w, const std::string& what,
                 const std::string& label) {
  if (!n.IsScalar()) fail(w, fmt::format("{}: {} expects a number, got {}", what, label, show(n)));
  double v = 0;
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    fail(w, fmt::format("{}: {} expects a number, got {}", what, label, show(n)));
  }
  if (!std::isfinite(v))
    fail(w, fmt::format("{}: {} must be finite, got {}", what, label, show(n)));
  return v;
}

// "node 'f' (type): parameter 'k'"
std::string param_label(const std::string& key) { return "parameter '" + key + "'"; }

// The component's own rules between parameters (ComponentInfo::check), reported at the first
// named key written in the YAML, else at the node.
void run_check(const Resolved& r, RawSpec& spec) {
  if (!r.info->check) return;
  try {
    r.info->check(r.params);
  } catch (const sdk::ParamError& e) {
    for (const auto& key : e.keys())
      if (const RawParam* raw = spec.find(key))
        fail(raw->key_where, fmt::format("{}: {}: {}", r.what, param_label(key), e.what()));
    fail(spec.where,
         fmt::format("{}: {}{}", r.what,
                     e.keys().empty() ? "" : param_label(e.keys().front()) + ": ", e.what()));
  } catch (const std::exception& e) {
    fail(spec.where, fmt::format("{}: {}", r.what, e.what()));
  }
}

}  // namespace

RawParam* RawSpec::find(const std::string& key) {
  for (auto& [k, v] : params)
    if (k == key) return &v;
  return nullptr;
}

void parse_params_map(const YAML::Node& map, const std::string& file, RawSpec& spec) {
  if (!map.IsDefined() || map.IsNull()) return;
  if (!map.IsMap())
    fail(Where::of(file, map), "'params' must be a map of key: value, got " + show(map));
  for (auto it = map.begin(); it != map.end(); ++it) {
    if (!it->first.IsScalar()) fail(Where::of(file, it->first), "parameter names must be strings");
    const std::string key = it->first.Scalar();
    if (spec.find(key)) fail(Where::of(file, it->first), "parameter '" + key + "' is given twice");
    RawParam p;
    p.value = it->second;
    p.where = Where::of(file, it->second);
    if (p.where.line == 0) p.where = Where::of(file, it->first);
    p.key_where = Where::of(file, it->first);
    spec.params.emplace_back(key, std::move(p));
  }
}

std::shared_ptr<RawSpec> parse_component_value(const RawParam& p, const std::string& file) {
  auto spec = std::make_shared<RawSpec>();
  spec->where = p.where;
  const YAML::Node& v = p.value;
  if (v.IsScalar()) {
    spec->type = v.Scalar();
    spec->type_where = p.where;
    return spec;
  }
  if (!v.IsMap())
    fail(p.where,
         "a component parameter is a type name or {type: ..., params: {...}}, got " + show(v));
  // A --set value has no file: its positions are the override's.
  const bool from_override = !p.where.override.empty();
  auto where_of = [&](const YAML::Node& n) { return from_override ? p.where : Where::of(file, n); };
  YAML::Node params;
  for (auto it = v.begin(); it != v.end(); ++it) {
    const std::string key = it->first.IsScalar() ? it->first.Scalar() : "";
    if (key == "type") {
      if (!it->second.IsScalar())
        fail(where_of(it->second), "component 'type' must be a type name, got " + show(it->second));
      spec->type = it->second.Scalar();
      spec->type_where = where_of(it->second);
    } else if (key == "params") {
      params = it->second;
    } else {
      fail(where_of(it->first), "unknown key '" + key + "' in a component value" +
                                    did_you_mean(key, {"type", "params"}) +
                                    "; allowed: type, params");
    }
  }
  if (spec->type.empty()) fail(p.where, "component value has no 'type'");
  if (params.IsDefined()) {
    if (from_override) {
      RawSpec tmp;
      parse_params_map(params, "", tmp);
      for (auto& [k, rp] : tmp.params) {
        rp.where = p.where;
        rp.key_where = p.where;
        spec->params.emplace_back(k, std::move(rp));
      }
    } else {
      parse_params_map(params, file, *spec);
    }
  }
  return spec;
}

std::string format_value(const sdk::ParamValue& v) {
  struct V {
    std::string operator()(bool b) const { return b ? "true" : "false"; }
    std::string operator()(std::int64_t i) const { return std::to_string(i); }
    std::string operator()(double d) const {
      std::string s = fmt::format("{:g}", d);
      if (s.find_first_of(".e") == std::string::npos && s != "inf" && s != "-inf") s += ".0";
      return s;
    }
    std::string operator()(const std::string& s) const { return s.empty() ? "\"\"" : s; }
    std::string operator()(const std::vector<double>& l) const {
      std::string out = "[";
      for (std::size_t i = 0; i < l.size(); ++i) out += (i ? ", " : "") + fmt::format("{:g}", l[i]);
      return out + "]";
    }
    // Quoted where a YAML flow list would read the element otherwise (empty, ',', ':', ...).
    std::string operator()(const std::vector<std::string>& l) const {
      std::string out = "[";
      for (std::size_t i = 0; i < l.size(); ++i) {
        const std::string& e = l[i];
        const bool quote = e.empty() || e.find_first_of(":{}[],#&*!|>'\"%@` ") != std::string::npos;
        out += (i ? ", " : "") + (quote ? "'" + e + "'" : e);
      }
      return out + "]";
    }
  };
  return std::visit(V{}, v);
}

namespace {

// The type's kind fits where it is named: a graph node, or the kind a component parameter needs.
void check_kind(const PluginRegistry& registry, const RawSpec& spec, const std::string& what,
                const sdk::ComponentInfo& info, const std::string& required_kind,
                bool must_be_node) {
  const std::string kind = sdk::to_string(info.kind);
  if (must_be_node && !sdk::is_node_kind(info.kind))
    fail(spec.type_where, fmt::format("{}: '{}' is a {} component, not a pipeline node; name it in "
                                      "a component parameter of a node instead",
                                      what, spec.type, kind));
  if (required_kind.empty() || lower(required_kind) == kind) return;
  std::vector<std::string> ok;
  for (const auto& t : registry.types())
    if (sdk::to_string(registry.find(t)->kind) == lower(required_kind)) ok.push_back(t);
  fail(spec.type_where,
       fmt::format("{}: '{}' is a {} component, expected a {}{}", what, spec.type, kind,
                   required_kind, ok.empty() ? "" : " (one of: " + join(ok) + ")"));
}

void check_unknown_keys(const RawSpec& spec, const sdk::ComponentInfo& info,
                        const std::string& what) {
  std::vector<std::string> keys;
  for (const auto& ps : info.params) keys.push_back(ps.key);
  for (const auto& [key, raw] : spec.params) {
    if (std::find(keys.begin(), keys.end(), key) == keys.end())
      fail(raw.key_where,
           fmt::format("{}: unknown parameter '{}'{}; known: {}", what, key,
                       did_you_mean(key, keys), keys.empty() ? "(none)" : join(keys)));
  }
}

// A parameter the YAML does not set: its default (a Component's default type, resolved), or an
// error when it is required.
void resolve_default(const PluginRegistry& registry, const RawSpec& spec, const std::string& name,
                     const sdk::ParamSpec& ps, Resolved& r) {
  const std::string label = param_label(ps.key);
  if (ps.type == sdk::ParamType::Component) {
    std::string def;
    if (ps.default_value) def = std::get<std::string>(*ps.default_value);
    if (def.empty()) {
      if (ps.required)
        fail(spec.where, fmt::format("{}: missing required {} ({} component)", r.what, label,
                                     ps.component_kind));
      return;
    }
    RawSpec sub;
    sub.type = def;
    sub.type_where = spec.where;
    sub.where = spec.where;
    r.params.set(ps.key, def);
    r.components.emplace_back(
        ps.key, resolve(registry, sub, name + "." + ps.key, ps.component_kind, false));
    return;
  }
  if (ps.default_value) {
    r.params.set(ps.key, *ps.default_value);
  } else if (ps.required) {
    fail(spec.where,
         fmt::format("{}: missing required {} ({}{}{})", r.what, label, sdk::to_string(ps.type),
                     ps.description.empty() ? "" : ": ", ps.description));
  }
}

bool to_bool(const YAML::Node& v, const Where& w, const std::string& what,
             const std::string& label) {
  if (!v.IsScalar()) fail(w, fmt::format("{}: {} expects bool, got {}", what, label, show(v)));
  try {
    return v.as<bool>();
  } catch (const YAML::Exception&) {
    fail(w, fmt::format("{}: {} expects bool (true/false), got {}", what, label, show(v)));
  }
}

std::int64_t to_int(const YAML::Node& v, const Where& w, const std::string& what,
                    const std::string& label) {
  if (!v.IsScalar()) fail(w, fmt::format("{}: {} expects int, got {}", what, label, show(v)));
  try {
    return v.as<std::int64_t>();
  } catch (const YAML::Exception&) {
    fail(w, fmt::format("{}: {} expects int, got {}", what, label, show(v)));
  }
}

std::string to_choice(const sdk::ParamSpec& ps, const YAML::Node& v, const Where& w,
                      const std::string& what, const std::string& label) {
  if (!v.IsScalar()) fail(w, fmt::format("{}: {} expects a string, got {}", what, label, show(v)));
  const std::string s = v.Scalar();
  if (!ps.choices.empty() && std::find(ps.choices.begin(), ps.choices.end(), s) == ps.choices.end())
    fail(w, fmt::format("{}: {} must be one of {}, got '{}'{}", what, label, join(ps.choices), s,
                        did_you_mean(s, ps.choices)));
  return s;
}

std::vector<double> to_list(const sdk::ParamSpec& ps, const YAML::Node& v, const Where& w,
                            const std::string& what, const std::string& label) {
  if (!v.IsSequence())
    fail(w, fmt::format("{}: {} expects a list of numbers, got {}", what, label, show(v)));
  std::vector<double> list;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const Where ew = w.override.empty() ? Where::of(w.file, v[i]) : w;
    const std::string el = fmt::format("{} element {}", label, i);
    const double d = to_double(v[i], ew, what, el);
    check_range(ps, d, ew, what, el);
    list.push_back(d);
  }
  if (ps.list_size >= 0 && static_cast<int>(list.size()) != ps.list_size)
    fail(w,
         fmt::format("{}: {} expects {} numbers, got {}", what, label, ps.list_size, list.size()));
  return list;
}

std::vector<std::string> to_strings(const sdk::ParamSpec& ps, const YAML::Node& v, const Where& w,
                                    const std::string& what, const std::string& label) {
  if (!v.IsSequence())
    fail(w, fmt::format("{}: {} expects a list of strings, got {}", what, label, show(v)));
  std::vector<std::string> list;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const Where ew = w.override.empty() ? Where::of(w.file, v[i]) : w;
    list.push_back(to_choice(ps, v[i], ew, what, fmt::format("{} element {}", label, i)));
  }
  if (ps.list_size >= 0 && static_cast<int>(list.size()) != ps.list_size)
    fail(w,
         fmt::format("{}: {} expects {} strings, got {}", what, label, ps.list_size, list.size()));
  return list;
}

// A parameter the YAML (or --set) sets, checked against its ParamSpec.
void resolve_value(const PluginRegistry& registry, const std::string& name,
                   const sdk::ParamSpec& ps, RawParam& raw, Resolved& r) {
  const std::string label = param_label(ps.key);
  const std::string& what = r.what;
  const YAML::Node& v = raw.value;
  const Where& w = raw.where;
  if (ps.type != sdk::ParamType::Component && !raw.spec && v.IsNull())
    fail(w, fmt::format("{}: {} has no value (expects {})", what, label, sdk::to_string(ps.type)));
  switch (ps.type) {
    case sdk::ParamType::Bool:
      r.params.set(ps.key, to_bool(v, w, what, label));
      break;
    case sdk::ParamType::Int: {
      const std::int64_t i = to_int(v, w, what, label);
      check_range(ps, static_cast<double>(i), w, what, label);
      r.params.set(ps.key, i);
      break;
    }
    case sdk::ParamType::Double: {
      const double d = to_double(v, w, what, label);
      check_range(ps, d, w, what, label);
      r.params.set(ps.key, d);
      break;
    }
    case sdk::ParamType::String:
      r.params.set(ps.key, to_choice(ps, v, w, what, label));
      break;
    case sdk::ParamType::DoubleList:
      r.params.set(ps.key, to_list(ps, v, w, what, label));
      break;
    case sdk::ParamType::StringList:
      r.params.set(ps.key, to_strings(ps, v, w, what, label));
      break;
    case sdk::ParamType::Component:
      if (!raw.spec) {
        if (v.IsNull())
          fail(w, fmt::format("{}: {} has no value (expects a {} component type)", what, label,
                              ps.component_kind));
        raw.spec = parse_component_value(raw, w.file);
      }
      r.params.set(ps.key, raw.spec->type);
      r.components.emplace_back(
          ps.key, resolve(registry, *raw.spec, name + "." + ps.key, ps.component_kind, false));
      break;
  }
}

}  // namespace

std::shared_ptr<Resolved> resolve(const PluginRegistry& registry, RawSpec& spec,
                                  const std::string& name, const std::string& required_kind,
                                  bool must_be_node) {
  const sdk::ComponentInfo* info = registry.find(spec.type);
  if (!info) fail(spec.type_where, unknown_type_message(registry, spec.type));
  auto r = std::make_shared<Resolved>();
  r->info = info;
  r->where = spec.where;
  r->what = std::string(must_be_node ? "node '" : "component '") + name + "' (" + spec.type + ")";
  check_kind(registry, spec, r->what, *info, required_kind, must_be_node);
  check_unknown_keys(spec, *info, r->what);
  for (const auto& ps : info->params) {
    RawParam* raw = spec.find(ps.key);
    if (raw)
      resolve_value(registry, name, ps, *raw, *r);
    else
      resolve_default(registry, spec, name, ps, *r);
  }
  run_check(*r, spec);
  return r;
}

std::shared_ptr<sdk::Component> instantiate(const Resolved& r, const std::string& name,
                                            const sdk::Config& base,
                                            std::vector<Created>& created) {
  sdk::Config cfg = base;
  cfg.name = name;
  cfg.params = r.params;
  cfg.components.clear();
  for (const auto& [key, sub] : r.components)
    cfg.components[key] = instantiate(*sub, name + "." + key, base, created);
  std::shared_ptr<sdk::Component> c;
  try {
    c = std::shared_ptr<sdk::Component>(r.info->factory());
  } catch (const std::exception& e) {
    throw RuntimeError(one_line(r.what + ": factory threw: " + e.what()));
  }
  if (!c) throw RuntimeError(r.what + ": factory returned nothing");
  install_logger(cfg);
  try {
    c->configure(cfg);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(one_line(r.where.prefix() + r.what + ": " + e.what()));
  } catch (const std::exception& e) {
    throw RuntimeError(one_line(r.what + ": configure failed: " + e.what()));
  } catch (...) {
    throw RuntimeError(r.what + ": configure failed with an unknown exception");
  }
  created.push_back({name, c});
  return c;
}

}  // namespace detail

std::string unknown_type_message(const PluginRegistry& registry, const std::string& type) {
  // The suggestion is a loaded type, also when the typo is nearest to one's old name.
  std::vector<std::string> names = registry.types();
  for (const auto& t : registry.types())
    if (const auto dot = t.rfind('.'); dot != std::string::npos)
      names.push_back("tpsc" + t.substr(dot));
  std::string hint = detail::closest(type, names);
  if (!hint.empty() && !registry.find(hint)) hint.clear();
  if (!hint.empty()) hint = registry.find(hint)->type;
  std::string msg = "unknown component type '" + type + "'" +
                    (hint.empty() ? std::string() : " (did you mean '" + hint + "'?)");
  msg += "; run `tpsc plugins` to list the loaded types";
  if (!registry.errors().empty())
    msg += fmt::format(" ({} plugin file(s) failed to load, see the warnings)",
                       registry.errors().size());
  return msg;
}

namespace {

std::shared_ptr<detail::Resolved> resolve_inline(const PluginRegistry& registry,
                                                 const std::string& type,
                                                 const std::string& yaml_params) {
  YAML::Node n;
  try {
    n = YAML::Load(yaml_params);
  } catch (const YAML::ParserException& e) {
    throw ConfigError(detail::one_line(fmt::format("parameters of '{}': line {}:{}: {}", type,
                                                   e.mark.line + 1, e.mark.column + 1, e.msg)));
  }
  detail::RawSpec spec;
  spec.type = type;
  if (!n.IsNull() && !n.IsMap())
    throw ConfigError("parameters of '" + type + "' must be a YAML map, got '" + yaml_params + "'");
  detail::parse_params_map(n, "", spec);
  return detail::resolve(registry, spec, type, "", false);
}

}  // namespace

void check_component(const PluginRegistry& registry, const std::string& type,
                     const std::string& yaml_params) {
  resolve_inline(registry, type, yaml_params);
}

std::shared_ptr<sdk::Component> create_component(const PluginRegistry& registry,
                                                 const std::string& type,
                                                 const std::string& yaml_params,
                                                 std::uint64_t seed) {
  auto r = resolve_inline(registry, type, yaml_params);
  sdk::Config base;
  base.seed = seed;
  boost::system::error_code ec;
  const std::string cwd = boost::filesystem::current_path(ec).string();
  base.pipeline_dir = cwd;
  base.data_path = default_data_path(cwd);
  base.host = &ProcessHost::instance();
  std::vector<detail::Created> created;
  auto component = detail::instantiate(*r, type, base, created);
  ProcessHost::instance().apply_memory_policy(MemorySetting::Auto);
  return component;
}

}  // namespace tpsc::fw
