#include "run_util.h"

#include <cmath>
#include <filesystem>
#include <sstream>

#include "common.h"

namespace tpsc::cli {

std::map<std::string, sdk::FrameIO::Packet> run_node(
    sdk::Node& node, int index, std::map<std::string, sdk::FrameIO::Packet> in) {
  sdk::FrameIO io;
  io.index = index;
  io.inputs() = std::move(in);
  node.process(io);
  return io.outputs();
}

std::shared_ptr<sdk::Node> make_node(const fw::PluginRegistry& reg, const std::string& type,
                                     const std::string& params) {
  auto c = fw::create_component(reg, type, params);
  auto n = std::dynamic_pointer_cast<sdk::Node>(c);
  if (!n) throw fw::ConfigError(type + " is not a node");
  return n;
}
namespace fs = std::filesystem;

double json_number(const nlohmann::json& j, std::initializer_list<const char*> path) {
  const nlohmann::json* c = &j;
  for (const char* k : path) {
    if (!c->is_object() || !c->contains(k)) return std::nan("");
    c = &(*c)[k];
  }
  return c->is_number() ? c->get<double>() : std::nan("");
}

std::string find_pipeline(const std::string& name) {
  for (const fs::path& base : {fs::path("pipelines"), fs::path(TPSC_SOURCE_DIR) / "pipelines"})
    if (fs::exists(base / name)) return (base / name).string();
  return (fs::path(TPSC_SOURCE_DIR) / "pipelines" / name).string();
}

RunOutcome run_one(const std::string& pipeline, const std::vector<std::string>& sets, int frames,
                   const std::string& out, std::optional<std::uint64_t> seed) {
  fw::RunOptions opt;
  opt.overrides = sets;
  if (frames >= 0) opt.frames = frames;
  opt.seed = seed;
  opt.out_dir = out;
  opt.quiet = true;
  opt.progress = false;
  auto p = fw::Pipeline::load(pipeline, registry(), opt);
  const fw::RunResult r = p.run();
  RunOutcome o;
  o.frames = r.frames;
  o.wall_ms = r.frames ? 1e3 * r.wall_s / r.frames : 0;
  for (const auto& s : r.stages) {
    if (s.node == "filter") o.filter_ms = s.mean_ms;
    if (s.node == "source") o.source_ms = s.mean_ms;
    // The tracking chain: everything between reading the file and scoring.
    if (s.node != "source" && s.node != "evaluation" && s.node != "model") o.chain_ms += s.mean_ms;
    if (s.node != "evaluation") o.stages_ms += s.mean_ms;
  }
  o.metrics = nlohmann::json::parse(r.metrics_json);
  const nlohmann::json& m = o.metrics;
  auto eval = [&m](const char* a, const char* b = nullptr) {
    return b ? json_number(m, {"nodes", "evaluation", a, b})
             : json_number(m, {"nodes", "evaluation", a});
  };
  o.rms_mm[0] = eval("rms_mm", "x");
  o.rms_mm[1] = eval("rms_mm", "y");
  o.rms_mm[2] = eval("rms_mm", "z");
  o.rms_deg[0] = eval("rms_deg", "roll");
  o.rms_deg[1] = eval("rms_deg", "pitch");
  o.rms_deg[2] = eval("rms_deg", "yaw");
  o.tracked = eval("tracked_fraction");
  o.sym_deg = eval("rms_deg_symmetry");
  o.kmax = json_number(m, {"nodes", "filter", "particles", "max"});
  o.kavg = json_number(m, {"nodes", "filter", "particles", "avg"});
  return o;
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

}  // namespace tpsc::cli
