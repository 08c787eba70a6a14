// Pipelines, the graph: connections (ports, types, delays), required inputs, execution order and
// cycles.
#include <fmt/format.h>

#include <algorithm>
#include <functional>
#include <map>
#include <set>

#include "pipeline_def.h"

namespace tpsc::fw::detail {

namespace {

const std::vector<std::string> kConnKeys = {"from", "to", "delay"};

const sdk::PortSpec* find_port(const std::vector<sdk::PortSpec>& ports, const std::string& name) {
  for (const auto& p : ports)
    if (p.name == name) return &p;
  return nullptr;
}

// One end of a connection ("node.port"): the node's index and the port, which must exist.
void parse_endpoint(const PipelineDef& m, const YAML::Node& c, const char* key, bool output,
                    int& node, std::string& port, Where& ew) {
  const YAML::Node v = c[key];
  ew = Where::of(m.path, v);
  const std::string s = scalar(v, m.path, std::string("connection '") + key + "'");
  const std::size_t dot = s.find('.');
  if (dot == std::string::npos || dot == 0 || dot + 1 == s.size())
    fail(ew, fmt::format("connection '{}' must be node.port, got '{}'", key, s));
  const std::string nn = s.substr(0, dot);
  port = s.substr(dot + 1);
  node = m.index_of(nn);
  if (node < 0)
    fail(ew, fmt::format("connection {}: no node named '{}'{}; nodes: {}", key, nn,
                         did_you_mean(nn, m.names()), join(m.names())));
  const auto* info = m.nodes[node].resolved->info;
  const auto& ports = output ? info->outputs : info->inputs;
  std::vector<std::string> pn;
  for (const auto& p : ports) pn.push_back(p.name);
  if (std::find(pn.begin(), pn.end(), port) == pn.end())
    fail(ew, fmt::format("connection {}: node '{}' ({}) has no {} '{}'{}; {}s: {}", key, nn,
                         info->type, output ? "output" : "input", port, did_you_mean(port, pn),
                         output ? "output" : "input", pn.empty() ? "(none)" : join(pn)));
}

// `delay:`: 0 (this frame) or 1 (the previous frame's output: feedback).
int parse_delay(const YAML::Node& d, const std::string& file) {
  int v = -1;
  try {
    v = d.as<int>();
  } catch (const YAML::Exception&) {
  }
  if (v != 0 && v != 1)
    fail(Where::of(file, d),
         "connection 'delay' must be 0 or 1, got " +
             (d.IsScalar() ? "'" + d.Scalar() + "'" : std::string("a non-scalar")));
  return v;
}

Connection parse_connection(const PipelineDef& m, const YAML::Node& c) {
  if (!c.IsMap())
    fail(Where::of(m.path, c), "a connection must be a map {from: node.port, to: node.port}");
  check_keys(c, kConnKeys, m.path, "connection");
  Connection conn;
  conn.where = Where::of(m.path, c);
  for (const char* req : {"from", "to"})
    if (!c[req]) fail(conn.where, std::string("connection has no '") + req + "'");
  parse_endpoint(m, c, "from", true, conn.from, conn.from_port, conn.from_where);
  parse_endpoint(m, c, "to", false, conn.to, conn.to_port, conn.to_where);
  if (c["delay"]) conn.delay = parse_delay(c["delay"], m.path);
  return conn;
}

// The two ports carry the same type, and a node feeds itself only over a delayed edge.
void check_connection_types(const PipelineDef& m, const Connection& conn) {
  const auto* fi = m.nodes[conn.from].resolved->info;
  const auto* ti = m.nodes[conn.to].resolved->info;
  const sdk::PortSpec* op = find_port(fi->outputs, conn.from_port);
  const sdk::PortSpec* ip = find_port(ti->inputs, conn.to_port);
  const std::string& from = m.nodes[conn.from].name;
  const std::string& to = m.nodes[conn.to].name;
  if (op->type != ip->type)
    fail(conn.where,
         fmt::format("port type mismatch: output '{}.{}' of node '{}' ({}) carries {}, but "
                     "input '{}.{}' of node '{}' ({}) takes {}",
                     from, conn.from_port, from, fi->type, op->type, to, conn.to_port, to, ti->type,
                     ip->type));
  if (conn.from == conn.to && conn.delay == 0)
    fail(conn.where, fmt::format("cycle without a delayed edge: {0} -> {0}; add `delay: 1` to "
                                 "the connection",
                                 from));
}

void check_required_inputs(const PipelineDef& m) {
  for (std::size_t i = 0; i < m.nodes.size(); ++i) {
    const auto* info = m.nodes[i].resolved->info;
    for (const auto& in : info->inputs) {
      if (in.optional) continue;
      bool connected = false;
      for (const auto& c : m.conns)
        if (c.to == static_cast<int>(i) && c.to_port == in.name) connected = true;
      if (connected) continue;
      std::string hint;
      for (const auto& n : m.nodes)
        for (const auto& out : n.resolved->info->outputs)
          if (out.type == in.type && n.name != m.nodes[i].name && hint.empty())
            hint = fmt::format("; e.g. {{from: {}.{}, to: {}.{}}}", n.name, out.name,
                               m.nodes[i].name, in.name);
      fail(m.nodes[i].where,
           fmt::format("node '{}' ({}): required input '{}' ({}) is not connected{}",
                       m.nodes[i].name, info->type, in.name, in.type, hint));
    }
  }
}

// One cycle among the nodes Kahn's algorithm left (indeg > 0), as node indices.
std::vector<int> find_cycle(const std::vector<std::vector<int>>& succ,
                            const std::vector<int>& indeg) {
  const std::size_t n = succ.size();
  std::vector<int> state(n, 0), stack, cycle;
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
  return cycle;
}

[[noreturn]] void fail_cycle(const PipelineDef& m, const std::vector<int>& cycle) {
  std::string text;
  for (int v : cycle) text += m.nodes[v].name + " -> ";
  text += m.nodes[cycle.front()].name;
  Where w = m.nodes[cycle.front()].where;
  for (const auto& c : m.conns)
    if (c.delay == 0 && c.from == cycle.front() && c.to == cycle[cycle.size() > 1 ? 1 : 0]) {
      w = c.where;
      break;
    }
  fail(w, "cycle without a delayed edge: " + text +
              "; add `delay: 1` to one of its connections (feedback from the previous frame)");
}

}  // namespace

void parse_connections(PipelineDef& m, const YAML::Node& list) {
  if (!list.IsDefined() || list.IsNull()) return;
  if (!list.IsSequence())
    fail(Where::of(m.path, list),
         "'connections' must be a list of {from: node.port, to: node.port}");
  std::map<std::pair<int, std::string>, int> input_used;  // -> connection index
  for (std::size_t i = 0; i < list.size(); ++i) {
    const Connection conn = parse_connection(m, list[i]);
    check_connection_types(m, conn);
    const auto key = std::make_pair(conn.to, conn.to_port);
    auto used = input_used.find(key);
    if (used != input_used.end()) {
      const Connection& first = m.conns[used->second];
      fail(conn.where, fmt::format("input '{}.{}' is already connected (from '{}.{}' at line {}); "
                                   "an input takes one connection",
                                   m.nodes[conn.to].name, conn.to_port, m.nodes[first.from].name,
                                   first.from_port, first.where.line));
    }
    input_used[key] = static_cast<int>(m.conns.size());
    m.conns.push_back(conn);
  }
}

void check_graph(PipelineDef& m) {
  check_required_inputs(m);
  // Topological order over undelayed edges; ties broken by file order.
  const std::size_t n = m.nodes.size();
  std::vector<int> indeg(n, 0);
  std::vector<std::vector<int>> succ(n);
  for (const auto& c : m.conns)
    if (c.delay == 0) {
      succ[c.from].push_back(c.to);
      ++indeg[c.to];
    }
  std::set<int> ready;
  for (std::size_t i = 0; i < n; ++i)
    if (indeg[i] == 0) ready.insert(static_cast<int>(i));
  m.order.clear();
  while (!ready.empty()) {
    const int v = *ready.begin();
    ready.erase(ready.begin());
    m.order.push_back(v);
    for (int s : succ[v])
      if (--indeg[s] == 0) ready.insert(s);
  }
  if (m.order.size() != n) fail_cycle(m, find_cycle(succ, indeg));
}

}  // namespace tpsc::fw::detail
