#include "report_page.h"

#include <unistd.h>
#include <yaml-cpp/yaml.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace tpsc::cli {

// The page's template, style and script (apps/tpsc/report/, embedded by report/embed.cmake).
namespace report_assets {
extern const char kTemplate[];
extern const char kStyle[];
extern const char kScript[];
}  // namespace report_assets

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

bool read_file(const fs::path& p, std::string& out) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return false;
  std::stringstream ss;
  ss << in.rdbuf();
  out = ss.str();
  return !in.bad();
}

std::string base64(const std::string& in) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(in[i]) << 16) |
                       (static_cast<unsigned char>(in[i + 1]) << 8) |
                       static_cast<unsigned char>(in[i + 2]);
    out += {k[v >> 18], k[(v >> 12) & 63], k[(v >> 6) & 63], k[v & 63]};
  }
  if (i < in.size()) {
    unsigned v = static_cast<unsigned char>(in[i]) << 16;
    if (i + 1 < in.size()) v |= static_cast<unsigned char>(in[i + 1]) << 8;
    out += {k[v >> 18], k[(v >> 12) & 63], i + 1 < in.size() ? k[(v >> 6) & 63] : '=', '='};
  }
  return out;
}

// zlib's format, which the page inflates with DecompressionStream("deflate"): three.js shrinks
// to a quarter, the quantised points to about a half.
std::string deflate(const std::string& in) {
  uLongf size = compressBound(static_cast<uLong>(in.size()));
  std::string out(size, '\0');
  if (compress2(reinterpret_cast<Bytef*>(&out[0]), &size, reinterpret_cast<const Bytef*>(in.data()),
                static_cast<uLong>(in.size()), Z_BEST_COMPRESSION) != Z_OK)
    throw fw::RuntimeError("cannot compress the page's data (zlib)");
  out.resize(size);
  return out;
}

// errors.csv as columns: numbers where they parse, strings (the state) otherwise.
json read_csv_columns(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  std::vector<std::string> names;
  json cols = json::object();
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::stringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ',')) cells.push_back(cell);
    if (names.empty()) {
      names = cells;
      for (const auto& n : names) cols[n] = json::array();
      continue;
    }
    for (std::size_t k = 0; k < names.size(); ++k) {
      const std::string c = k < cells.size() ? cells[k] : "";
      char* end = nullptr;
      const double v = std::strtod(c.c_str(), &end);
      if (!c.empty() && end && *end == '\0')
        cols[names[k]].push_back(v);
      else
        cols[names[k]].push_back(c);
    }
  }
  return cols;
}

// A TUM file: rows of t tx ty tz qx qy qz qw.
json read_tum(const std::string& text) {
  json rows = json::array();
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    json row = json::array();
    double v;
    while (ls >> v) row.push_back(v);
    if (row.size() == 8) rows.push_back(row);
  }
  return rows;
}

// The nodes of `type` in metrics.json's stages.
std::vector<std::string> nodes_of_type(const json& metrics, const std::string& type) {
  std::vector<std::string> out;
  if (!metrics.contains("stages") || !metrics["stages"].is_object()) return out;
  for (auto it = metrics["stages"].begin(); it != metrics["stages"].end(); ++it)
    if (it->is_object() && it->value("type", "") == type) out.push_back(it.key());
  return out;
}

// Where an evaluation sink wrote its files, below the run directory: its reported `folder`
// (tpsc.sink.evaluation's parameter) when that is a plain relative path, else its node name.
fs::path sink_folder(const json& metrics, const std::string& name) {
  const json* node = nullptr;
  if (metrics.contains("nodes") && metrics["nodes"].is_object() &&
      metrics["nodes"].contains(name) && metrics["nodes"][name].is_object())
    node = &metrics["nodes"][name];
  if (!node || !node->contains("folder") || !(*node)["folder"].is_string()) return name;
  const fs::path folder((*node)["folder"].get<std::string>());
  if (folder.empty() || folder.is_absolute()) return name;
  for (const auto& part : folder)
    if (part == ".." || part == ".") return name;
  return folder;
}

std::string find_three(const std::string& given, std::vector<std::string>& notes) {
  std::string why;
  auto usable = [](const std::string& p) {
    std::error_code ec;
    return !p.empty() && fs::is_regular_file(p, ec);
  };
  if (!given.empty()) {
    if (usable(given)) return given;
    notes.push_back("no 3-D view: three.js not found at " + given + " (--three)");
    return "";
  }
  if (const char* env = std::getenv("TPSC_THREE_JS")) {
    if (usable(env)) return env;
    notes.push_back(std::string("no 3-D view: three.js not found at ") + (*env ? env : "\"\"") +
                    " ($TPSC_THREE_JS)");
    return "";
  }
  std::vector<std::string> candidates = {TPSC_THREE_JS_BUILD};
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec)
    candidates.push_back(
        (exe.parent_path().parent_path() / "share/tpsc/report/three.module.min.js").string());
  for (const auto& c : candidates)
    if (usable(c)) return c;
  notes.push_back(
      "no 3-D view: three.js was not installed with this build (cmake runs npm ci in "
      "apps/tpsc/report; docs/report.md)");
  return "";
}

// Script text must not hold "</script" (it would end the element) nor "<!--" (it changes how
// the rest is parsed): "<\/script" and "<\!--" read the same in the strings and regular
// expressions of JavaScript, where they can occur.
std::string script_safe(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    const bool end = s[i] == '<' && i + 7 < s.size() && s[i + 1] == '/' &&
                     (s.compare(i + 2, 6, "script") == 0 || s.compare(i + 2, 6, "SCRIPT") == 0);
    const bool comment = s.compare(i, 4, "<!--") == 0;
    out += s[i];
    if (end || comment) out += '\\';
  }
  return out;
}

// JSON inside <script>: '<' occurs only in strings, where \u003c is the same character.
std::string json_safe(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    if (c == '<')
      out += "\\u003c";
    else
      out += c;
  }
  return out;
}

void replace_once(std::string& s, const std::string& key, const std::string& value) {
  const std::size_t at = s.find(key);
  if (at != std::string::npos) s.replace(at, key.size(), value);
}

}  // namespace

ReportResult write_report(const std::string& run_dir, const std::string& out,
                          const std::string& three_js) {
  std::error_code ec;
  if (!fs::exists(run_dir, ec)) throw fw::ConfigError(run_dir + ": no such run directory");
  if (!fs::is_directory(run_dir, ec)) throw fw::ConfigError(run_dir + ": not a directory");
  const fs::path dir(run_dir);
  std::string text;
  if (!read_file(dir / "metrics.json", text))
    throw fw::ConfigError(run_dir +
                          ": not a run directory (no metrics.json; make one with "
                          "`tpsc run PIPELINE --out " +
                          run_dir + "`)");
  json metrics = json::parse(text, nullptr, false);
  if (metrics.is_discarded() || !metrics.is_object())
    throw fw::ConfigError((dir / "metrics.json").string() + ": not a JSON object");

  ReportResult res;
  json data;
  data["run_dir"] = fs::absolute(dir, ec).lexically_normal().string();
  data["version"] = TPSC_VERSION;
  {
    char stamp[32];
    const std::time_t now = std::time(nullptr);
    std::strftime(stamp, sizeof stamp, "%Y-%m-%d %H:%M:%S", std::localtime(&now));
    data["generated"] = stamp;
  }
  data["metrics"] = metrics;
  if (!metrics.contains("stages")) res.notes.push_back("no per-stage timing in metrics.json");

  // Evaluation sinks: errors per frame and the two trajectories.
  std::vector<std::string> evals = nodes_of_type(metrics, "tpsc.sink.evaluation");
  json ev = json::array();
  for (const auto& name : evals) {
    json e;
    e["name"] = name;
    std::string t;
    const fs::path files = dir / sink_folder(metrics, name);
    if (read_file(files / "errors.csv", t)) e["errors"] = read_csv_columns(t);
    if (read_file(files / "trajectory.txt", t)) e["trajectory"] = read_tum(t);
    if (read_file(files / "groundtruth.txt", t)) e["groundtruth"] = read_tum(t);
    if (!e.contains("errors"))
      res.notes.push_back(name + "/errors.csv is missing: no error plots for '" + name + "'");
    if (!e.contains("trajectory"))
      res.notes.push_back(name + "/trajectory.txt is missing: no trajectory plots for '" + name +
                          "'");
    ev.push_back(std::move(e));
  }
  if (evals.empty())
    res.notes.push_back(
        "no evaluation sink in this run: no error plots and no trajectories (add a "
        "tpsc.sink.evaluation node)");
  data["evaluations"] = ev;

  // The scene record (tpsc.sink.scene_recorder, `tpsc run --record-scene`).
  data["scene"] = nullptr;
  const std::vector<std::string> recorders = nodes_of_type(metrics, "tpsc.sink.scene_recorder");
  std::string three_path;
  if (recorders.empty()) {
    res.notes.push_back(
        "no 3-D view: the run recorded no scene (run with `tpsc run --record-scene` or "
        "`--report`)");
  } else {
    const fs::path sdir = dir / recorders.front();
    std::string frames, points, model;
    json fj;
    if (read_file(sdir / "frames.json", frames)) fj = json::parse(frames, nullptr, false);
    const bool have_points = read_file(sdir / "scene.bin", points);
    read_file(sdir / "model.bin", model);
    std::size_t need = 0;
    if (!fj.is_discarded() && fj.is_object() && fj["frames"].is_array())
      for (const auto& f : fj["frames"])
        need = std::max<std::size_t>(
            need, f.value("first", std::size_t{0}) + f.value("count", std::size_t{0}));
    const std::size_t pb = fj.is_object() ? fj.value("point_bytes", std::size_t{9}) : 9;
    if (fj.is_discarded() || !fj.is_object() || !fj["frames"].is_array() || !have_points ||
        points.size() < need * pb || pb != 9) {
      res.notes.push_back("no 3-D view: the scene record in " + sdir.string() +
                          " is missing or incomplete");
    } else {
      three_path = find_three(three_js, res.notes);
      if (!three_path.empty()) {
        fj["points_deflate_b64"] = base64(deflate(points.substr(0, need * pb)));
        fj["model_deflate_b64"] =
            base64(deflate(model.substr(0, model.size() - model.size() % pb)));
        data["scene"] = std::move(fj);
      }
    }
  }
  std::string three;
  if (!three_path.empty() && !read_file(three_path, three)) {
    res.notes.push_back("no 3-D view: cannot read " + three_path);
    data["scene"] = nullptr;
    three.clear();
  }
  res.three = !three.empty();
  data["notes"] = res.notes;

  std::string page = report_assets::kTemplate;
  // The big parts go in last, so that nothing in them is taken for a placeholder.
  replace_once(page, "/*@STYLE@*/", report_assets::kStyle);
  replace_once(page, "/*@SCRIPT@*/", script_safe(report_assets::kScript));
  replace_once(page, "/*@DATA@*/",
               json_safe(data.dump(-1, ' ', false, json::error_handler_t::replace)));
  replace_once(page, "/*@THREE@*/", three.empty() ? "" : base64(deflate(three)));

  res.path = out.empty() ? (dir / "report.html").string() : out;
  fw::write_file_atomic(res.path, page);
  res.bytes = page.size();
  return res;
}

fw::Pipeline load_with_scene_recorder(const std::string& pipeline, const fw::RunOptions& opt,
                                      const fw::PluginRegistry& registry) {
  // The recorder's name first: --set may address it (scene.max_points=...).
  std::vector<std::string> names;
  YAML::Node root;
  try {
    root = YAML::LoadFile(pipeline);
    for (const auto& n : root["nodes"])
      if (n.IsMap() && n["name"] && n["name"].IsScalar()) names.push_back(n["name"].Scalar());
  } catch (const YAML::Exception&) {
    fw::Pipeline::load(pipeline, registry, opt);  // throws what is wrong, naming the file's line
    throw;
  }
  std::string rec = "scene";
  for (int k = 2; std::find(names.begin(), names.end(), rec) != names.end(); ++k)
    rec = "scene_" + std::to_string(k);
  // Then the pipeline as given, without what is meant for the recorder: its errors name its own
  // lines.
  fw::RunOptions own = opt;
  own.overrides.clear();
  for (const auto& o : opt.overrides)
    if (o.rfind(rec + ".", 0) != 0) own.overrides.push_back(o);
  const fw::Pipeline original = fw::Pipeline::load(pipeline, registry, own);
  std::string cloud, fused, model, estimate, groundtruth;
  for (const auto& n : root["nodes"]) {
    const std::string name = n["name"].as<std::string>(), type = n["type"].as<std::string>();
    const sdk::ComponentInfo* info = registry.find(type);
    if (!info) continue;
    for (const auto& p : info->outputs) {
      const std::string from = name + "." + p.name;
      if (p.type == "PointCloud" && cloud.empty()) cloud = from;
      if (p.type == "PointCloud" && type == "tpsc.preprocessor.fuse" && fused.empty()) fused = from;
      if (p.type == "ObjectModel" && model.empty()) model = from;
      if (p.type == "Estimate" && estimate.empty()) estimate = from;
      if (p.type == "GroundTruth" && groundtruth.empty()) groundtruth = from;
    }
  }
  // What the (first) evaluation sink scores is what the page plots: the same estimate.
  std::string eval_node;
  for (const auto& n : root["nodes"])
    if (eval_node.empty() && n["type"].as<std::string>() == "tpsc.sink.evaluation")
      eval_node = n["name"].as<std::string>();
  if (root["connections"])
    for (const auto& c : root["connections"]) {
      const std::string to = c["to"].as<std::string>(), from = c["from"].as<std::string>();
      if (!eval_node.empty() && to == eval_node + ".estimate") estimate = from;
      if (!eval_node.empty() && to == eval_node + ".groundtruth") groundtruth = from;
    }
  YAML::Node node;
  node["name"] = rec;
  node["type"] = "tpsc.sink.scene_recorder";
  root["nodes"].push_back(node);
  auto connect = [&](const std::string& from, const std::string& port) {
    if (from.empty()) return;
    YAML::Node c;
    c["from"] = from;
    c["to"] = rec + "." + port;
    root["connections"].push_back(c);
  };
  connect(fused.empty() ? cloud : fused, "cloud");
  connect(model, "model");
  connect(estimate, "estimate");
  connect(groundtruth, "groundtruth");
  if (!root["name"]) root["name"] = original.name();

  // Next to the original, so that paths relative to its folder still resolve; removed once
  // loaded (the pipeline keeps what it read).
  const fs::path src(pipeline);
  const fs::path tmp = src.parent_path() / ("." + src.filename().string() + ".scene." +
                                            std::to_string(::getpid()) + ".yaml");
  YAML::Emitter emit;
  emit << root;
  {
    std::ofstream f(tmp);
    f << emit.c_str() << "\n";
    if (!f)
      throw fw::RuntimeError("cannot write " + tmp.string() +
                             " (--record-scene writes the pipeline with its recorder next to " +
                             "the original for a moment)");
  }
  try {
    fw::Pipeline p = fw::Pipeline::load(tmp.string(), registry, opt);
    fs::remove(tmp);
    return p;
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
}

void name_recorded_pipeline(const std::string& out_dir, const std::string& pipeline) {
  const fs::path file = fs::path(out_dir) / "metrics.json";
  std::string text;
  if (!read_file(file, text)) return;
  json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return;
  j["file"] = pipeline;
  fw::write_file_atomic(file.string(), j.dump(2) + "\n");
}

}  // namespace tpsc::cli
