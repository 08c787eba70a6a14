#include "tpsc/model/mesh_formats.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string_view>

namespace tpsc::model {
namespace fs = std::filesystem;

int ply_type_size(PlyType t) {
  switch (t) {
    case PlyType::Int8:
    case PlyType::Uint8:
      return 1;
    case PlyType::Int16:
    case PlyType::Uint16:
      return 2;
    case PlyType::Int32:
    case PlyType::Uint32:
    case PlyType::Float32:
      return 4;
    case PlyType::Float64:
      return 8;
  }
  return 0;
}

const PlyProperty* PlyData::find(const std::string& name) const {
  for (const auto& p : properties)
    if (p.name == name) return &p;
  return nullptr;
}

namespace {

template <class T>
T load(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

double as_double(const std::uint8_t* p, PlyType t) {
  switch (t) {
    case PlyType::Int8:
      return load<std::int8_t>(p);
    case PlyType::Uint8:
      return load<std::uint8_t>(p);
    case PlyType::Int16:
      return load<std::int16_t>(p);
    case PlyType::Uint16:
      return load<std::uint16_t>(p);
    case PlyType::Int32:
      return load<std::int32_t>(p);
    case PlyType::Uint32:
      return load<std::uint32_t>(p);
    case PlyType::Float32:
      return load<float>(p);
    case PlyType::Float64:
      return load<double>(p);
  }
  return 0;
}

// A double as a float; beyond float's range infinite, as parsing the number as a float gives (a
// plain cast of such a value is undefined behaviour).
float to_float(double v) {
  constexpr double big = std::numeric_limits<float>::max();
  if (std::fabs(v) > big) return v > 0 ? HUGE_VALF : -HUGE_VALF;
  return static_cast<float>(v);
}

// A colour channel: clamped to 0-255, NaN as 0.
std::uint8_t to_channel(double v) {
  if (!(v > 0)) return 0;
  return v >= 255 ? 255 : static_cast<std::uint8_t>(std::lround(v));
}

bool read_file(const std::string& path, std::string& text, std::string& why) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    why = "cannot open";
    return false;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  text = ss.str();
  return true;
}

bool parse_type(const std::string& s, PlyType& t) {
  static const std::pair<const char*, PlyType> names[] = {
      {"char", PlyType::Int8},      {"int8", PlyType::Int8},       {"uchar", PlyType::Uint8},
      {"uint8", PlyType::Uint8},    {"short", PlyType::Int16},     {"int16", PlyType::Int16},
      {"ushort", PlyType::Uint16},  {"uint16", PlyType::Uint16},   {"int", PlyType::Int32},
      {"int32", PlyType::Int32},    {"uint", PlyType::Uint32},     {"uint32", PlyType::Uint32},
      {"float", PlyType::Float32},  {"float32", PlyType::Float32}, {"double", PlyType::Float64},
      {"float64", PlyType::Float64}};
  for (const auto& [name, type] : names)
    if (s == name) {
      t = type;
      return true;
    }
  return false;
}

struct Property {
  std::string name;
  PlyType type = PlyType::Float32;
  bool list = false;
  PlyType count_type = PlyType::Uint8;
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> properties;
};

enum class Format { Ascii, LittleEndian, BigEndian };

struct Header {
  Format format = Format::Ascii;
  std::vector<Element> elements;
  std::uint32_t cols = 0, rows = 0;
  std::size_t body = 0;  // offset of the first byte after end_header's line
};

bool parse_count(const std::string& s, std::uint64_t limit, std::uint64_t& n) {
  if (s.empty() || s.size() > 19 || s.find_first_not_of("0123456789") != std::string::npos)
    return false;
  n = std::stoull(s);
  return n <= limit;
}

// The header, up to end_header. Every element takes at least a byte of the file (ascii: a
// character; binary: a value, or for an element without properties nothing, still bounded), so a
// count beyond the file's size is refused here, before anything is sized by it.
bool parse_header(const std::string& text, Header& h, std::string& why) {
  constexpr std::size_t kMaxHeader = 64 << 10;
  std::size_t pos = 0;
  bool magic = false, format = false;
  const std::uint64_t file_size = text.size();
  for (int line_no = 1;; ++line_no) {
    const std::size_t eol = text.find('\n', pos);
    if (eol == std::string::npos || eol > kMaxHeader) {
      why = "malformed PLY: no end_header line in the first 64 KiB";
      return false;
    }
    std::string line = text.substr(pos, eol - pos);
    pos = eol + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ss(line);
    std::string key;
    ss >> key;
    const std::string where = "malformed PLY header line " + std::to_string(line_no) + ": ";
    if (line_no == 1) {
      if (key != "ply") {
        why = "not a PLY file (no 'ply' first line)";
        return false;
      }
      magic = true;
      continue;
    }
    if (key == "end_header") break;
    if (key.empty() || key == "comment") continue;
    if (key == "obj_info") {
      std::string what, value;
      ss >> what >> value;
      std::uint64_t n = 0;
      if ((what == "num_cols" || what == "num_rows") && parse_count(value, UINT32_MAX, n))
        (what == "num_cols" ? h.cols : h.rows) = static_cast<std::uint32_t>(n);
      continue;
    }
    if (key == "format") {
      std::string f;
      ss >> f;
      if (f == "ascii") {
        h.format = Format::Ascii;
      } else if (f == "binary_little_endian") {
        h.format = Format::LittleEndian;
      } else if (f == "binary_big_endian") {
        h.format = Format::BigEndian;
      } else {
        why = where + "unknown format '" + f.substr(0, 32) + "'";
        return false;
      }
      format = true;
      continue;
    }
    if (key == "element") {
      Element e;
      std::string count;
      ss >> e.name >> count;
      if (e.name.empty() || !parse_count(count, file_size, e.count)) {
        why = where + "element '" + e.name.substr(0, 32) + "' count '" + count.substr(0, 24) +
              "' is not a count of at most the file's " + std::to_string(file_size) + " bytes";
        return false;
      }
      h.elements.push_back(std::move(e));
      continue;
    }
    if (key == "property") {
      if (h.elements.empty()) {
        why = where + "a property before any element";
        return false;
      }
      Property p;
      std::string type;
      ss >> type;
      if (type == "list") {
        std::string count_type, item_type;
        ss >> count_type >> item_type >> p.name;
        p.list = true;
        if (!parse_type(count_type, p.count_type) || !parse_type(item_type, p.type) ||
            p.count_type == PlyType::Float32 || p.count_type == PlyType::Float64) {
          why = where + "bad list types '" + count_type.substr(0, 16) + " " +
                item_type.substr(0, 16) + "'";
          return false;
        }
      } else {
        ss >> p.name;
        if (!parse_type(type, p.type)) {
          why = where + "unknown property type '" + type.substr(0, 32) + "'";
          return false;
        }
      }
      if (p.name.empty()) {
        why = where + "property without a name";
        return false;
      }
      if (h.elements.back().properties.size() >= 1024) {
        why = where + "more than 1024 properties";
        return false;
      }
      h.elements.back().properties.push_back(std::move(p));
      continue;
    }
    why = where + "unknown keyword '" + key.substr(0, 32) + "'";
    return false;
  }
  if (!magic || !format) {
    why = "malformed PLY header: no format line";
    return false;
  }
  h.body = pos;
  return true;
}

// The body, value by value: ascii tokens or binary values of either byte order.
class Body {
 public:
  Body(const std::string& text, std::size_t at, Format f)
      : p_(text.data() + at), end_(text.data() + text.size()), format_(f) {}
  std::size_t left() const { return static_cast<std::size_t>(end_ - p_); }
  bool ascii() const { return format_ == Format::Ascii; }

  // One value of type t, stored little-endian as t at `to`.
  bool value(PlyType t, std::uint8_t* to, std::string& why) {
    return ascii() ? ascii_value(t, to, why) : binary_value(t, to, why);
  }
  // A list count or index, as a non-negative integer.
  bool integer(PlyType t, std::uint64_t& n, std::string& why) {
    std::uint8_t raw[8];
    if (!value(t, raw, why)) return false;
    const double v = as_double(raw, t);
    if (!(v >= 0 && v < 1e18 && v == std::floor(v))) {
      why = "malformed: a list count or index that is not a non-negative integer";
      return false;
    }
    n = static_cast<std::uint64_t>(v);
    return true;
  }

 private:
  bool binary_value(PlyType t, std::uint8_t* to, std::string& why) {
    const int size = ply_type_size(t);
    if (left() < static_cast<std::size_t>(size)) {
      why = "truncated: the binary data ends early";
      return false;
    }
    std::memcpy(to, p_, static_cast<std::size_t>(size));
    if (format_ == Format::BigEndian) std::reverse(to, to + size);
    p_ += size;
    return true;
  }
  bool ascii_value(PlyType t, std::uint8_t* to, std::string& why) {
    while (p_ < end_ && std::isspace(static_cast<unsigned char>(*p_))) ++p_;
    const char* b = p_;
    while (p_ < end_ && !std::isspace(static_cast<unsigned char>(*p_))) ++p_;
    if (b == p_) {
      why = "truncated: the ascii data ends early";
      return false;
    }
    const std::string_view token(b, static_cast<std::size_t>(p_ - b));
    double v = 0;
    const auto r = std::from_chars(token.data(), token.data() + token.size(), v);
    if (r.ec != std::errc() || r.ptr != token.data() + token.size()) {
      why = "malformed: '" + std::string(token.substr(0, 24)) + "' is not a number";
      return false;
    }
    return store(v, t, to, token, why);
  }
  static bool store(double v, PlyType t, std::uint8_t* to, std::string_view token,
                    std::string& why) {
    auto in_range = [&](double lo, double hi) {
      if (v >= lo && v <= hi && v == std::floor(v)) return true;
      why = "malformed: '" + std::string(token.substr(0, 24)) + "' is out of its integer type";
      return false;
    };
    auto put = [to](auto x) { std::memcpy(to, &x, sizeof x); };
    switch (t) {
      case PlyType::Int8:
        if (!in_range(-128, 127)) return false;
        put(static_cast<std::int8_t>(v));
        return true;
      case PlyType::Uint8:
        if (!in_range(0, 255)) return false;
        put(static_cast<std::uint8_t>(v));
        return true;
      case PlyType::Int16:
        if (!in_range(-32768, 32767)) return false;
        put(static_cast<std::int16_t>(v));
        return true;
      case PlyType::Uint16:
        if (!in_range(0, 65535)) return false;
        put(static_cast<std::uint16_t>(v));
        return true;
      case PlyType::Int32:
        if (!in_range(-2147483648.0, 2147483647.0)) return false;
        put(static_cast<std::int32_t>(v));
        return true;
      case PlyType::Uint32:
        if (!in_range(0, 4294967295.0)) return false;
        put(static_cast<std::uint32_t>(v));
        return true;
      case PlyType::Float32:
        put(to_float(v));
        return true;
      case PlyType::Float64:
        put(v);
        return true;
    }
    return false;
  }

  const char* p_;
  const char* end_;
  Format format_;
};

std::string vertex_name(std::string name) {
  if (name.rfind("diffuse_", 0) == 0) name = name.substr(8);
  if (name == "nx") return "normal_x";
  if (name == "ny") return "normal_y";
  if (name == "nz") return "normal_z";
  return name;
}

// The least bytes an element's record takes: a value (ascii: a character and a separator).
std::uint64_t least_record_bytes(const Element& e, bool ascii) {
  std::uint64_t bytes = 0;
  for (const auto& p : e.properties)
    bytes += ascii ? 2 : static_cast<std::uint64_t>(ply_type_size(p.list ? p.count_type : p.type));
  return bytes;
}

bool read_vertices(Body& body, const Element& e, PlyData& out, std::string& why) {
  if (e.count > UINT32_MAX) {
    why = "malformed PLY: more than 2^32 vertices";
    return false;
  }
  for (const auto& p : e.properties) {
    if (p.list) {
      why = "malformed PLY: vertex list property '" + p.name.substr(0, 32) + "' (not supported)";
      return false;
    }
    PlyProperty q{vertex_name(p.name), p.type, out.stride};
    if (out.find(q.name)) {
      why = "malformed PLY: vertex property '" + q.name.substr(0, 32) + "' twice";
      return false;
    }
    out.properties.push_back(q);
    out.stride += static_cast<std::uint32_t>(ply_type_size(p.type));
  }
  if (e.count * least_record_bytes(e, body.ascii()) > body.left() + 1) {
    why = "truncated: " + std::to_string(body.left()) + " bytes of data cannot hold " +
          std::to_string(e.count) + " vertices";
    return false;
  }
  out.vertices = static_cast<std::uint32_t>(e.count);
  out.vertex_data.resize(static_cast<std::size_t>(e.count) * out.stride);
  std::uint8_t* to = out.vertex_data.data();
  for (std::uint64_t v = 0; v < e.count; ++v)
    for (const auto& p : out.properties)
      if (!body.value(p.type, to + v * out.stride + p.offset, why)) {
        why = "vertex " + std::to_string(v) + " '" + p.name + "': " + why;
        return false;
      }
  return true;
}

// Reads an element's records; the `face` element's vertex_indices (or vertex_index) lists go to
// out when faces are wanted, every other value is read past.
bool read_element(Body& body, const Element& e, PlyData* faces, std::string& why) {
  if (e.count * least_record_bytes(e, body.ascii()) > body.left() + 1) {
    why = "truncated: " + std::to_string(body.left()) + " bytes of data cannot hold " +
          std::to_string(e.count) + " '" + e.name.substr(0, 32) + "' elements";
    return false;
  }
  if (faces) faces->face_start.assign(1, 0);
  std::uint8_t raw[8];
  for (std::uint64_t i = 0; i < e.count; ++i) {
    for (const auto& p : e.properties) {
      const bool indices =
          faces && p.list && (p.name == "vertex_indices" || p.name == "vertex_index");
      std::uint64_t n = 1;
      if (p.list && !body.integer(p.count_type, n, why)) return false;
      if (p.list && n * (body.ascii() ? 2 : ply_type_size(p.type)) > body.left() + 1) {
        why = "truncated: a list of " + std::to_string(n) + " values in " +
              std::to_string(body.left()) + " bytes";
        return false;
      }
      for (std::uint64_t k = 0; k < n; ++k) {
        if (!indices) {
          if (!body.value(p.type, raw, why)) return false;
          continue;
        }
        std::uint64_t index = 0;
        if (!body.integer(p.type, index, why)) return false;
        if (index >= faces->vertices) {
          why = "face " + std::to_string(i) + ": vertex index " + std::to_string(index) + " of " +
                std::to_string(faces->vertices) + " vertices";
          return false;
        }
        faces->face_vertex.push_back(static_cast<std::uint32_t>(index));
      }
    }
    if (faces) faces->face_start.push_back(static_cast<std::uint32_t>(faces->face_vertex.size()));
  }
  return true;
}

}  // namespace

double PlyData::value(const PlyProperty& p, std::size_t vertex) const {
  return as_double(vertex_data.data() + vertex * stride + p.offset, p.type);
}

bool read_ply(const std::string& path, PlyData& out, std::string& why, bool read_faces) {
  out = PlyData{};
  std::string text;
  if (!read_file(path, text, why)) return false;
  Header h;
  if (!parse_header(text, h, why)) return false;
  Body body(text, h.body, h.format);
  bool vertices = false;
  for (const Element& e : h.elements) {
    if (e.name == "vertex" && !vertices) {
      if (!read_vertices(body, e, out, why)) return false;
      vertices = true;
      continue;
    }
    // Faces index the vertices, so they are read only after them.
    const bool faces = read_faces && vertices && e.name == "face";
    if (!read_element(body, e, faces ? &out : nullptr, why)) {
      why = "element '" + e.name.substr(0, 32) + "': " + why;
      return false;
    }
  }
  if (!vertices) {
    why = "malformed PLY: no vertex element";
    return false;
  }
  if (std::uint64_t{h.cols} * h.rows == out.vertices) {
    out.cols = h.cols;
    out.rows = h.rows;
  }
  return true;
}

namespace {

bool mesh_from_ply(const std::string& path, PolygonMesh& out, std::string& why) {
  PlyData ply;
  if (!read_ply(path, ply, why, true)) return false;
  const PlyProperty* x = ply.find("x");
  const PlyProperty* y = ply.find("y");
  const PlyProperty* z = ply.find("z");
  if (!x || !y || !z) {
    why = "no x y z vertex properties";
    return false;
  }
  const PlyProperty* r = ply.find("red");
  const PlyProperty* g = ply.find("green");
  const PlyProperty* b = ply.find("blue");
  const bool colors = r && g && b;
  out.xyz.reserve(3 * std::size_t{ply.vertices});
  for (std::size_t v = 0; v < ply.vertices; ++v) {
    for (const PlyProperty* p : {x, y, z}) out.xyz.push_back(to_float(ply.value(*p, v)));
    if (colors)
      for (const PlyProperty* p : {r, g, b}) out.rgb.push_back(to_channel(ply.value(*p, v)));
  }
  if (!ply.face_start.empty()) {
    out.face_start = std::move(ply.face_start);
    out.face_vertex = std::move(ply.face_vertex);
  }
  return true;
}

// `i`, `i/t`, `i//n` or `i/t/n`: the vertex index i, 1-based, or negative from the end.
bool obj_index(std::string_view token, std::size_t vertices, std::uint32_t& index) {
  long long i = 0;
  const auto r = std::from_chars(token.data(), token.data() + token.size(), i);
  if (r.ec != std::errc() || (r.ptr != token.data() + token.size() && *r.ptr != '/')) return false;
  const long long n = static_cast<long long>(vertices);
  if (i < 0) i += n + 1;
  if (i < 1 || i > n) return false;
  index = static_cast<std::uint32_t>(i - 1);
  return true;
}

bool mesh_from_obj(const std::string& text, PolygonMesh& out, std::string& why) {
  std::istringstream in(text);
  std::string line;
  std::size_t colored = 0;
  std::vector<std::uint8_t> rgb;
  for (std::size_t line_no = 1; std::getline(in, line); ++line_no) {
    std::istringstream ss(line);
    std::string key;
    ss >> key;
    const std::string where = "line " + std::to_string(line_no) + ": ";
    if (key == "v") {
      double c[7];
      int k = 0;
      while (k < 7 && ss >> c[k]) ++k;
      if (k < 3) {
        why = where + "a vertex needs x y z";
        return false;
      }
      for (int j = 0; j < 3; ++j) out.xyz.push_back(to_float(c[j]));
      if (k >= 6) {
        ++colored;
        for (int j = 3; j < 6; ++j) rgb.push_back(to_channel(c[j] * 255));
      } else {
        rgb.insert(rgb.end(), 3, 0);
      }
    } else if (key == "f") {
      std::string token;
      std::size_t corners = 0;
      while (ss >> token) {
        std::uint32_t index = 0;
        if (!obj_index(token, out.vertices(), index)) {
          why = where + "face vertex '" + token.substr(0, 24) + "' is not one of the " +
                std::to_string(out.vertices()) + " vertices before it";
          return false;
        }
        out.face_vertex.push_back(index);
        ++corners;
      }
      if (corners < 3) {
        why = where + "a face needs 3 vertices";
        return false;
      }
      out.face_start.push_back(static_cast<std::uint32_t>(out.face_vertex.size()));
    }
  }
  // Colours only when every vertex has them (a partly coloured mesh is taken as uncoloured).
  if (colored > 0 && colored == out.vertices()) out.rgb = std::move(rgb);
  return true;
}

void add_triangle(PolygonMesh& out, const float* corners) {
  for (int k = 0; k < 3; ++k) {
    out.face_vertex.push_back(static_cast<std::uint32_t>(out.vertices()));
    out.xyz.insert(out.xyz.end(), corners + 3 * k, corners + 3 * k + 3);
  }
  out.face_start.push_back(static_cast<std::uint32_t>(out.face_vertex.size()));
}

bool mesh_from_stl(const std::string& text, PolygonMesh& out, std::string& why) {
  // Binary: an 80-byte header, a uint32 triangle count, 50 bytes a triangle (a normal, three
  // corners, a uint16). Its header may itself start with "solid", so the size decides first.
  if (text.size() >= 84) {
    std::uint32_t n = 0;
    std::memcpy(&n, text.data() + 80, 4);
    if (text.size() == 84 + 50ull * n) {
      for (std::uint32_t t = 0; t < n; ++t) {
        float f[12];
        std::memcpy(f, text.data() + 84 + 50ull * t, sizeof f);
        add_triangle(out, f + 3);
      }
      return true;
    }
  }
  if (text.compare(0, 5, "solid") != 0) {
    why = "not an STL file (neither 84 + 50 n bytes of binary STL nor text starting 'solid')";
    return false;
  }
  std::istringstream in(text);
  std::string word;
  float corners[9];
  int k = 0;
  while (in >> word) {
    if (word != "vertex") continue;
    if (!(in >> corners[3 * k] >> corners[3 * k + 1] >> corners[3 * k + 2])) {
      why = "malformed ascii STL: a vertex needs x y z";
      return false;
    }
    if (++k == 3) {
      add_triangle(out, corners);
      k = 0;
    }
  }
  return true;
}

std::string lower_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  return ext;
}

}  // namespace

bool read_mesh(const std::string& path, PolygonMesh& out, std::string& why) {
  out = PolygonMesh{};
  const std::string ext = lower_extension(path);
  bool ok = false;
  if (ext == ".ply") {
    ok = mesh_from_ply(path, out, why);
  } else if (ext == ".obj" || ext == ".stl") {
    std::string text;
    if (!read_file(path, text, why)) return false;
    ok = ext == ".obj" ? mesh_from_obj(text, out, why) : mesh_from_stl(text, out, why);
  } else {
    why = "unsupported mesh extension '" + ext + "' (expected .ply, .obj or .stl)";
    return false;
  }
  if (ok && out.faces() == 0) {
    why = "no faces";
    ok = false;
  }
  return ok;
}

}  // namespace tpsc::model
