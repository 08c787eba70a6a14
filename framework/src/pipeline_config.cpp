// Pipelines, configuration: the YAML file (top-level keys, nodes) and the --set overrides.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <boost/filesystem.hpp>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

#include "pipeline_def.h"

namespace tpsc::fw::detail {

namespace {

const std::vector<std::string> kTopKeys = {"name",        "description", "seed",     "frames",
                                           "nodes",       "connections", "prefetch", "deadline_ms",
                                           "on_deadline", "memory",      "live",     "parallel"};
const std::vector<std::string> kNodeKeys = {"name", "type", "params", "deadline_ms", "on_deadline"};
const std::vector<std::string> kDeadlinePolicies = {"skip", "fail"};

// `deadline_ms:` (top level or a node's): a positive number of milliseconds.
double parse_deadline(const YAML::Node& v, const Where& w) {
  double d = -1;
  try {
    d = v.as<double>();
  } catch (const YAML::Exception&) {
  }
  if (!(d > 0) || !std::isfinite(d))
    fail(w, "'deadline_ms' must be a positive number of milliseconds");
  return d;
}

// `on_deadline:`: what a missed deadline does (docs/reliability.md, "Fault injection").
std::string parse_policy(const YAML::Node& v, const Where& w) {
  const std::string p = v.IsScalar() ? v.Scalar() : std::string();
  if (std::find(kDeadlinePolicies.begin(), kDeadlinePolicies.end(), p) == kDeadlinePolicies.end())
    fail(w, "'on_deadline' must be skip or fail, got '" + p + "'" +
                did_you_mean(p, kDeadlinePolicies));
  return p;
}

// `memory:`: the heap policy of the run (tpsc/framework/process.h).
MemorySetting parse_memory(const YAML::Node& v, const Where& w) {
  try {
    return parse_memory_setting(v.IsScalar() ? v.Scalar() : std::string());
  } catch (const std::invalid_argument& e) {
    fail(w, e.what());
  }
}

// `prefetch:`: an integer in [0, kMaxPrefetch].
int parse_prefetch(const YAML::Node& v, const Where& w, const std::string& what) {
  int f = -1;
  try {
    f = v.as<int>();
  } catch (const YAML::Exception&) {
  }
  if (f < 0 || f > kMaxPrefetch)
    fail(w, fmt::format("{} must be an integer in [0, {}] (0 = off)", what, kMaxPrefetch));
  return f;
}

// `parallel:`: an integer in [1, kMaxParallel] (1 = one node after the other).
int parse_parallel(const YAML::Node& v, const Where& w, const std::string& what) {
  int n = 0;
  try {
    n = v.as<int>();
  } catch (const YAML::Exception&) {
  }
  if (n < 1 || n > kMaxParallel)
    fail(w, fmt::format("{} must be an integer in [1, {}] (threads; 1 = one node after the other)",
                        what, kMaxParallel));
  return n;
}

bool valid_name(const std::string& s) {
  if (s.empty() || !(std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_')) return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
  return true;
}

std::string read_pipeline_text(const std::string& path) {
  boost::system::error_code ec;
  if (boost::filesystem::is_directory(path, ec))
    throw ConfigError(path + ": cannot read pipeline: is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw ConfigError(path + ": cannot read pipeline: " + std::strerror(errno ? errno : ENOENT));
  std::stringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ConfigError(path + ": cannot read pipeline: read error");
  return ss.str();
}

YAML::Node parse_root(const std::string& path, const std::string& text) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    fail(Where::of(path, e.mark), "YAML syntax error: " + e.msg);
  }
  if (!root.IsDefined() || root.IsNull())
    fail(Where{path, 0, 0, {}}, "the pipeline is empty; expected a map with 'nodes:'");
  if (!root.IsMap())
    fail(Where::of(path, root), "a pipeline must be a YAML map with 'nodes:' (and 'connections:')");
  check_keys(root, kTopKeys, path, "top-level");
  return root;
}

// The top-level keys other than nodes and connections.
void parse_run_keys(PipelineDef& m, const YAML::Node& root) {
  const std::string& path = m.path;
  auto at = [&](const char* key) { return Where::of(path, root[key]); };
  if (root["name"]) m.name = scalar(root["name"], path, "'name'");
  if (root["seed"]) {
    try {
      m.seed = root["seed"].as<std::uint64_t>();
    } catch (const YAML::Exception&) {
      fail(at("seed"), "'seed' must be a non-negative integer");
    }
  }
  if (root["frames"]) {
    int f = -1;
    try {
      f = root["frames"].as<int>();
    } catch (const YAML::Exception&) {
    }
    if (f < 1) fail(at("frames"), "'frames' must be a positive integer");
    m.frames = f;
  }
  if (root["prefetch"]) m.prefetch = parse_prefetch(root["prefetch"], at("prefetch"), "'prefetch'");
  if (root["parallel"]) m.parallel = parse_parallel(root["parallel"], at("parallel"), "'parallel'");
  if (root["live"]) {
    try {
      m.live = root["live"].as<bool>();
    } catch (const YAML::Exception&) {
      fail(at("live"), "'live' must be true or false");
    }
  }
  if (root["deadline_ms"]) m.deadline_ms = parse_deadline(root["deadline_ms"], at("deadline_ms"));
  if (root["on_deadline"]) m.on_deadline = parse_policy(root["on_deadline"], at("on_deadline"));
  if (root["memory"]) m.memory = parse_memory(root["memory"], at("memory"));
}

// --seed and --frames win over the file.
void apply_run_options(PipelineDef& m, const RunOptions& options) {
  if (options.seed) m.seed = *options.seed;
  if (options.frames) {
    if (*options.frames < 0) throw ConfigError("--frames must be >= 0");
    m.frames = *options.frames;
  }
}

NodeDef parse_node(const YAML::Node& n, const std::string& path) {
  if (!n.IsMap())
    fail(Where::of(path, n), "a node must be a map {name: ..., type: ..., params: {...}}");
  check_keys(n, kNodeKeys, path, "node");
  NodeDef def;
  def.where = Where::of(path, n);
  if (!n["name"]) fail(def.where, "node has no 'name'");
  if (!n["type"]) fail(def.where, "node has no 'type'");
  def.name = scalar(n["name"], path, "node 'name'");
  def.name_where = Where::of(path, n["name"]);
  if (!valid_name(def.name))
    fail(def.name_where, "node name '" + def.name +
                             "' must start with a letter or '_' and hold only letters, digits, "
                             "'_' and '-' (no dots)");
  def.spec.type = scalar(n["type"], path, "node 'type'");
  def.spec.type_where = Where::of(path, n["type"]);
  def.spec.where = def.where;
  if (n["params"]) parse_params_map(n["params"], path, def.spec);
  if (n["deadline_ms"])
    def.deadline_ms = parse_deadline(n["deadline_ms"], Where::of(path, n["deadline_ms"]));
  if (n["on_deadline"])
    def.on_deadline = parse_policy(n["on_deadline"], Where::of(path, n["on_deadline"]));
  return def;
}

void parse_nodes(PipelineDef& m, const YAML::Node& nodes) {
  const std::string& path = m.path;
  if (!nodes) fail(Where{path, 1, 1, {}}, "the pipeline has no 'nodes:' list");
  if (!nodes.IsSequence() || nodes.size() == 0)
    fail(Where::of(path, nodes), "'nodes' must be a non-empty list of {name, type, params}");
  std::map<std::string, int> seen_line;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    NodeDef def = parse_node(nodes[i], path);
    if (seen_line.count(def.name))
      fail(def.name_where, fmt::format("duplicate node name '{}' (first defined at line {})",
                                       def.name, seen_line[def.name]));
    seen_line[def.name] = def.name_where.line;
    m.nodes.push_back(std::move(def));
  }
}

// --set for the scheduler's top-level keys (not node parameters); false for any other key.
bool override_run_key(PipelineDef& m, const std::string& lhs, const std::string& rhs,
                      const Where& w) {
  const bool known = lhs == "prefetch" || lhs == "parallel" || lhs == "deadline_ms" ||
                     lhs == "on_deadline" || lhs == "memory";
  if (!known) return false;
  YAML::Node v;
  try {
    v = YAML::Load(rhs);
  } catch (const YAML::ParserException&) {
  }
  if (lhs == "prefetch")
    m.prefetch = parse_prefetch(v, w, "prefetch");
  else if (lhs == "parallel")
    m.parallel = parse_parallel(v, w, "parallel");
  else if (lhs == "deadline_ms")
    m.deadline_ms = parse_deadline(v, w);
  else if (lhs == "on_deadline")
    m.on_deadline = parse_policy(v, w);
  else
    m.memory = parse_memory(v, w);
  return true;
}

std::vector<std::string> split_dotted(const std::string& lhs, const Where& w) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = lhs.find('.', start);
    parts.push_back(lhs.substr(start, dot == std::string::npos ? dot : dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  if (parts.size() < 2 ||
      std::any_of(parts.begin(), parts.end(), [](auto& p) { return p.empty(); }))
    fail(w, "expected node.param=value (or node.component.param=value)");
  return parts;
}

// The held component that `key` (a Component parameter of `spec`) names, expanded from its
// default type when the file does not set it.
RawSpec* held_component(RawSpec* spec, const std::string& key, const std::string& owner,
                        const std::string& lhs, const PluginRegistry& registry,
                        const std::string& file, const Where& w) {
  const sdk::ComponentInfo* info = registry.find(spec->type);
  if (!info) fail(spec->type_where, unknown_type_message(registry, spec->type));
  const sdk::ParamSpec* ps = nullptr;
  std::vector<std::string> keys;
  for (const auto& p : info->params) {
    keys.push_back(p.key);
    if (p.key == key) ps = &p;
  }
  if (!ps)
    fail(w, fmt::format("{} ({}) has no parameter '{}'{}", owner, spec->type, key,
                        did_you_mean(key, keys)));
  if (ps->type != sdk::ParamType::Component)
    fail(w, fmt::format("{} ({}): '{}' is a {} parameter, not a component; cannot set '{}'", owner,
                        spec->type, key, sdk::to_string(ps->type), lhs));
  RawParam* raw = spec->find(key);
  if (!raw) {
    std::string def;
    if (ps->default_value) def = std::get<std::string>(*ps->default_value);
    if (def.empty())
      fail(w, fmt::format("{}: component parameter '{}' has no type; set {}.{}=TYPE first", owner,
                          key, lhs.substr(0, lhs.rfind('.')), key));
    RawParam p;
    p.value = YAML::Node(def);
    p.where = w;
    p.key_where = w;
    spec->params.emplace_back(key, std::move(p));
    raw = spec->find(key);
  }
  if (!raw->spec) raw->spec = parse_component_value(*raw, file);
  return raw->spec.get();
}

// One --set "node.param=value" (or node.component.param=value, or a scheduler key).
void apply_override(PipelineDef& m, const std::string& text, const PluginRegistry& registry) {
  Where w;
  w.override = text;
  const std::size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0) fail(w, "expected node.param=value");
  const std::string lhs = text.substr(0, eq), rhs = text.substr(eq + 1);
  if (override_run_key(m, lhs, rhs, w)) return;
  const std::vector<std::string> parts = split_dotted(lhs, w);
  const int idx = m.index_of(parts[0]);
  if (idx < 0)
    fail(w, "no node named '" + parts[0] + "'" + did_you_mean(parts[0], m.names()) +
                "; nodes: " + join(m.names()));
  YAML::Node value;
  try {
    value = YAML::Load(rhs);
  } catch (const YAML::ParserException& e) {
    fail(w, "cannot parse the value as YAML: " + e.msg);
  }
  RawSpec* spec = &m.nodes[idx].spec;
  std::string owner = "node '" + parts[0] + "'";
  std::string path_so_far = parts[0];
  for (std::size_t i = 1; i + 1 < parts.size(); ++i) {
    spec = held_component(spec, parts[i], owner, lhs, registry, m.path, w);
    path_so_far += "." + parts[i];
    owner = "component '" + path_so_far + "'";
  }
  RawParam* raw = spec->find(parts.back());
  if (!raw) {
    spec->params.emplace_back(parts.back(), RawParam{});
    raw = &spec->params.back().second;
  }
  raw->value = value;
  raw->spec.reset();
  raw->where = w;
  raw->key_where = w;
}

void check_has_source(const PipelineDef& m) {
  for (const auto& d : m.nodes)
    if (d.resolved->info->kind == sdk::ComponentKind::Source) return;
  if (!m.frames)
    fail(Where{m.path, 0, 0, {}},
         "the pipeline has no source node and no 'frames:' limit; it would never end");
}

// A node written with a type's old name runs under the new one; the user is told once per node.
void warn_renamed_type(RawSpec& spec) {
  const std::string now = PluginRegistry::renamed_type(spec.type);
  if (now.empty()) return;
  spdlog::warn(
      "{}type '{}' is now named '{}' (the old name still works; docs/plugin-guide.md, "
      "\"Type names\")",
      spec.type_where.prefix(), spec.type, now);
  spec.type = now;
}

}  // namespace

int PipelineDef::index_of(const std::string& n) const {
  for (std::size_t i = 0; i < nodes.size(); ++i)
    if (nodes[i].name == n) return static_cast<int>(i);
  return -1;
}

std::vector<std::string> PipelineDef::names() const {
  std::vector<std::string> v;
  for (const auto& n : nodes) v.push_back(n.name);
  return v;
}

std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
  return out;
}

void check_keys(const YAML::Node& map, const std::vector<std::string>& allowed,
                const std::string& file, const std::string& context) {
  std::map<std::string, int> seen;
  for (auto it = map.begin(); it != map.end(); ++it) {
    const std::string key = it->first.IsScalar() ? it->first.Scalar() : "?";
    const Where kw = Where::of(file, it->first);
    if (seen.count(key))
      fail(kw,
           fmt::format("{} key '{}' is given twice (first at line {})", context, key, seen[key]));
    seen[key] = kw.line;
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end())
      fail(kw, fmt::format("unknown {} key '{}'{}; allowed: {}", context, key,
                           did_you_mean(key, allowed), join(allowed)));
  }
}

std::string scalar(const YAML::Node& n, const std::string& file, const std::string& what) {
  if (!n.IsScalar())
    fail(Where::of(file, n), what + " must be a string" + (n.IsNull() ? " (it is empty)" : ""));
  return n.Scalar();
}

PipelineDef load_pipeline(const std::string& path, const PluginRegistry& registry,
                          const RunOptions& options) {
  namespace bfs = boost::filesystem;
  PipelineDef m;
  m.path = path;
  m.options = options;
  const std::string text = read_pipeline_text(path);
  m.dir = bfs::absolute(bfs::path(path)).parent_path().lexically_normal().string();
  m.name = bfs::path(path).stem().string();
  const YAML::Node root = parse_root(path, text);
  parse_run_keys(m, root);
  apply_run_options(m, options);
  parse_nodes(m, root["nodes"]);
  // Unknown types are reported before overrides that would need their schema.
  for (auto& d : m.nodes) {
    if (!registry.find(d.spec.type))
      fail(d.spec.type_where, unknown_type_message(registry, d.spec.type));
    warn_renamed_type(d.spec);
  }
  for (const auto& o : options.overrides) apply_override(m, o, registry);
  for (auto& d : m.nodes) d.resolved = resolve(registry, d.spec, d.name, "", true);
  parse_connections(m, root["connections"]);
  check_graph(m);
  check_has_source(m);
  return m;
}

}  // namespace tpsc::fw::detail
