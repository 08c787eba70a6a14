#include "tpsc/sequence/corpus.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "tpsc/sequence/cloud_io.h"

namespace tpsc::seq {
namespace fs = std::filesystem;

namespace {
// A one-line error naming file, line and key.
struct SpecError {
  std::string message;
};
std::string where(const std::string& file, const YAML::Node& n) {
  return file + ":" + std::to_string(n.Mark().line + 1);
}
[[noreturn]] void fail(const std::string& file, const YAML::Node& n, const std::string& what) {
  throw SpecError{where(file, n) + ": " + what};
}

void check_keys(const std::string& file, const YAML::Node& map, const std::string& context,
                const std::set<std::string>& allowed) {
  if (!map.IsMap()) fail(file, map, context + ": expected a map");
  for (auto it = map.begin(); it != map.end(); ++it) {
    const std::string k = it->first.as<std::string>();
    if (allowed.count(k)) continue;
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
    fail(file, it->first, "unknown key '" + k + "' in " + context + " (expected " + list + ")");
  }
}

template <class T>
T get(const std::string& file, const YAML::Node& map, const std::string& key,
      const std::string& context) {
  const YAML::Node n = map[key];
  try {
    return n.as<T>();
  } catch (const YAML::Exception&) {
    fail(file, n, context + "." + key + ": bad value '" + YAML::Dump(n) + "'");
  }
}

// The build options a speed or a variant may set.
const std::set<std::string> kBuildKeys = {"frames",   "rate",      "mm",    "deg",
                                          "hold",     "lift_off",  "jumps", "drop",
                                          "occluder", "path_seed", "format"};

void apply_build_keys(const std::string& file, const YAML::Node& map, const std::string& context,
                      BuildOptions& b) {
  if (map["frames"]) b.frames = get<int>(file, map, "frames", context);
  if (map["rate"]) b.rate_hz = get<double>(file, map, "rate", context);
  if (map["mm"]) b.speed_mm = get<double>(file, map, "mm", context);
  if (map["deg"]) b.speed_deg = get<double>(file, map, "deg", context);
  if (map["hold"]) b.hold = get<int>(file, map, "hold", context);
  if (map["lift_off"]) b.lift_off = get<double>(file, map, "lift_off", context);
  if (map["path_seed"]) b.path_seed = get<std::uint64_t>(file, map, "path_seed", context);
  if (map["format"]) b.format = get<std::string>(file, map, "format", context);
  std::string err;
  if (const YAML::Node j = map["jumps"]) {
    if (!j.IsSequence()) fail(file, j, context + ".jumps: expected a list of \"FRAME:CM:DEG\"");
    b.jumps.clear();
    for (const auto& x : j) {
      BuildOptions::Jump jump;
      if (!parse_jump(x.as<std::string>(), jump, err)) fail(file, x, context + ".jumps: " + err);
      b.jumps.push_back(jump);
    }
  }
  if (const YAML::Node d = map["drop"]) {
    std::string text;
    if (d.IsSequence())
      for (const auto& x : d) text += (text.empty() ? "" : ",") + x.as<std::string>();
    else
      text = d.as<std::string>();
    if (!parse_frame_list(text, b.drop, err)) fail(file, d, context + ".drop: " + err);
  }
  if (const YAML::Node oc = map["occluder"]) {
    if (!parse_frame_range(oc.as<std::string>(), b.occluder_first, b.occluder_last, err))
      fail(file, oc, context + ".occluder: " + err);
  }
}

// The options of one real entry, checked where they were given (node: its variant or entry).
void check_build(const std::string& file, const YAML::Node& node, const std::string& name,
                 const BuildOptions& b) {
  auto bad = [&](const std::string& what) { fail(file, node, name + ": " + what); };
  if (b.frames < 2) bad("frames: " + std::to_string(b.frames) + ": need >= 2 (path mode)");
  if (!(b.rate_hz > 0)) bad("rate: must be > 0");
  if (!(b.speed_mm > 0)) bad("mm: must be > 0");
  if (!(b.speed_deg >= 0)) bad("deg: must be >= 0");
  if (b.hold < 0) bad("hold: must be >= 0");
  if (!(b.lift_off >= 0 && b.lift_off <= 0.5)) bad("lift_off: expected 0..0.5 m");
  if (b.format != "binary" && b.format != "binary_compressed")
    bad("format '" + b.format + "': expected binary or binary_compressed");
  for (const auto& j : b.jumps)
    if (j.frame < 1 || j.frame >= b.frames)
      bad("jumps: frame " + std::to_string(j.frame) + " outside 1.." +
          std::to_string(b.frames - 1));
  for (int d : b.drop)
    if (d < 1 || d >= b.frames)
      bad("drop: frame " + std::to_string(d) + " outside 1.." + std::to_string(b.frames - 1));
  if (b.occluder_first >= 0 && b.occluder_last >= b.frames)
    bad("occluder: frames outside 0.." + std::to_string(b.frames - 1));
}

std::string resolve_scene(const std::string& file, const YAML::Node& n, const std::string& scene,
                          const std::string& data_dir) {
  const fs::path p = scene.size() > 4 && scene.substr(scene.size() - 4) == ".pcd"
                         ? fs::path(data_dir) / scene
                         : fs::path(data_dir) / "mosd" / (scene + ".pcd");
  if (!fs::exists(p)) fail(file, n, "scene '" + scene + "': no file " + p.string());
  // Absolute: the same entry reads the same path from any working directory.
  return fs::absolute(p).lexically_normal().string();
}

// `labels: all`: every label above the table's with at least min_points finite points.
std::vector<std::uint32_t> scene_labels(const std::string& file, const YAML::Node& n,
                                        const std::string& path, std::uint32_t table_max,
                                        int min_points) {
  LoadedCloud c;
  LoadOptions lo;
  lo.keep_normals = false;
  lo.keep_pixels = false;
  std::string err;
  if (!load_cloud(path, c, err, lo)) fail(file, n, err);
  if (c.label.empty()) fail(file, n, path + ": no 'label' field");
  std::map<std::uint32_t, int> count;
  for (auto l : c.label) ++count[l];
  std::vector<std::uint32_t> out;
  for (const auto& [l, k] : count)
    if (l > table_max && k >= min_points) out.push_back(l);
  return out;
}

struct Named {
  std::string name;
  YAML::Node node;
};
std::vector<Named> named_map(const std::string& file, const YAML::Node& root,
                             const std::string& key) {
  std::vector<Named> out;
  const YAML::Node m = root[key];
  if (!m) return out;
  if (!m.IsMap()) fail(file, m, key + ": expected a map of name: {options}");
  for (auto it = m.begin(); it != m.end(); ++it) {
    const std::string name = it->first.as<std::string>();
    const YAML::Node v = it->second.IsNull() ? YAML::Node(YAML::NodeType::Map) : it->second;
    check_keys(file, v, key + "." + name, kBuildKeys);
    out.push_back({name, it->second.IsNull() ? it->first : it->second});
  }
  return out;
}

std::vector<std::string> string_list(const std::string& file, const YAML::Node& n,
                                     const std::string& context) {
  std::vector<std::string> out;
  if (!n.IsSequence()) fail(file, n, context + ": expected a list");
  for (const auto& x : n) out.push_back(x.as<std::string>());
  return out;
}

void expand_real(const std::string& file, const YAML::Node& root, const std::string& data_dir,
                 const BuildOptions& base, CorpusSpec& out) {
  const YAML::Node scenes = root["scenes"];
  if (!scenes) return;
  if (!scenes.IsSequence()) fail(file, scenes, "scenes: expected a list");
  const auto speeds = named_map(file, root, "speeds");
  const auto variants = named_map(file, root, "variants");
  if (speeds.empty()) fail(file, scenes, "scenes: needs `speeds` (name: {mm, deg, rate})");
  if (variants.empty()) fail(file, scenes, "scenes: needs `variants` (name: {options})");
  for (const auto& sc : scenes) {
    check_keys(file, sc, "scenes[]",
               {"scene", "split", "labels", "skip", "min_points", "speeds", "variants"});
    if (!sc["scene"]) fail(file, sc, "scenes[]: missing key 'scene'");
    if (!sc["split"]) fail(file, sc, "scenes[]: missing key 'split' (tune or holdout)");
    const std::string scene = get<std::string>(file, sc, "scene", "scenes[]");
    const std::string split = get<std::string>(file, sc, "split", "scenes[]");
    if (split != "tune" && split != "holdout")
      fail(file, sc["split"], "scenes[].split: '" + split + "': expected tune or holdout");
    const std::string path = resolve_scene(file, sc["scene"], scene, data_dir);
    std::vector<std::uint32_t> labels;
    const YAML::Node ln = sc["labels"];
    if (!ln) fail(file, sc, "scenes[]: missing key 'labels' (a list, or all)");
    if (ln.IsScalar() && ln.as<std::string>() == "all") {
      const int min_points = sc["min_points"] ? get<int>(file, sc, "min_points", "scenes[]") : 2000;
      labels = scene_labels(file, ln, path, base.table_label_max, min_points);
    } else if (ln.IsSequence()) {
      for (const auto& x : ln) labels.push_back(x.as<std::uint32_t>());
    } else {
      fail(file, ln, "scenes[].labels: expected a list of labels or all");
    }
    std::set<std::uint32_t> skip;
    if (const YAML::Node sk = sc["skip"]) {
      if (!sk.IsMap()) fail(file, sk, "scenes[].skip: expected {label: reason}");
      for (auto it = sk.begin(); it != sk.end(); ++it) skip.insert(it->first.as<std::uint32_t>());
    }
    const auto only_speeds = sc["speeds"] ? string_list(file, sc["speeds"], "scenes[].speeds")
                                          : std::vector<std::string>{};
    const auto only_variants = sc["variants"]
                                   ? string_list(file, sc["variants"], "scenes[].variants")
                                   : std::vector<std::string>{};
    auto wanted = [](const std::vector<std::string>& only, const std::string& n) {
      return only.empty() || std::find(only.begin(), only.end(), n) != only.end();
    };
    for (std::uint32_t label : labels) {
      if (skip.count(label)) continue;
      for (const auto& sp : speeds) {
        if (!wanted(only_speeds, sp.name)) continue;
        for (const auto& va : variants) {
          if (!wanted(only_variants, va.name)) continue;
          CorpusEntry e;
          e.kind = "real";
          e.split = split;
          e.scene = scene;
          e.label = label;
          e.speed = sp.name;
          e.variant = va.name;
          e.name = scene + "_l" + std::to_string(label) + "_" + sp.name + "_" + va.name;
          e.build = base;
          e.build.scene = path;
          e.build.label = label;
          if (sp.node.IsMap()) apply_build_keys(file, sp.node, "speeds." + sp.name, e.build);
          if (va.node.IsMap()) apply_build_keys(file, va.node, "variants." + va.name, e.build);
          check_build(file, va.node.IsMap() ? va.node : sc, e.name, e.build);
          out.entries.push_back(e);
        }
      }
    }
  }
}

void expand_synthetic(const std::string& file, const YAML::Node& root, CorpusSpec& out) {
  const YAML::Node syn = root["synthetic"];
  if (!syn) return;
  if (!syn.IsSequence()) fail(file, syn, "synthetic: expected a list");
  static const std::set<std::string> kObjects = {"box", "juice", "milk", "kinectbox"};
  for (const auto& s : syn) {
    check_keys(file, s, "synthetic[]", {"objects", "speeds", "split"});
    if (!s["objects"] || !s["speeds"]) fail(file, s, "synthetic[]: needs 'objects' and 'speeds'");
    const std::string split =
        s["split"] ? get<std::string>(file, s, "split", "synthetic[]") : "tune";
    if (split != "tune" && split != "holdout")
      fail(file, s["split"], "synthetic[].split: '" + split + "': expected tune or holdout");
    for (const auto& o : s["objects"]) {
      const std::string obj = o.as<std::string>();
      if (!kObjects.count(obj))
        fail(file, o, "synthetic[].objects: '" + obj + "': expected box, juice, milk or kinectbox");
      for (const auto& v : s["speeds"]) {
        double speed = 0;
        try {
          speed = v.as<double>();
        } catch (const YAML::Exception&) {
          fail(file, v, "synthetic[].speeds: bad value '" + YAML::Dump(v) + "'");
        }
        CorpusEntry e;
        e.kind = "synthetic";
        e.split = split;
        e.scene = "synthetic";
        e.object = obj;
        e.synthetic_speed = speed;
        // The built-in path moves about 5.7 mm a frame at speed 1 (docs/synthetic.md).
        e.speed = speed <= 0.9 ? "slow" : (speed <= 2.6 ? "hand" : "fast");
        e.variant = "plain";
        char buf[64];
        std::snprintf(buf, sizeof buf, "synthetic_%s_s%g", obj.c_str(), speed);
        e.name = buf;
        out.entries.push_back(e);
      }
    }
  }
}

// `entries:` one by one: {name, scene, label, split, speed, variant, + build keys}.
void explicit_entries(const std::string& file, const YAML::Node& root, const std::string& data_dir,
                      const BuildOptions& base, CorpusSpec& out) {
  const YAML::Node list = root["entries"];
  if (!list) return;
  if (!list.IsSequence()) fail(file, list, "entries: expected a list");
  std::set<std::string> keys = kBuildKeys;
  for (const char* k : {"name", "scene", "label", "split", "speed", "variant"}) keys.insert(k);
  for (const auto& n : list) {
    check_keys(file, n, "entries[]", keys);
    for (const char* k : {"name", "scene", "label", "split"})
      if (!n[k]) fail(file, n, std::string("entries[]: missing key '") + k + "'");
    CorpusEntry e;
    e.kind = "real";
    e.name = get<std::string>(file, n, "name", "entries[]");
    e.scene = get<std::string>(file, n, "scene", "entries[]");
    e.label = get<std::uint32_t>(file, n, "label", "entries[]");
    e.split = get<std::string>(file, n, "split", "entries[]");
    if (e.split != "tune" && e.split != "holdout")
      fail(file, n["split"], "entries[].split: '" + e.split + "': expected tune or holdout");
    e.speed = n["speed"] ? get<std::string>(file, n, "speed", "entries[]") : "hand";
    e.variant = n["variant"] ? get<std::string>(file, n, "variant", "entries[]") : "plain";
    e.build = base;
    e.build.scene = resolve_scene(file, n["scene"], e.scene, data_dir);
    e.build.label = e.label;
    apply_build_keys(file, n, "entries[" + e.name + "]", e.build);
    check_build(file, n, e.name, e.build);
    out.entries.push_back(e);
  }
}

void check_unique(const std::string& file, const YAML::Node& root, const CorpusSpec& spec) {
  std::set<std::string> names;
  for (const auto& e : spec.entries)
    if (!names.insert(e.name).second) fail(file, root, "duplicate entry name '" + e.name + "'");
}
}  // namespace

bool load_corpus_spec(const std::string& path, const std::string& data_dir, CorpusSpec& out,
                      std::string& error) {
  out = CorpusSpec{};
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    error = path + ": cannot read";
    return false;
  } catch (const YAML::Exception& e) {
    error = path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg;
    return false;
  }
  try {
    check_keys(path, root, "the corpus spec",
               {"name", "data_dir", "frames", "format", "path_seed", "scenes", "speeds", "variants",
                "entries", "synthetic"});
    out.name = root["name"] ? get<std::string>(path, root, "name", "spec")
                            : fs::path(path).stem().string();
    std::string dd = data_dir;
    if (dd.empty() && root["data_dir"]) {
      const fs::path p = get<std::string>(path, root, "data_dir", "spec");
      dd = (p.is_relative() ? fs::path(path).parent_path() / p : p).lexically_normal().string();
    }
    if (dd.empty()) dd = "tests/data/real";
    BuildOptions base;
    base.frames = 60;
    base.format = "binary_compressed";
    if (root["frames"]) base.frames = get<int>(path, root, "frames", "spec");
    if (root["format"]) base.format = get<std::string>(path, root, "format", "spec");
    if (root["path_seed"]) base.path_seed = get<std::uint64_t>(path, root, "path_seed", "spec");
    expand_real(path, root, dd, base, out);
    explicit_entries(path, root, dd, base, out);
    expand_synthetic(path, root, out);
    check_unique(path, root, out);
    if (out.entries.empty()) fail(path, root, "no entries (scenes, entries or synthetic)");
  } catch (const SpecError& e) {
    error = e.message;
    return false;
  } catch (const YAML::Exception& e) {
    error = path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg;
    return false;
  }
  return true;
}

std::string corpus_entry_fingerprint(const CorpusEntry& e) {
  const auto& b = e.build;
  std::ostringstream s;
  s.precision(17);
  s << "builder " << kBuilderVersion << "\nname " << e.name << "\nscene " << b.scene << "\nlabel "
    << b.label << "\nframes " << b.frames << "\nrate " << b.rate_hz << "\nspeed_mm " << b.speed_mm
    << "\nspeed_deg " << b.speed_deg << "\npath_seed " << b.path_seed << "\nhold " << b.hold
    << "\nlift_off " << b.lift_off << "\nformat " << b.format << "\noccluder " << b.occluder_first
    << ":" << b.occluder_last << "\njumps";
  for (const auto& j : b.jumps) s << " " << j.frame << ":" << j.cm << ":" << j.deg;
  s << "\ndrop";
  for (int d : b.drop) s << " " << d;
  s << "\n";
  return s.str();
}

bool corpus_entry_built(const CorpusEntry& e, const std::string& dir) {
  std::ifstream in(fs::path(dir) / "entry.txt");
  if (!in) return false;
  std::stringstream s;
  s << in.rdbuf();
  return s.str() == corpus_entry_fingerprint(e);
}

bool build_corpus_entry(const CorpusEntry& e, const std::string& dir, std::string& error) {
  if (e.kind != "real") {
    error = e.name + ": kind '" + e.kind + "' is not built (synthetic entries run tpsc.source.synthetic)";
    return false;
  }
  BuildOptions o = e.build;
  o.out_dir = dir;
  BuildResult r;
  if (!build_sequence(o, r, error)) {
    error = e.name + ": " + error;
    return false;
  }
  // Written last: a directory with it is complete.
  const fs::path stamp = fs::path(dir) / "entry.txt";
  std::ofstream(stamp) << corpus_entry_fingerprint(e);
  if (!corpus_entry_built(e, dir)) {
    error = e.name + ": " + stamp.string() + ": cannot write";
    return false;
  }
  return true;
}

bool read_events(const std::string& dir, SequenceEvents& out, std::string& error) {
  const std::string path = (fs::path(dir) / "events.yaml").string();
  out = SequenceEvents{};
  try {
    const YAML::Node r = YAML::LoadFile(path);
    auto need = [&](const char* k) {
      if (!r[k]) throw std::runtime_error(std::string("missing key '") + k + "'");
      return r[k];
    };
    out.rate_hz = need("rate_hz").as<double>();
    out.frames = need("frames").as<int>();
    for (const auto& j : need("jumps"))
      out.jumps.push_back({j["frame"].as<int>(), j["cm"].as<double>(), j["deg"].as<double>()});
    for (const auto& d : need("drops")) out.drops.push_back(d.as<int>());
    if (r["holds"])
      for (const auto& h : r["holds"])
        out.holds.push_back({h["first"].as<int>(), h["last"].as<int>()});
    if (const YAML::Node l = r["lift"]) {
      out.lift_first = l["first"].as<int>();
      out.lift_last = l["last"].as<int>();
      out.lift_height = l["height"] ? l["height"].as<double>() : 0.0;
    }
    if (const YAML::Node o = r["occlusion"]) {
      out.occlusion_first = o["first"].as<int>();
      out.occlusion_last = o["last"].as<int>();
    }
    out.mean_mm = need("mean_mm").as<double>();
    out.max_mm = need("max_mm").as<double>();
    out.mean_deg = need("mean_deg").as<double>();
    out.max_deg = need("max_deg").as<double>();
  } catch (const YAML::BadFile&) {
    error = path + ": cannot read";
    return false;
  } catch (const YAML::Exception& e) {
    error = path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg;
    return false;
  } catch (const std::exception& e) {
    error = path + ": " + e.what();
    return false;
  }
  return true;
}

}  // namespace tpsc::seq
