// Running one pipeline (or one node) in-process and reading its timings and scores: shared by
// `tpsc compare`, `tpsc eval --corpus`, `tpsc bench` and `tpsc detect`.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "tpsc/framework/host.h"
#include "tpsc/sdk/component.h"

namespace tpsc::cli {

// Runs one node on `in` (port name -> packet) as frame `index`, returns its outputs.
std::map<std::string, sdk::FrameIO::Packet> run_node(
    sdk::Node& node, int index, std::map<std::string, sdk::FrameIO::Packet> in);

// Creates and configures the node `type` with `params` (YAML flow map); ConfigError when the type
// is not a node.
std::shared_ptr<sdk::Node> make_node(const fw::PluginRegistry& reg, const std::string& type,
                                     const std::string& params);

// The number at `path` in `j`, NaN when a key is missing or the value is not a number.
double json_number(const nlohmann::json& j, std::initializer_list<const char*> path);

// A shipped pipeline by file name: ./pipelines/NAME, else the source tree's pipelines/NAME.
std::string find_pipeline(const std::string& name);

// The non-empty items of a comma-separated list ("a,,b" -> {"a", "b"}).
std::vector<std::string> split_list(const std::string& s);

// Per-frame means of one run's stages and the scores of its `evaluation` node.
struct RunOutcome {
  double filter_ms = 0;  // the node `filter`
  double chain_ms = 0;   // every stage but source, model and evaluation
  double source_ms = 0;  // the node `source`
  double wall_ms = 0;    // wall time of the whole run / frames
  double stages_ms = 0;  // every stage but evaluation
  double rms_mm[3] = {0, 0, 0}, rms_deg[3] = {0, 0, 0};
  double tracked = 0, kmax = 0, kavg = 0;
  double sym_deg = std::numeric_limits<double>::quiet_NaN();  // about the symmetry axis
  int frames = 0;
  nlohmann::json metrics;  // the run's metrics.json
};

// Loads `pipeline` with `sets`, runs it quietly (outputs under `out` when not empty) and reads
// the outcome. Throws what fw::Pipeline throws (ConfigError, RuntimeError).
RunOutcome run_one(const std::string& pipeline, const std::vector<std::string>& sets, int frames,
                   const std::string& out, std::optional<std::uint64_t> seed = std::nullopt);

}  // namespace tpsc::cli
