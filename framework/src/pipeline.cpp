// Pipelines: YAML parsing, --set overrides, graph construction and checks, the scheduler and
// metrics.
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <boost/filesystem.hpp>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <fstream>
#include <functional>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>
#include <numeric>
#include <set>
#include <sstream>
#include <thread>

#include "internal.h"

namespace tpsc::fw {

using detail::fail;
using detail::Where;

namespace {

struct NodeDef {
  std::string name;
  std::optional<double> deadline_ms;       // the node's own `deadline_ms:`
  std::optional<std::string> on_deadline;  // the node's own `on_deadline:`
  Where where;                             // the node's map
  Where name_where;                        // its name
  detail::RawSpec spec;
  std::shared_ptr<detail::Resolved> resolved;
};

struct Connection {
  int from = -1, to = -1;
  std::string from_port, to_port;
  int delay = 0;
  Where where, from_where, to_where;
};

const std::vector<std::string> kTopKeys = {"name",        "description", "seed",     "frames",
                                           "nodes",       "connections", "prefetch", "deadline_ms",
                                           "on_deadline", "live"};
constexpr int kDefaultPrefetch = 2;
constexpr int kMaxPrefetch = 64;
// A frame's stamp when no source sets one: 30 Hz, the rate of the sensors the method was made
// for (docs/architecture.md, "Stamps").
double fallback_stamp(int frame) { return frame / 30.0; }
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
                detail::did_you_mean(p, kDeadlinePolicies));
  return p;
}
const std::vector<std::string> kConnKeys = {"from", "to", "delay"};

std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
  return out;
}

bool valid_name(const std::string& s) {
  if (s.empty() || !(std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_')) return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
  return true;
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
      fail(Where::of(file, it->first),
           fmt::format("unknown {} key '{}'{}; allowed: {}", context, key,
                       detail::did_you_mean(key, allowed), join(allowed)));
  }
}

std::string scalar(const YAML::Node& n, const std::string& file, const std::string& what) {
  if (!n.IsScalar())
    fail(Where::of(file, n), what + " must be a string" + (n.IsNull() ? " (it is empty)" : ""));
  return n.Scalar();
}

double median_of(std::vector<double> v) {
  if (v.empty()) return 0;
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + m, v.end());
  double hi = v[m];
  if (v.size() % 2) return hi;
  return 0.5 * (hi + *std::max_element(v.begin(), v.begin() + m));
}

void set_nested(nlohmann::json& obj, const std::string& dotted, nlohmann::json value) {
  nlohmann::json* cur = &obj;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = dotted.find('.', start);
    const std::string part = dotted.substr(start, dot == std::string::npos ? dot : dot - start);
    if (!cur->is_object()) *cur = nlohmann::json::object();
    if (dot == std::string::npos) {
      (*cur)[part] = std::move(value);
      return;
    }
    cur = &(*cur)[part];
    start = dot + 1;
  }
}

}  // namespace

struct Pipeline::Impl {
  std::string path, dir, name;
  std::uint64_t seed = 1;
  std::optional<int> frames;
  std::optional<int> prefetch;        // the pipeline's `prefetch:` (or --set prefetch=N)
  std::optional<double> deadline_ms;  // every node's, unless its own is set
  std::string on_deadline = "skip";
  // `live: true` (docs/live.md): the sources stream without end. A stop request (SIGINT/SIGTERM)
  // ends the run cleanly; a Source that returns true with no output has nothing yet (the loop
  // asks again, same frame index); no prefetch (the newest frame, never a queued one); the
  // progress line is left to the sinks' status lines.
  bool live = false;
  RunOptions options;
  std::vector<NodeDef> nodes;
  std::vector<Connection> conns;
  std::vector<int> order;

  int index_of(const std::string& n) const {
    for (std::size_t i = 0; i < nodes.size(); ++i)
      if (nodes[i].name == n) return static_cast<int>(i);
    return -1;
  }
  std::vector<std::string> names() const {
    std::vector<std::string> v;
    for (const auto& n : nodes) v.push_back(n.name);
    return v;
  }
  void apply_override(const std::string& text, const PluginRegistry& registry);
  void parse_connections(const YAML::Node& list);
  void check_graph();
};

void Pipeline::Impl::apply_override(const std::string& text, const PluginRegistry& registry) {
  Where w;
  w.override = text;
  const std::size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0) fail(w, "expected node.param=value");
  const std::string lhs = text.substr(0, eq), rhs = text.substr(eq + 1);
  if (lhs == "prefetch") {  // the scheduler's top-level key, not a node parameter
    int v = -1;
    try {
      v = YAML::Load(rhs).as<int>();
    } catch (const YAML::Exception&) {
    }
    if (v < 0 || v > kMaxPrefetch)
      fail(w, fmt::format("prefetch must be an integer in [0, {}] (0 = off)", kMaxPrefetch));
    prefetch = v;
    return;
  }
  if (lhs == "deadline_ms" || lhs == "on_deadline") {  // scheduler keys too
    YAML::Node v;
    try {
      v = YAML::Load(rhs);
    } catch (const YAML::ParserException&) {
    }
    if (lhs == "deadline_ms")
      deadline_ms = parse_deadline(v, w);
    else
      on_deadline = parse_policy(v, w);
    return;
  }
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
  const int idx = index_of(parts[0]);
  if (idx < 0)
    fail(w, "no node named '" + parts[0] + "'" + detail::did_you_mean(parts[0], names()) +
                "; nodes: " + join(names()));
  YAML::Node value;
  try {
    value = YAML::Load(rhs);
  } catch (const YAML::ParserException& e) {
    fail(w, "cannot parse the value as YAML: " + e.msg);
  }
  detail::RawSpec* spec = &nodes[idx].spec;
  std::string owner = "node '" + parts[0] + "'";
  for (std::size_t i = 1; i + 1 < parts.size(); ++i) {
    const std::string& key = parts[i];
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
                          detail::did_you_mean(key, keys)));
    if (ps->type != sdk::ParamType::Component)
      fail(w, fmt::format("{} ({}): '{}' is a {} parameter, not a component; cannot set '{}'",
                          owner, spec->type, key, sdk::to_string(ps->type), lhs));
    detail::RawParam* raw = spec->find(key);
    if (!raw) {
      std::string def;
      if (ps->default_value) def = std::get<std::string>(*ps->default_value);
      if (def.empty())
        fail(w, fmt::format("{}: component parameter '{}' has no type; set {}.{}=TYPE first", owner,
                            key, lhs.substr(0, lhs.rfind('.')), key));
      detail::RawParam p;
      p.value = YAML::Node(def);
      p.where = w;
      p.key_where = w;
      spec->params.emplace_back(key, std::move(p));
      raw = spec->find(key);
    }
    if (!raw->spec) raw->spec = detail::parse_component_value(*raw, path);
    spec = raw->spec.get();
    std::string path_so_far = parts[0];
    for (std::size_t j = 1; j <= i; ++j) path_so_far += "." + parts[j];
    owner = "component '" + path_so_far + "'";
  }
  const std::string& last = parts.back();
  detail::RawParam* raw = spec->find(last);
  if (!raw) {
    spec->params.emplace_back(last, detail::RawParam{});
    raw = &spec->params.back().second;
  }
  raw->value = value;
  raw->spec.reset();
  raw->where = w;
  raw->key_where = w;
}

void Pipeline::Impl::parse_connections(const YAML::Node& list) {
  if (!list.IsDefined() || list.IsNull()) return;
  if (!list.IsSequence())
    fail(Where::of(path, list), "'connections' must be a list of {from: node.port, to: node.port}");
  std::map<std::pair<int, std::string>, int> input_used;  // -> connection index
  for (std::size_t i = 0; i < list.size(); ++i) {
    const YAML::Node c = list[i];
    if (!c.IsMap())
      fail(Where::of(path, c), "a connection must be a map {from: node.port, to: node.port}");
    check_keys(c, kConnKeys, path, "connection");
    Connection conn;
    conn.where = Where::of(path, c);
    for (const char* req : {"from", "to"})
      if (!c[req]) fail(conn.where, std::string("connection has no '") + req + "'");
    auto endpoint = [&](const char* key, bool output, int& node, std::string& port, Where& ew) {
      const YAML::Node v = c[key];
      ew = Where::of(path, v);
      const std::string s = scalar(v, path, std::string("connection '") + key + "'");
      const std::size_t dot = s.find('.');
      if (dot == std::string::npos || dot == 0 || dot + 1 == s.size())
        fail(ew, fmt::format("connection '{}' must be node.port, got '{}'", key, s));
      const std::string nn = s.substr(0, dot);
      port = s.substr(dot + 1);
      node = index_of(nn);
      if (node < 0)
        fail(ew, fmt::format("connection {}: no node named '{}'{}; nodes: {}", key, nn,
                             detail::did_you_mean(nn, names()), join(names())));
      const auto* info = nodes[node].resolved->info;
      const auto& ports = output ? info->outputs : info->inputs;
      std::vector<std::string> pn;
      for (const auto& p : ports) pn.push_back(p.name);
      if (std::find(pn.begin(), pn.end(), port) == pn.end())
        fail(ew, fmt::format("connection {}: node '{}' ({}) has no {} '{}'{}; {}s: {}", key, nn,
                             info->type, output ? "output" : "input", port,
                             detail::did_you_mean(port, pn), output ? "output" : "input",
                             pn.empty() ? "(none)" : join(pn)));
    };
    endpoint("from", true, conn.from, conn.from_port, conn.from_where);
    endpoint("to", false, conn.to, conn.to_port, conn.to_where);
    if (c["delay"]) {
      const YAML::Node d = c["delay"];
      int v = -1;
      try {
        v = d.as<int>();
      } catch (const YAML::Exception&) {
      }
      if (v != 0 && v != 1)
        fail(Where::of(path, d),
             "connection 'delay' must be 0 or 1, got " +
                 (d.IsScalar() ? "'" + d.Scalar() + "'" : std::string("a non-scalar")));
      conn.delay = v;
    }
    const auto* fi = nodes[conn.from].resolved->info;
    const auto* ti = nodes[conn.to].resolved->info;
    const sdk::PortSpec* op = nullptr;
    const sdk::PortSpec* ip = nullptr;
    for (const auto& p : fi->outputs)
      if (p.name == conn.from_port) op = &p;
    for (const auto& p : ti->inputs)
      if (p.name == conn.to_port) ip = &p;
    if (op->type != ip->type)
      fail(conn.where,
           fmt::format("port type mismatch: output '{}.{}' of node '{}' ({}) carries {}, but "
                       "input '{}.{}' of node '{}' ({}) takes {}",
                       nodes[conn.from].name, conn.from_port, nodes[conn.from].name, fi->type,
                       op->type, nodes[conn.to].name, conn.to_port, nodes[conn.to].name, ti->type,
                       ip->type));
    if (conn.from == conn.to && conn.delay == 0)
      fail(conn.where, fmt::format("cycle without a delayed edge: {0} -> {0}; add `delay: 1` to "
                                   "the connection",
                                   nodes[conn.from].name));
    const auto key = std::make_pair(conn.to, conn.to_port);
    auto used = input_used.find(key);
    if (used != input_used.end())
      fail(conn.where,
           fmt::format("input '{}.{}' is already connected (from '{}.{}' at line {}); "
                       "an input takes one connection",
                       nodes[conn.to].name, conn.to_port, nodes[conns[used->second].from].name,
                       conns[used->second].from_port, conns[used->second].where.line));
    input_used[key] = static_cast<int>(conns.size());
    conns.push_back(conn);
  }
}

void Pipeline::Impl::check_graph() {
  // Required inputs.
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const auto* info = nodes[i].resolved->info;
    for (const auto& in : info->inputs) {
      if (in.optional) continue;
      bool connected = false;
      for (const auto& c : conns)
        if (c.to == static_cast<int>(i) && c.to_port == in.name) connected = true;
      if (connected) continue;
      std::string hint;
      for (const auto& n : nodes)
        for (const auto& out : n.resolved->info->outputs)
          if (out.type == in.type && n.name != nodes[i].name && hint.empty())
            hint = fmt::format("; e.g. {{from: {}.{}, to: {}.{}}}", n.name, out.name, nodes[i].name,
                               in.name);
      fail(nodes[i].where,
           fmt::format("node '{}' ({}): required input '{}' ({}) is not connected{}", nodes[i].name,
                       info->type, in.name, in.type, hint));
    }
  }
  // Topological order over undelayed edges; ties broken by file order.
  const std::size_t n = nodes.size();
  std::vector<int> indeg(n, 0);
  std::vector<std::vector<int>> succ(n);
  for (const auto& c : conns)
    if (c.delay == 0) {
      succ[c.from].push_back(c.to);
      ++indeg[c.to];
    }
  std::set<int> ready;
  for (std::size_t i = 0; i < n; ++i)
    if (indeg[i] == 0) ready.insert(static_cast<int>(i));
  order.clear();
  while (!ready.empty()) {
    const int v = *ready.begin();
    ready.erase(ready.begin());
    order.push_back(v);
    for (int s : succ[v])
      if (--indeg[s] == 0) ready.insert(s);
  }
  if (order.size() == n) return;
  // Find one cycle among the remaining nodes.
  std::vector<int> state(n, 0), stack;
  std::vector<int> cycle;
  std::function<bool(int)> dfs = [&](int v) {
    state[v] = 1;
    stack.push_back(v);
    for (int s : succ[v]) {
      if (indeg[s] == 0) continue;
      if (state[s] == 1) {
        auto it = std::find(stack.begin(), stack.end(), s);
        cycle.assign(it, stack.end());
        return true;
      }
      if (state[s] == 0 && dfs(s)) return true;
    }
    stack.pop_back();
    state[v] = 2;
    return false;
  };
  for (std::size_t i = 0; i < n && cycle.empty(); ++i)
    if (indeg[i] > 0 && state[i] == 0) dfs(static_cast<int>(i));
  std::string text;
  for (int v : cycle) text += nodes[v].name + " -> ";
  text += nodes[cycle.front()].name;
  Where w = nodes[cycle.front()].where;
  for (const auto& c : conns)
    if (c.delay == 0 && c.from == cycle.front() && c.to == cycle[cycle.size() > 1 ? 1 : 0]) {
      w = c.where;
      break;
    }
  fail(w, "cycle without a delayed edge: " + text +
              "; add `delay: 1` to one of its connections (feedback from the previous frame)");
}

Pipeline::Pipeline() : impl_(std::make_unique<Impl>()) {}
Pipeline::Pipeline(Pipeline&&) noexcept = default;
Pipeline& Pipeline::operator=(Pipeline&&) noexcept = default;
Pipeline::~Pipeline() = default;

Pipeline Pipeline::load(const std::string& path, const PluginRegistry& registry,
                        const RunOptions& options) {
  namespace bfs = boost::filesystem;
  Pipeline p;
  Impl& m = *p.impl_;
  m.path = path;
  m.options = options;
  boost::system::error_code ec;
  if (bfs::is_directory(path, ec))
    throw ConfigError(path + ": cannot read pipeline: is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw ConfigError(path + ": cannot read pipeline: " + std::strerror(errno ? errno : ENOENT));
  std::stringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ConfigError(path + ": cannot read pipeline: read error");
  m.dir = bfs::absolute(bfs::path(path)).parent_path().lexically_normal().string();
  m.name = bfs::path(path).stem().string();

  YAML::Node root;
  try {
    root = YAML::Load(ss.str());
  } catch (const YAML::ParserException& e) {
    fail(Where::of(path, e.mark), "YAML syntax error: " + e.msg);
  }
  if (!root.IsDefined() || root.IsNull())
    fail(Where{path, 0, 0, {}}, "the pipeline is empty; expected a map with 'nodes:'");
  if (!root.IsMap())
    fail(Where::of(path, root), "a pipeline must be a YAML map with 'nodes:' (and 'connections:')");
  check_keys(root, kTopKeys, path, "top-level");
  if (root["name"]) m.name = scalar(root["name"], path, "'name'");
  if (root["seed"]) {
    try {
      m.seed = root["seed"].as<std::uint64_t>();
    } catch (const YAML::Exception&) {
      fail(Where::of(path, root["seed"]), "'seed' must be a non-negative integer");
    }
  }
  if (root["frames"]) {
    int f = -1;
    try {
      f = root["frames"].as<int>();
    } catch (const YAML::Exception&) {
    }
    if (f < 1) fail(Where::of(path, root["frames"]), "'frames' must be a positive integer");
    m.frames = f;
  }
  if (root["prefetch"]) {
    int f = -1;
    try {
      f = root["prefetch"].as<int>();
    } catch (const YAML::Exception&) {
    }
    if (f < 0 || f > kMaxPrefetch)
      fail(Where::of(path, root["prefetch"]),
           fmt::format("'prefetch' must be an integer in [0, {}] (0 = off)", kMaxPrefetch));
    m.prefetch = f;
  }
  if (root["live"]) {
    try {
      m.live = root["live"].as<bool>();
    } catch (const YAML::Exception&) {
      fail(Where::of(path, root["live"]), "'live' must be true or false");
    }
  }
  if (root["deadline_ms"])
    m.deadline_ms = parse_deadline(root["deadline_ms"], Where::of(path, root["deadline_ms"]));
  if (root["on_deadline"])
    m.on_deadline = parse_policy(root["on_deadline"], Where::of(path, root["on_deadline"]));
  if (options.seed) m.seed = *options.seed;
  if (options.frames) {
    if (*options.frames < 0) throw ConfigError("--frames must be >= 0");
    m.frames = *options.frames;
  }

  const YAML::Node nodes = root["nodes"];
  if (!nodes) fail(Where{path, 1, 1, {}}, "the pipeline has no 'nodes:' list");
  if (!nodes.IsSequence() || nodes.size() == 0)
    fail(Where::of(path, nodes), "'nodes' must be a non-empty list of {name, type, params}");
  std::map<std::string, int> seen_line;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const YAML::Node n = nodes[i];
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
    if (seen_line.count(def.name))
      fail(def.name_where, fmt::format("duplicate node name '{}' (first defined at line {})",
                                       def.name, seen_line[def.name]));
    seen_line[def.name] = def.name_where.line;
    def.spec.type = scalar(n["type"], path, "node 'type'");
    def.spec.type_where = Where::of(path, n["type"]);
    def.spec.where = def.where;
    if (n["params"]) detail::parse_params_map(n["params"], path, def.spec);
    if (n["deadline_ms"])
      def.deadline_ms = parse_deadline(n["deadline_ms"], Where::of(path, n["deadline_ms"]));
    if (n["on_deadline"])
      def.on_deadline = parse_policy(n["on_deadline"], Where::of(path, n["on_deadline"]));
    m.nodes.push_back(std::move(def));
  }
  // Unknown types are reported before overrides that would need their schema.
  for (auto& d : m.nodes)
    if (!registry.find(d.spec.type))
      fail(d.spec.type_where, unknown_type_message(registry, d.spec.type));
  for (const auto& o : options.overrides) m.apply_override(o, registry);
  for (auto& d : m.nodes) d.resolved = detail::resolve(registry, d.spec, d.name, "", true);
  m.parse_connections(root["connections"]);
  m.check_graph();
  bool has_source = false;
  for (const auto& d : m.nodes)
    if (d.resolved->info->kind == sdk::ComponentKind::Source) has_source = true;
  if (!has_source && !m.frames)
    fail(Where{path, 0, 0, {}},
         "the pipeline has no source node and no 'frames:' limit; it would "
         "never end");
  return p;
}

std::vector<std::string> Pipeline::node_names() const {
  std::vector<std::string> v;
  for (int i : impl_->order) v.push_back(impl_->nodes[i].name);
  return v;
}
const std::string& Pipeline::name() const { return impl_->name; }
const std::string& Pipeline::path() const { return impl_->path; }
std::size_t Pipeline::connection_count() const { return impl_->conns.size(); }
std::uint64_t Pipeline::seed() const { return impl_->seed; }

RunResult Pipeline::run() {
  namespace bfs = boost::filesystem;
  using clock = std::chrono::steady_clock;
  Impl& m = *impl_;
  const RunOptions& opt = m.options;
  const auto t_start = clock::now();
  RunResult result;

  sdk::Config base;
  base.seed = m.seed;
  base.pipeline_dir = m.dir;
  base.data_path = default_data_path(m.dir);
  if (!opt.out_dir.empty()) {
    boost::system::error_code ec;
    bfs::create_directories(opt.out_dir, ec);
    if (ec || !bfs::is_directory(opt.out_dir))
      throw RuntimeError("cannot create output directory '" + opt.out_dir + "': " + ec.message());
    base.out_dir = bfs::absolute(opt.out_dir).lexically_normal().string();
  }

  const std::size_t n = m.nodes.size();
  std::vector<detail::Created> created;
  std::vector<std::shared_ptr<sdk::Node>> inst(n);
  std::vector<std::vector<double>> times(n);
  std::exception_ptr failure;
  std::string error_text;
  int frames_done = 0;
  bool stopped_by_signal = false;  // live: the run ended on a stop request
  double loop_s = 0;
  double first_s = 0;  // end of frame 0 (the filter starts; no feedback from a previous frame)
  std::vector<double> waits;             // prefetch: how long the main thread waited for each frame
  std::vector<std::string> ahead_names;  // the prefetched nodes
  int depth_used = 0;

  // Faults the scheduler caught (docs/reliability.md, "Fault injection"); counted under
  // metrics.json "faults". Touched by the frame loop and the prefetch thread: under fault_mu.
  std::mutex fault_mu;
  std::vector<int> deadline_missed(n, 0), nonfinite(n, 0);
  int frames_skipped = 0, frames_degraded = 0, stamp_not_increasing = 0;
  std::vector<int> calls(n, 0);  // process() calls per node (each node runs on one thread)
  std::vector<double> deadline(n, 0.0);
  std::vector<char> deadline_fails(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    deadline[i] = m.nodes[i].deadline_ms.value_or(m.deadline_ms.value_or(0.0));
    deadline_fails[i] = m.nodes[i].on_deadline.value_or(m.on_deadline) == "fail";
  }

  // Inputs of each node: (connection index).
  std::vector<std::vector<int>> inputs_of(n);
  for (std::size_t c = 0; c < m.conns.size(); ++c)
    inputs_of[m.conns[c].to].push_back(static_cast<int>(c));

  try {
    for (int i : m.order) {
      const NodeDef& d = m.nodes[i];
      auto c = detail::instantiate(*d.resolved, d.name, base, created);
      inst[i] = std::dynamic_pointer_cast<sdk::Node>(c);
      if (!inst[i])
        throw RuntimeError(d.resolved->what + ": the component does not implement sdk::Node");
    }
    const bool tty = opt.progress && ::isatty(2);
    std::vector<std::map<std::string, sdk::FrameIO::Packet>> cur(n), prev(n);
    // Ports read over a delayed edge: the only ones kept from the previous frame (the rest are
    // released at once, so that a source's buffers can be recycled).
    std::vector<std::set<std::string>> delayed_ports(n);
    for (const auto& c : m.conns)
      if (c.delay) delayed_ports[c.from].insert(c.from_port);

    // The frame's stamp (docs/architecture.md, "Stamps"): the first Source in execution order
    // that sets FrameIO::stamp to another value than the one it was handed sets it for every
    // node after it in that order; before that (and when no source sets one) it is
    // fallback_stamp(frame). `rank` is a node's position in the execution order.
    std::vector<int> rank(n, 0);
    for (std::size_t k = 0; k < m.order.size(); ++k) rank[m.order[k]] = static_cast<int>(k);
    struct FrameStamp {
      double value = 0.0;
      int rank = std::numeric_limits<int>::max();  // of the source that set it; max: none yet
      bool degraded = false;  // a non-finite estimate was dropped on this frame
    };
    // What one process() call left: go on, the source is exhausted, or skip the frame.
    enum class Step { Ok, Exhausted, Skip, Idle };
    const std::string estimate_type = sdk::PortType<sdk::Estimate>::name;
    auto finite_pose = [](const sdk::Pose& p) {
      for (double v : p.t)
        if (!std::isfinite(v)) return false;
      for (double v : p.q)
        if (!std::isfinite(v)) return false;
      return true;
    };

    // One node on one frame: process(), errors named, outputs checked, the deadline held.
    // Runs on the main thread or, for prefetched sources, on theirs.
    auto run_node = [&](int i, int frame, std::map<std::string, sdk::FrameIO::Packet>& out,
                        const std::vector<std::map<std::string, sdk::FrameIO::Packet>>* now,
                        double& ms, FrameStamp& stamp) -> Step {
      const NodeDef& d = m.nodes[i];
      sdk::FrameIO io;
      io.index = frame;
      io.stamp = stamp.rank < rank[i] ? stamp.value : fallback_stamp(frame);
      const double handed = io.stamp;
      if (now)
        for (int ci : inputs_of[i]) {
          const Connection& c = m.conns[ci];
          const auto& src = c.delay ? prev[c.from] : (*now)[c.from];
          auto it = src.find(c.from_port);
          if (it != src.end() && it->second.data) io.inputs()[c.to_port] = it->second;
        }
      const auto t0 = clock::now();
      bool ok = true;
      try {
        ok = inst[i]->process(io);
      } catch (const std::exception& e) {
        throw RuntimeError(detail::one_line(fmt::format(
            "node '{}' (type {}) failed on frame {}: {}", d.name, d.spec.type, frame, e.what())));
      } catch (...) {
        throw RuntimeError(fmt::format("node '{}' (type {}) failed on frame {}: unknown exception",
                                       d.name, d.spec.type, frame));
      }
      ms = std::chrono::duration<double, std::milli>(clock::now() - t0).count();
      ++calls[i];
      if (d.resolved->info->kind == sdk::ComponentKind::Source) {
        if (!ok) return Step::Exhausted;
        if (m.live && io.outputs().empty()) return Step::Idle;
        if (stamp.rank > rank[i] && io.stamp != handed) {
          stamp.value = io.stamp;
          stamp.rank = rank[i];
        }
      }
      for (const auto& [port, pkt] : io.outputs()) {
        const sdk::PortSpec* ps = nullptr;
        for (const auto& p : d.resolved->info->outputs)
          if (p.name == port) ps = &p;
        if (!ps)
          throw RuntimeError(
              fmt::format("node '{}' (type {}) wrote undeclared output '{}' on frame {}", d.name,
                          d.spec.type, port, frame));
        if (pkt.data && pkt.type != ps->type)
          throw RuntimeError(
              fmt::format("node '{}' (type {}) wrote {} to output '{}' declared as {} on frame {}",
                          d.name, d.spec.type, pkt.type, port, ps->type, frame));
      }
      // A pose with NaN/inf reaches no node: the estimate is dropped, the frame is degraded.
      for (auto it = io.outputs().begin(); it != io.outputs().end();) {
        const auto& pkt = it->second;
        if (!pkt.data || pkt.type != estimate_type ||
            finite_pose(static_cast<const sdk::Estimate*>(pkt.data.get())->world_from_object)) {
          ++it;
          continue;
        }
        int seen = 0;
        {
          std::lock_guard<std::mutex> lock(fault_mu);
          seen = nonfinite[i]++;
        }
        if (seen == 0)
          spdlog::warn(
              "node '{}' (type {}) output a non-finite pose on '{}' on frame {}: the "
              "estimate is dropped, the frame counted as degraded (metrics.json faults)",
              d.name, d.spec.type, it->first, frame);
        stamp.degraded = true;
        it = io.outputs().erase(it);
      }
      out = std::move(io.outputs());
      // The deadline is checked when process() returns (a node is never preempted); a node's
      // first call (allocation, warm-up, no estimate yet) is not held to it.
      if (deadline[i] > 0 && calls[i] > 1 && ms > deadline[i]) {
        if (deadline_fails[i])
          throw RuntimeError(fmt::format(
              "node '{}' (type {}) missed its deadline on frame {}: {:.1f} ms > deadline_ms {:g} "
              "(on_deadline: fail)",
              d.name, d.spec.type, frame, ms, deadline[i]));
        int seen = 0;
        {
          std::lock_guard<std::mutex> lock(fault_mu);
          seen = deadline_missed[i]++;
        }
        if (seen == 0)
          spdlog::warn(
              "node '{}' (type {}) missed its deadline on frame {}: {:.1f} ms > "
              "deadline_ms {:g}; the frame is skipped (on_deadline: skip)",
              d.name, d.spec.type, frame, ms, deadline[i]);
        return Step::Skip;
      }
      return Step::Ok;
    };

    // Prefetch: Sources with no input at all (nothing of the frame loop, no feedback, reaches
    // them), and every node all of whose inputs come from those over undelayed edges (e.g.
    // tpsc.fuse after the source), run up to `depth` frames ahead in their own thread, in
    // execution order, with the same frame indices and inputs as without it, so their outputs
    // (and the run) are the same. A node with a delayed input (feedback) stays in the loop, and
    // so does every node after a Source that stays in it: such a source may set the frame's
    // stamp, which the nodes after it must see.
    const int depth = m.live         ? 0
                      : opt.prefetch ? *opt.prefetch
                                     : m.prefetch.value_or(kDefaultPrefetch);
    std::vector<int> ahead;
    std::vector<char> is_ahead(n, 0);
    if (depth > 0)
      for (int i : m.order) {  // topological: upstream nodes are decided first
        const bool source = m.nodes[i].resolved->info->kind == sdk::ComponentKind::Source;
        bool ok = !inputs_of[i].empty() || source;
        for (int ci : inputs_of[i])
          if (m.conns[ci].delay || !is_ahead[m.conns[ci].from]) ok = false;
        if (source && !ok) break;
        if (ok) {
          ahead.push_back(i);
          is_ahead[i] = 1;
        }
      }
    struct Fetched {
      int frame = 0;
      bool exhausted = false, interrupted = false, skipped = false;
      std::size_t ran = 0;  // prefetched nodes that ran (all of them unless skipped)
      std::exception_ptr error;
      std::vector<std::map<std::string, sdk::FrameIO::Packet>> outputs;
      std::vector<double> ms;
      FrameStamp stamp;  // as the prefetched sources left it
    };
    struct Prefetcher {
      std::mutex mu;
      std::condition_variable cv;
      std::deque<Fetched> queue;
      bool quit = false;
      std::thread thread;
      ~Prefetcher() {  // every exit path of the frame loop: stop and join before finish()
        {
          std::lock_guard<std::mutex> lock(mu);
          quit = true;
        }
        cv.notify_all();
        if (thread.joinable()) thread.join();
      }
    } pf;
    if (!ahead.empty()) {
      depth_used = depth;
      for (int i : ahead) ahead_names.push_back(m.nodes[i].name);
      pf.thread = std::thread([&] {
        for (int frame = 0;; ++frame) {
          if (m.frames && frame >= *m.frames) return;
          Fetched f;
          f.frame = frame;
          f.outputs.resize(n);  // by node index; only the prefetched nodes' entries are used
          f.ms.resize(ahead.size());
          try {
            if (opt.stop && opt.stop->load()) {
              f.interrupted = true;
            } else {
              for (std::size_t k = 0; k < ahead.size() && !f.exhausted && !f.skipped; ++k) {
                const Step st =
                    run_node(ahead[k], frame, f.outputs[ahead[k]], &f.outputs, f.ms[k], f.stamp);
                f.exhausted = st == Step::Exhausted;
                f.skipped = st == Step::Skip;
                if (!f.exhausted) f.ran = k + 1;
              }
            }
          } catch (...) {
            f.error = std::current_exception();
          }
          const bool last = f.exhausted || f.interrupted || f.error;
          std::unique_lock<std::mutex> lock(pf.mu);
          pf.cv.wait(lock, [&] { return pf.quit || static_cast<int>(pf.queue.size()) < depth; });
          if (pf.quit) return;
          pf.queue.push_back(std::move(f));
          lock.unlock();
          pf.cv.notify_all();
          if (last) return;
        }
      });
    }

    // Stamps must increase: a frame whose source-set stamp is not after the last one accepted
    // (a duplicate, a step back, NaN) is skipped before any node after that source sees it.
    std::optional<double> last_stamp;
    auto stamp_ok = [&](const FrameStamp& st, int frame, bool& checked) {
      if (checked || st.rank == std::numeric_limits<int>::max()) return true;
      checked = true;
      if (std::isfinite(st.value) && (!last_stamp || st.value > *last_stamp)) {
        last_stamp = st.value;
        return true;
      }
      if (stamp_not_increasing++ == 0)
        spdlog::warn(
            "frame {}: stamp {} is not after the previous frame's {}; the frame is "
            "skipped (metrics.json faults.stamp_not_increasing)",
            frame, st.value, last_stamp ? fmt::format("{}", *last_stamp) : "(none)");
      return false;
    };

    const auto t_loop = clock::now();
    auto last_progress = t_loop;
    bool printed_progress = false;
    for (int frame = 0;; ++frame) {
      if (m.frames && frame >= *m.frames) break;
      if (opt.stop && opt.stop->load()) {
        if (m.live) {
          stopped_by_signal = true;
          break;
        }
        throw RuntimeError(fmt::format("interrupted on frame {}", frame));
      }
      bool exhausted = false, skip = false, stamp_checked = false, idle = false;
      FrameStamp stamp;
      if (!ahead.empty()) {
        const auto w0 = clock::now();
        Fetched f;
        {
          std::unique_lock<std::mutex> lock(pf.mu);
          pf.cv.wait(lock, [&] { return !pf.queue.empty(); });
          f = std::move(pf.queue.front());
          pf.queue.pop_front();
        }
        pf.cv.notify_all();
        waits.push_back(std::chrono::duration<double, std::milli>(clock::now() - w0).count());
        if (f.error) std::rethrow_exception(f.error);
        if (f.interrupted) throw RuntimeError(fmt::format("interrupted on frame {}", frame));
        if (f.exhausted) break;
        for (std::size_t k = 0; k < f.ran; ++k) {
          cur[ahead[k]] = std::move(f.outputs[ahead[k]]);
          times[ahead[k]].push_back(f.ms[k]);
        }
        stamp = f.stamp;
        skip = f.skipped || !stamp_ok(stamp, frame, stamp_checked);
      }
      for (int i : m.order) {
        if (skip) break;
        if (is_ahead[i]) continue;
        double ms = 0;
        const Step st = run_node(i, frame, cur[i], &cur, ms, stamp);
        if (st == Step::Exhausted) {
          exhausted = true;
          break;
        }
        if (st == Step::Idle) {
          idle = true;
          break;
        }
        times[i].push_back(ms);
        skip = st == Step::Skip || !stamp_ok(stamp, frame, stamp_checked);
      }
      if (exhausted) break;
      if (idle) {  // live: nothing arrived yet; the same frame index again
        for (auto& c : cur) c.clear();
        --frame;
        continue;
      }
      if (skip) {  // nothing of the frame is kept; the delayed edges still hold the last frame's
        ++frames_skipped;
        for (auto& c : cur) c.clear();
        continue;
      }
      // A frame no source stamped has the fallback stamp, which the next frame must pass too.
      if (!stamp_checked && (!last_stamp || fallback_stamp(frame) > *last_stamp))
        last_stamp = fallback_stamp(frame);
      if (stamp.degraded) ++frames_degraded;
      ++frames_done;
      if (frames_done == 1) first_s = std::chrono::duration<double>(clock::now() - t_loop).count();
      std::swap(prev, cur);
      for (auto& c : cur) c.clear();
      for (std::size_t i = 0; i < n; ++i)
        for (auto it = prev[i].begin(); it != prev[i].end();)
          it = delayed_ports[i].count(it->first) ? std::next(it) : prev[i].erase(it);
      const auto now = clock::now();
      const double since_start = std::chrono::duration<double>(now - t_loop).count();
      if (opt.progress && !m.live && (tty || since_start > 2.0) &&
          std::chrono::duration<double>(now - last_progress).count() >= 1.0) {
        last_progress = now;
        const std::string line =
            fmt::format("tpsc: frame {}{}  {:.1f} fps", frames_done,
                        m.frames ? fmt::format("/{}", *m.frames) : "", frames_done / since_start);
        if (tty) {
          std::fprintf(stderr, "\r%s   ", line.c_str());
          printed_progress = true;
        } else {
          std::fprintf(stderr, "%s\n", line.c_str());
        }
        std::fflush(stderr);
      }
    }
    if (printed_progress) std::fprintf(stderr, "\n");
    loop_s = std::chrono::duration<double>(clock::now() - t_loop).count();
  } catch (...) {
    failure = std::current_exception();
    try {
      throw;
    } catch (const std::exception& e) {
      error_text = e.what();
    } catch (...) {
      error_text = "unknown exception";
    }
  }

  // finish() on every exit path, for every component that was configured.
  std::map<std::string, sdk::Report> reports;
  std::string finish_error;
  for (const auto& c : created) {
    sdk::Report& r = reports[c.name];
    try {
      c.component->finish(r);
    } catch (const std::exception& e) {
      const std::string msg =
          detail::one_line("component '" + c.name + "' failed in finish(): " + e.what());
      if (failure)
        spdlog::warn("{}", msg);
      else if (finish_error.empty())
        finish_error = msg;
    } catch (...) {
      const std::string msg = "component '" + c.name + "' failed in finish(): unknown exception";
      if (failure)
        spdlog::warn("{}", msg);
      else if (finish_error.empty())
        finish_error = msg;
    }
  }
  if (!failure && !finish_error.empty()) {
    error_text = finish_error;
    failure = std::make_exception_ptr(RuntimeError(finish_error));
  }
  if (loop_s == 0) loop_s = std::chrono::duration<double>(clock::now() - t_start).count();

  // Timing and metrics.
  result.frames = frames_done;
  result.wall_s = loop_s;
  nlohmann::json j;
  j["pipeline"] = m.name;
  j["file"] = m.path;
  j["seed"] = m.seed;
  j["frames"] = frames_done;
  j["wall_s"] = loop_s;
  j["fps"] = loop_s > 0 ? frames_done / loop_s : 0.0;
  const double steady_fps =
      frames_done > 1 && loop_s > first_s ? (frames_done - 1) / (loop_s - first_s) : 0.0;
  j["fps_after_first"] = steady_fps;  // frames 1..N-1: the steady tracking rate
  j["total_s"] = std::chrono::duration<double>(clock::now() - t_start).count();
  j["status"] = failure ? "failed" : "ok";
  if (m.live) {
    j["live"] = true;
    j["stopped"] = stopped_by_signal ? "signal" : "end";
  }
  j["prefetch"] = depth_used;
  if (depth_used > 0) {
    j["prefetch_nodes"] = ahead_names;
    j["prefetch_wait_ms"] = {
        {"median", median_of(waits)},
        {"mean", waits.empty() ? 0.0
                               : std::accumulate(waits.begin(), waits.end(), 0.0) /
                                     static_cast<double>(waits.size())}};
  }
  if (failure) j["error"] = error_text;
  {
    std::lock_guard<std::mutex> lock(fault_mu);  // the prefetch thread is joined; for form
    nlohmann::json f;
    f["frames_skipped"] = frames_skipped;
    f["frames_degraded"] = frames_degraded;
    f["stamp_not_increasing"] = stamp_not_increasing;
    f["deadline_missed"] = nlohmann::json::object();
    f["nonfinite_estimates"] = nlohmann::json::object();
    std::string summary;
    for (int i : m.order) {
      if (deadline_missed[i]) {
        f["deadline_missed"][m.nodes[i].name] = deadline_missed[i];
        summary += fmt::format("{}{} missed its deadline {}x", summary.empty() ? "" : ", ",
                               m.nodes[i].name, deadline_missed[i]);
      }
      if (nonfinite[i]) {
        f["nonfinite_estimates"][m.nodes[i].name] = nonfinite[i];
        summary += fmt::format("{}{} output {} non-finite pose(s)", summary.empty() ? "" : ", ",
                               m.nodes[i].name, nonfinite[i]);
      }
    }
    if (stamp_not_increasing)
      summary += fmt::format("{}{} stamp(s) not increasing", summary.empty() ? "" : ", ",
                             stamp_not_increasing);
    j["faults"] = f;
    if (!summary.empty())
      spdlog::warn("{} frame(s) skipped, {} degraded: {}", frames_skipped, frames_degraded,
                   summary);
  }
  j["stages"] = nlohmann::json::object();
  j["nodes"] = nlohmann::json::object();
  for (int i : m.order) {
    const auto& v = times[i];
    StageTiming st;
    st.node = m.nodes[i].name;
    st.type = m.nodes[i].spec.type;
    for (double t : v) {
      st.total_ms += t;
      st.max_ms = std::max(st.max_ms, t);
    }
    st.mean_ms = v.empty() ? 0 : st.total_ms / static_cast<double>(v.size());
    st.median_ms = median_of(v);
    result.stages.push_back(st);
    j["stages"][st.node] = {{"type", st.type},       {"total_ms", st.total_ms},
                            {"mean_ms", st.mean_ms}, {"median_ms", st.median_ms},
                            {"max_ms", st.max_ms},   {"calls", v.size()}};
    if (deadline[i] > 0) {
      j["stages"][st.node]["deadline_ms"] = deadline[i];
      j["stages"][st.node]["deadline_missed"] = deadline_missed[i];
    }
    j["nodes"][st.node] = nlohmann::json::object();
  }
  for (const auto& c : created) {
    for (const auto& [key, raw] : reports[c.name].entries()) {
      nlohmann::json value;
      try {
        value = nlohmann::json::parse(raw);
      } catch (const std::exception&) {
        value = raw;
      }
      set_nested(j["nodes"], c.name + "." + key, std::move(value));
    }
  }
  result.metrics_json = j.dump(2);
  if (!opt.out_dir.empty()) {
    // Atomically (temp file + rename): a run killed while writing leaves no half JSON.
    const std::string file = (bfs::path(opt.out_dir) / "metrics.json").string();
    try {
      write_file_atomic(file, result.metrics_json + "\n");
    } catch (const std::exception&) {
      if (!failure) failure = std::current_exception();
    }
  }
  if (!opt.quiet) {
    std::string t = fmt::format("{:<20} {:<28} {:>10} {:>9} {:>9} {:>9}\n", "stage", "type",
                                "total ms", "mean ms", "median ms", "max ms");
    double sum_mean = 0;
    for (const auto& s : result.stages) {
      t += fmt::format("{:<20} {:<28} {:>10.2f} {:>9.3f} {:>9.3f} {:>9.3f}\n", s.node, s.type,
                       s.total_ms, s.mean_ms, s.median_ms, s.max_ms);
      sum_mean += s.mean_ms;
    }
    t += fmt::format("{:<20} {:<28} {:>10} {:>9.3f}\n", "all stages", "", "", sum_mean);
    if (depth_used > 0)
      t += fmt::format(
          "prefetch {}: {} ran ahead in a thread of their own; the frame loop waited {:.3f} "
          "ms/frame "
          "(median) for it\n",
          depth_used, join(ahead_names), median_of(waits));
    t += fmt::format("{} frames in {:.3f} s: {:.1f} fps (throughput of the whole run)", frames_done,
                     loop_s, loop_s > 0 ? frames_done / loop_s : 0.0);
    if (frames_done > 1)
      t += fmt::format("; after frame 0 ({:.3f} s): {:.1f} fps", first_s, steady_fps);
    t += "\n";
    for (const auto& c : created)
      for (const auto& [key, raw] : reports[c.name].entries()) {
        if (key != "summary") continue;
        const auto v = nlohmann::json::parse(raw, nullptr, false);
        if (v.is_string()) t += c.name + ": " + v.get<std::string>() + "\n";
      }
    std::fputs(t.c_str(), stdout);
    std::fflush(stdout);
  }
  if (failure) std::rethrow_exception(failure);
  return result;
}

}  // namespace tpsc::fw
