// A loaded pipeline, shared by its three parts (not installed): pipeline_config.cpp reads the
// YAML and the --set overrides into it, pipeline_graph.cpp checks its ports and orders its nodes,
// pipeline_runtime.cpp runs it.
#pragma once

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "internal.h"
#include "tpsc/framework/process.h"

namespace tpsc::fw::detail {

struct NodeDef {
  std::string name;
  std::optional<double> deadline_ms;       // the node's own `deadline_ms:`
  std::optional<std::string> on_deadline;  // the node's own `on_deadline:`
  Where where;                             // the node's map
  Where name_where;                        // its name
  RawSpec spec;
  std::shared_ptr<Resolved> resolved;
};

struct Connection {
  int from = -1, to = -1;
  std::string from_port, to_port;
  int delay = 0;
  Where where, from_where, to_where;
};

constexpr int kDefaultPrefetch = 2;
constexpr int kMaxPrefetch = 64;
// `parallel:` threads that run the frame loop's independent nodes of one frame; 1 = one after
// the other.
constexpr int kDefaultParallel = 1;
constexpr int kMaxParallel = 64;

struct PipelineDef {
  std::string path, dir, name;
  std::uint64_t seed = 1;
  std::optional<int> frames;
  std::optional<int> prefetch;        // the pipeline's `prefetch:` (or --set prefetch=N)
  std::optional<int> parallel;        // the pipeline's `parallel:` (or --set parallel=N)
  std::optional<double> deadline_ms;  // every node's, unless its own is set
  std::string on_deadline = "skip";
  MemorySetting memory = MemorySetting::Auto;  // the pipeline's `memory:` (process.h)
  // `live: true` (docs/live.md): the sources stream without end. A stop request (SIGINT/SIGTERM)
  // ends the run cleanly; a Source that returns true with no output has nothing yet (the loop
  // asks again, same frame index); no prefetch (the newest frame, never a queued one); the
  // progress line is left to the sinks' status lines.
  bool live = false;
  RunOptions options;
  std::vector<NodeDef> nodes;
  std::vector<Connection> conns;
  std::vector<int> order;  // execution order (node indices)

  int index_of(const std::string& n) const;
  std::vector<std::string> names() const;
};

// pipeline_config.cpp: reads and validates the file and the overrides (graph included).
PipelineDef load_pipeline(const std::string& path, const PluginRegistry& registry,
                          const RunOptions& options);

// pipeline_graph.cpp: the `connections:` list (ports exist, types match, one connection per
// input), then the graph (required inputs connected, no undelayed cycle) and def.order.
void parse_connections(PipelineDef& def, const YAML::Node& list);
void check_graph(PipelineDef& def);

// pipeline_runtime.cpp: instantiates, configures and runs the pipeline frame by frame.
RunResult run_pipeline(const PipelineDef& def);

// Helpers of the YAML readers.
std::string join(const std::vector<std::string>& v);
void check_keys(const YAML::Node& map, const std::vector<std::string>& allowed,
                const std::string& file, const std::string& context);
std::string scalar(const YAML::Node& n, const std::string& file, const std::string& what);

}  // namespace tpsc::fw::detail
