// Model file parsing (docs/models.md) and built-in model lookup.
#include "tpsc/model/model.h"

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "tpsc/sdk/host_services.h"

namespace tpsc::model {
namespace detail {
// Generated from models/*.yaml at configure time (builtin_models.cpp).
const std::vector<std::pair<const char*, const char*>>& embedded_models();
}  // namespace detail

namespace {

namespace fs = std::filesystem;

struct Ctx {
  std::string file;
  std::string base_dir;
};

// Messages quote the file's keys and values, which YAML lets hold any character: control
// characters (a newline, a NUL that would cut what()) are written escaped, so that an error
// stays one line.
std::string one_line(const std::string& msg) {
  std::string out;
  for (const char ch : msg) {
    const auto u = static_cast<unsigned char>(ch);
    if (u >= 0x20 && u != 0x7f) {
      out += ch;
    } else if (ch == '\n') {
      out += "\\n";
    } else {
      static const char hex[] = "0123456789abcdef";
      out += "\\x";
      out += hex[u >> 4];
      out += hex[u & 15];
    }
  }
  return out;
}

[[noreturn]] void fail(const Ctx& c, const YAML::Node& n, const std::string& msg) {
  const YAML::Mark m = n.Mark();
  if (m.line < 0) throw ModelError(c.file + ": " + one_line(msg));
  throw ModelError(c.file + ":" + std::to_string(m.line + 1) + ":" + std::to_string(m.column + 1) +
                   ": " + one_line(msg));
}

// Checks that a map has only the given keys.
void keys(const Ctx& c, const YAML::Node& map, const std::string& what,
          std::initializer_list<const char*> allowed) {
  if (!map.IsMap()) fail(c, map, what + " must be a map");
  for (auto it = map.begin(); it != map.end(); ++it) {
    const std::string k = it->first.as<std::string>();
    bool ok = false;
    std::string list;
    for (const char* a : allowed) {
      if (k == a) ok = true;
      list += list.empty() ? a : std::string(", ") + a;
    }
    if (!ok) fail(c, it->first, "unknown key '" + k + "' in " + what + " (allowed: " + list + ")");
  }
}

double num(const Ctx& c, const YAML::Node& n, const std::string& what) {
  if (!n.IsScalar()) fail(c, n, what + " must be a number");
  try {
    const double v = n.as<double>();
    if (!std::isfinite(v)) fail(c, n, what + " must be finite");
    return v;
  } catch (const YAML::BadConversion&) {
    fail(c, n, what + " must be a number, got '" + n.Scalar() + "'");
  }
}

double positive(const Ctx& c, const YAML::Node& n, const std::string& what) {
  const double v = num(c, n, what);
  if (!(v > 0)) fail(c, n, what + " must be > 0");
  return v;
}

std::string str(const Ctx& c, const YAML::Node& n, const std::string& what) {
  if (!n.IsScalar()) fail(c, n, what + " must be a string");
  return n.Scalar();
}

std::vector<double> nums(const Ctx& c, const YAML::Node& n, const std::string& what,
                         std::size_t size) {
  if (!n.IsSequence() || n.size() != size)
    fail(c, n, what + " must be a list of " + std::to_string(size) + " numbers");
  std::vector<double> v;
  for (const auto& e : n) v.push_back(num(c, e, what));
  return v;
}

sdk::Vec3 vec3(const Ctx& c, const YAML::Node& n, const std::string& what) {
  const auto v = nums(c, n, what, 3);
  return {v[0], v[1], v[2]};
}

sdk::Vec3 unit3(const Ctx& c, const YAML::Node& n, const std::string& what) {
  sdk::Vec3 v = vec3(c, n, what);
  const double l = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (l < 1e-9) fail(c, n, what + " must not be the zero vector");
  for (double& x : v) x /= l;
  return v;
}

Rgb color(const Ctx& c, const YAML::Node& n, const std::string& what) {
  if (n.IsScalar()) {
    const std::string s = n.Scalar();
    if (s.size() == 7 && s[0] == '#') {
      char* end = nullptr;
      const unsigned long v = std::strtoul(s.c_str() + 1, &end, 16);
      if (end && *end == '\0')
        return Rgb{static_cast<std::uint8_t>(v >> 16), static_cast<std::uint8_t>(v >> 8),
                   static_cast<std::uint8_t>(v)};
    }
    fail(c, n, what + " must be [r, g, b] (0-255) or \"#rrggbb\", got '" + s + "'");
  }
  const auto v = nums(c, n, what, 3);
  for (double x : v)
    if (x < 0 || x > 255 || x != std::floor(x))
      fail(c, n, what + " components must be integers in 0..255");
  return Rgb{static_cast<std::uint8_t>(v[0]), static_cast<std::uint8_t>(v[1]),
             static_cast<std::uint8_t>(v[2])};
}

int axis_of(const Ctx& c, const YAML::Node& n) {
  const std::string s = str(c, n, "texture axis");
  if (s == "u" || s == "a" || s == "around") return 0;
  if (s == "v" || s == "b" || s == "along" || s == "height") return 1;
  fail(c, n, "texture axis must be u or v, got '" + s + "'");
}

void texture(const Ctx& c, const YAML::Node& n, Appearance& a) {
  if (n.IsScalar()) {
    const std::string t = n.Scalar();
    if (t != "solid") fail(c, n, "texture must be a map {type: ...} or 'solid'");
    a.texture = TextureKind::Solid;
    return;
  }
  keys(c, n, "texture", {"type", "color", "period", "axis", "from", "to"});
  if (!n["type"]) fail(c, n, "texture needs a type (solid, stripes, checker, band)");
  const std::string t = str(c, n["type"], "texture type");
  if (t == "solid")
    a.texture = TextureKind::Solid;
  else if (t == "stripes")
    a.texture = TextureKind::Stripes;
  else if (t == "checker")
    a.texture = TextureKind::Checker;
  else if (t == "band")
    a.texture = TextureKind::Band;
  else
    fail(c, n["type"], "unknown texture type '" + t + "' (solid, stripes, checker, band)");
  if (n["color"]) a.color2 = color(c, n["color"], "texture color");
  if (n["period"]) a.period = positive(c, n["period"], "texture period");
  if (n["axis"]) a.axis = axis_of(c, n["axis"]);
  if (n["from"]) a.from = num(c, n["from"], "band from");
  if (n["to"]) a.to = num(c, n["to"], "band to");
  if (a.texture == TextureKind::Band) {
    if (!n["from"] || !n["to"]) fail(c, n, "band texture needs from and to");
    if (a.to < a.from) fail(c, n["to"], "band to must be >= from");
  }
}

// A face's appearance: a colour, or a map {color, texture}.
void appearance(const Ctx& c, const YAML::Node& n, Appearance& a, const std::string& what) {
  if (n.IsSequence() || n.IsScalar()) {
    a.color = color(c, n, what);
    return;
  }
  keys(c, n, what, {"color", "texture"});
  if (n["color"]) a.color = color(c, n["color"], what + " color");
  if (n["texture"]) texture(c, n["texture"], a);
}

struct Faces {
  std::vector<sdk::Primitive> prims;
  std::vector<Appearance> looks;
};

// Common part of the shorthands: `color`, `texture` (all faces), `faces: {name: look}`.
void face_looks(const Ctx& c, const YAML::Node& n, Faces& f) {
  Appearance all;
  if (n["color"]) all.color = color(c, n["color"], "color");
  if (n["texture"]) texture(c, n["texture"], all);
  f.looks.assign(f.prims.size(), all);
  if (!n["faces"]) return;
  const YAML::Node faces = n["faces"];
  if (!faces.IsMap()) fail(c, faces, "faces must be a map {face name: color or {color, texture}}");
  for (auto it = faces.begin(); it != faces.end(); ++it) {
    const std::string name = it->first.as<std::string>();
    std::size_t i = 0;
    std::string names;
    for (; i < f.prims.size(); ++i) {
      if (f.prims[i].name == name) break;
    }
    if (i == f.prims.size()) {
      for (const auto& p : f.prims) names += (names.empty() ? "" : ", ") + p.name;
      fail(c, it->first, "unknown face '" + name + "' (faces: " + names + ")");
    }
    appearance(c, it->second, f.looks[i], "face '" + name + "'");
  }
}

sdk::Primitive primitive(const Ctx& c, const YAML::Node& n, Appearance& look) {
  if (!n.IsMap()) fail(c, n, "a primitive must be a map {name, type, ...}");
  if (!n["type"]) fail(c, n, "primitive needs a type (plane, cylinder, sphere)");
  if (!n["name"]) fail(c, n, "primitive needs a name");
  const std::string type = str(c, n["type"], "type");
  sdk::Primitive p;
  p.name = str(c, n["name"], "name");
  if (p.name.empty()) fail(c, n["name"], "primitive name must not be empty");
  if (n["color"]) look.color = color(c, n["color"], "color");
  if (n["texture"]) texture(c, n["texture"], look);
  auto perp_u = [&](const sdk::Vec3& dir, const char* key) {
    Eigen::Vector3d d(dir[0], dir[1], dir[2]), u;
    if (n[key]) {
      const sdk::Vec3 g = unit3(c, n[key], key);
      u = Eigen::Vector3d(g[0], g[1], g[2]);
      u -= u.dot(d) * d;
      if (u.norm() < 1e-6)
        fail(c, n[key], std::string(key) + " must not be parallel to the normal/axis");
    } else {
      u = std::fabs(d.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
      u -= u.dot(d) * d;
    }
    u.normalize();
    const Eigen::Vector3d v = d.cross(u);
    p.u = {u.x(), u.y(), u.z()};
    p.v = {v.x(), v.y(), v.z()};
  };
  if (type == "plane") {
    keys(c, n, "plane primitive",
         {"name", "type", "point", "normal", "u", "half_size", "radius", "color", "texture"});
    p.kind = sdk::PrimitiveKind::Plane;
    if (!n["point"] || !n["normal"]) fail(c, n, "plane needs point and normal");
    p.point = vec3(c, n["point"], "point");
    p.direction = unit3(c, n["normal"], "normal");
    perp_u(p.direction, "u");
    if (n["half_size"] && n["radius"]) fail(c, n, "plane takes half_size or radius, not both");
    if (n["half_size"]) {
      const auto h = nums(c, n["half_size"], "half_size", 2);
      if (!(h[0] > 0 && h[1] > 0)) fail(c, n["half_size"], "half_size must be > 0");
      p.half_u = h[0];
      p.half_v = h[1];
    }
    if (n["radius"]) {
      p.radius = positive(c, n["radius"], "radius");
      p.half_u = p.half_v = p.radius;
    }
  } else if (type == "cylinder") {
    keys(c, n, "cylinder primitive",
         {"name", "type", "point", "axis", "u", "radius", "height", "color", "texture"});
    p.kind = sdk::PrimitiveKind::Cylinder;
    if (!n["radius"] || !n["axis"]) fail(c, n, "cylinder needs axis and radius");
    p.point = n["point"] ? vec3(c, n["point"], "point") : sdk::Vec3{0, 0, 0};
    p.direction = unit3(c, n["axis"], "axis");
    perp_u(p.direction, "u");
    p.radius = positive(c, n["radius"], "radius");
    if (n["height"]) {
      const auto h = nums(c, n["height"], "height", 2);
      if (!(h[1] > h[0])) fail(c, n["height"], "height [min, max] needs max > min");
      p.h_min = h[0];
      p.h_max = h[1];
    }
  } else if (type == "sphere") {
    keys(c, n, "sphere primitive",
         {"name", "type", "center", "radius", "pole", "u", "color", "texture"});
    p.kind = sdk::PrimitiveKind::Sphere;
    if (!n["radius"]) fail(c, n, "sphere needs a radius");
    p.point = n["center"] ? vec3(c, n["center"], "center") : sdk::Vec3{0, 0, 0};
    p.direction = n["pole"] ? unit3(c, n["pole"], "pole") : sdk::Vec3{0, 0, 1};
    perp_u(p.direction, "u");
    p.radius = positive(c, n["radius"], "radius");
    p.half_u = p.half_v = p.radius;
  } else {
    fail(c, n["type"], "unknown primitive type '" + type + "' (plane, cylinder, sphere)");
  }
  return p;
}

Model parse(const Ctx& c, const YAML::Node& root) {
  if (!root.IsMap())
    fail(c, root, "a model file must be a map (name, box|cylinder|sphere|primitives, ...)");
  keys(c, root, "model",
       {"name", "description", "box", "cylinder", "sphere", "primitives", "surface", "environment",
        "symmetry"});
  Model m;
  m.source = c.file;
  if (root["name"]) m.object.name = str(c, root["name"], "name");
  if (m.object.name.empty()) m.object.name = fs::path(c.file).stem().string();
  Faces all;
  int shorthands = 0;
  if (root["box"]) {
    const YAML::Node b = root["box"];
    keys(c, b, "box", {"size", "color", "texture", "faces"});
    if (!b["size"]) fail(c, b, "box needs size [x, y, z]");
    const sdk::Vec3 s = vec3(c, b["size"], "box size");
    for (double v : s)
      if (!(v > 0)) fail(c, b["size"], "box size must be > 0");
    Faces f{box_faces(s), {}};
    face_looks(c, b, f);
    all = f;
    ++shorthands;
  }
  if (root["cylinder"]) {
    const YAML::Node b = root["cylinder"];
    keys(c, b, "cylinder", {"radius", "height", "color", "texture", "faces"});
    if (!b["radius"] || !b["height"]) fail(c, b, "cylinder needs radius and height");
    Faces f{cylinder_faces(positive(c, b["radius"], "radius"), positive(c, b["height"], "height")),
            {}};
    face_looks(c, b, f);
    all = f;
    ++shorthands;
  }
  if (root["sphere"]) {
    const YAML::Node b = root["sphere"];
    keys(c, b, "sphere", {"radius", "color", "texture"});
    if (!b["radius"]) fail(c, b, "sphere needs radius");
    Faces f{{sphere_primitive(positive(c, b["radius"], "radius"), "sphere")}, {}};
    face_looks(c, b, f);
    all = f;
    ++shorthands;
  }
  if (shorthands > 1)
    fail(c, root, "use at most one of box, cylinder, sphere (add more shapes under primitives)");
  if (root["primitives"]) {
    const YAML::Node ps = root["primitives"];
    if (!ps.IsSequence()) fail(c, ps, "primitives must be a list");
    for (const auto& pn : ps) {
      Appearance look;
      sdk::Primitive p = primitive(c, pn, look);
      for (const auto& q : all.prims)
        if (q.name == p.name) fail(c, pn["name"], "duplicate primitive name '" + p.name + "'");
      all.prims.push_back(p);
      all.looks.push_back(look);
    }
  }
  m.object.primitives = all.prims;
  m.appearance = all.looks;

  double spacing = 0;
  int target = 1000;
  if (root["surface"]) {
    const YAML::Node s = root["surface"];
    keys(c, s, "surface", {"file", "spacing", "points"});
    if (s["spacing"] && s["points"]) fail(c, s, "surface takes spacing or points, not both");
    if (s["spacing"]) spacing = positive(c, s["spacing"], "surface spacing");
    if (s["points"]) {
      const double v = num(c, s["points"], "surface points");
      if (v < 1 || v != std::floor(v))
        fail(c, s["points"], "surface points must be a positive integer");
      target = static_cast<int>(v);
    }
    if (s["file"]) {
      const std::string f = str(c, s["file"], "surface file");
      fs::path p(f);
      if (p.is_relative()) p = fs::path(c.base_dir) / p;
      try {
        // A mesh is sampled at `spacing` (default 2 mm); clouds and samples are thinned to
        // `points` (default 1000) unless spacing was given.
        m.object.surface =
            load_surface_file(p.string(), spacing > 0 ? spacing : 0.002, s["spacing"] ? 0 : target);
      } catch (const ModelError& e) {
        fail(c, s["file"], e.what());
      }
    }
  }
  if (m.object.primitives.empty() && m.object.surface.empty())
    fail(c, root, "model has no shape: give box, cylinder, sphere, primitives or surface.file");

  if (root["environment"]) {
    const YAML::Node env = root["environment"];
    if (!env.IsSequence()) fail(c, env, "environment must be a list of {model, scene, type}");
    for (const auto& e : env) {
      keys(c, e, "environment constraint", {"model", "scene", "type", "distance"});
      if (!e["model"] || !e["scene"]) fail(c, e, "environment constraint needs model and scene");
      sdk::EnvironmentConstraint ec;
      ec.model_primitive = str(c, e["model"], "model");
      ec.scene_primitive = str(c, e["scene"], "scene");
      if (find_primitive(m.object, ec.model_primitive) < 0) {
        std::string names;
        for (const auto& p : m.object.primitives) names += (names.empty() ? "" : ", ") + p.name;
        fail(c, e["model"],
             "unknown model primitive '" + ec.model_primitive +
                 "' (primitives: " + (names.empty() ? "none" : names) + ")");
      }
      if (e["type"]) {
        ec.type = str(c, e["type"], "type");
        if (ec.type != "coincident" && ec.type != "distance" && ec.type != "parallel")
          fail(c, e["type"],
               "constraint type must be coincident, distance or parallel, got '" + ec.type + "'");
      }
      if (e["distance"]) ec.distance = num(c, e["distance"], "distance");
      if (ec.type == "distance" && !e["distance"])
        fail(c, e, "a distance constraint needs distance");
      m.object.environment.push_back(ec);
    }
  }

  if (root["symmetry"]) {
    const YAML::Node s = root["symmetry"];
    if (s.IsScalar()) {
      m.symmetry_rule = s.Scalar();
      if (m.symmetry_rule != "auto" && m.symmetry_rule != "shape" && m.symmetry_rule != "none")
        fail(c, s,
             "symmetry must be auto, shape, none or a list of axes, got '" + s.Scalar() + "'");
    } else if (s.IsSequence()) {
      m.symmetry_rule = "explicit";
      for (const auto& a : s)
        m.object.symmetry_rotation_axes.push_back(unit3(c, a, "symmetry axis"));
    } else {
      fail(c, s, "symmetry must be auto, shape, none or a list of axes");
    }
  }
  finalize(m, spacing, target);
  return m;
}

}  // namespace

Model parse_model(const std::string& yaml_text, const std::string& source_name,
                  const std::string& base_dir) {
  const Ctx c{source_name, base_dir};
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::ParserException& e) {
    throw ModelError(source_name + ":" + std::to_string(e.mark.line + 1) + ":" +
                     std::to_string(e.mark.column + 1) + ": " + one_line(e.msg));
  }
  try {
    return parse(c, root);
  } catch (const ModelError&) {
    throw;
  } catch (const YAML::Exception& e) {
    throw ModelError(source_name + ":" + std::to_string(e.mark.line + 1) + ":" +
                     std::to_string(e.mark.column + 1) + ": " + one_line(e.msg));
  }
}

Model load_model_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ModelError(path + ": cannot open model file");
  std::stringstream ss;
  ss << in.rdbuf();
  const fs::path dir = fs::path(path).parent_path();
  return parse_model(ss.str(), path, dir.empty() ? "." : dir.string());
}

namespace {
std::vector<std::string> search_dirs(const std::vector<std::string>& data_path) {
  std::vector<std::string> dirs;
  for (const auto& d : data_path) {
    dirs.push_back(d);
    dirs.push_back((fs::path(d) / "models").string());
  }
  for (const auto& d : sdk::search_path_from_env("TPSC_DATA_PATH")) {
    dirs.push_back(d);
    dirs.push_back((fs::path(d) / "models").string());
  }
#ifdef TPSC_MODELS_SOURCE_DIR
  dirs.push_back(TPSC_MODELS_SOURCE_DIR);
#endif
#ifdef TPSC_MODELS_INSTALL_DIR
  dirs.push_back(TPSC_MODELS_INSTALL_DIR);
#endif
  return dirs;
}
}  // namespace

std::string find_model(const std::string& name, const std::vector<std::string>& data_path) {
  if (name.empty()) return {};
  for (const auto& d : search_dirs(data_path)) {
    const fs::path p = fs::path(d) / (name + ".yaml");
    std::error_code ec;
    if (fs::is_regular_file(p, ec)) return p.string();
  }
  return {};
}

std::vector<std::string> builtin_model_names() {
  std::vector<std::string> names;
  for (const auto& e : detail::embedded_models()) names.emplace_back(e.first);
  return names;
}

Model load_model(const std::string& name_or_path, const std::vector<std::string>& data_path) {
  const std::string& s = name_or_path;
  const bool is_path = s.find('/') != std::string::npos ||
                       (s.size() > 5 && s.compare(s.size() - 5, 5, ".yaml") == 0) ||
                       (s.size() > 4 && s.compare(s.size() - 4, 4, ".yml") == 0);
  if (is_path) return load_model_file(s);
  const std::string path = find_model(s, data_path);
  if (!path.empty()) return load_model_file(path);
  for (const auto& e : detail::embedded_models())
    if (s == e.first) return parse_model(e.second, std::string("builtin:") + e.first + ".yaml");
  std::string searched, names;
  for (const auto& d : search_dirs(data_path)) searched += (searched.empty() ? "" : ", ") + d;
  for (const auto& n : builtin_model_names()) names += (names.empty() ? "" : ", ") + n;
  throw ModelError("unknown object model '" + s + "' (built-in: " + names + "; searched " +
                   searched + ")");
}

}  // namespace tpsc::model
