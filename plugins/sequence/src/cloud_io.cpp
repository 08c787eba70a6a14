#include "tpsc/sequence/cloud_io.h"

#include <fcntl.h>
#include <omp.h>
#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/io/lzf.h>
#include <pcl/io/pcd_io.h>
#include <unistd.h>
#include <xmmintrin.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <memory>
#include <sstream>

#include "tpsc/model/mesh_formats.h"

namespace tpsc::seq {
namespace fs = std::filesystem;
static_assert(static_cast<int>(model::PlyType::Float64) == pcl::PCLPointField::FLOAT64 &&
                  static_cast<int>(model::PlyType::Int8) == pcl::PCLPointField::INT8,
              "PLY value types are numbered as PCL's field types");

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Silences PCL's console while a file is read: we report failures ourselves, in one line.
struct QuietPcl {
  pcl::console::VERBOSITY_LEVEL old = pcl::console::getVerbosityLevel();
  QuietPcl() { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); }
  ~QuietPcl() { pcl::console::setVerbosityLevel(old); }
};

int type_size(std::uint8_t t) {
  switch (t) {
    case pcl::PCLPointField::INT8:
    case pcl::PCLPointField::UINT8:
      return 1;
    case pcl::PCLPointField::INT16:
    case pcl::PCLPointField::UINT16:
      return 2;
    case pcl::PCLPointField::INT32:
    case pcl::PCLPointField::UINT32:
    case pcl::PCLPointField::FLOAT32:
      return 4;
    case pcl::PCLPointField::FLOAT64:
      return 8;
    default:
      return 0;
  }
}

double read_number(const std::uint8_t* p, std::uint8_t t) {
  switch (t) {
    case pcl::PCLPointField::INT8:
      return *reinterpret_cast<const std::int8_t*>(p);
    case pcl::PCLPointField::UINT8:
      return *p;
    case pcl::PCLPointField::INT16: {
      std::int16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case pcl::PCLPointField::UINT16: {
      std::uint16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case pcl::PCLPointField::INT32: {
      std::int32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case pcl::PCLPointField::UINT32: {
      std::uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case pcl::PCLPointField::FLOAT32: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case pcl::PCLPointField::FLOAT64: {
      double v;
      std::memcpy(&v, p, 8);
      return v;
    }
    default:
      return std::nan("");
  }
}

// The PCD header, parsed here (PCL's readHeader tokenises the whole binary body after DATA):
// fields with offsets, width/height, point step, the DATA kind (0 ascii, 1 binary,
// 2 binary_compressed) and the byte offset of the body.
bool read_pcd_header(const std::string& path, pcl::PCLPointCloud2& h, int& data_type,
                     unsigned int& data_idx, std::string& why) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) {
    why = "cannot open: " + std::string(std::strerror(errno));
    return false;
  }
  char buf[4096];
  const std::size_t got = std::fread(buf, 1, sizeof buf, f);
  std::fclose(f);
  std::vector<std::string> names, types;
  std::vector<int> sizes, counts;
  long long width = -1, height = -1, points = -1;
  std::size_t pos = 0;
  bool data = false;
  auto bad = [&](const std::string& what) {
    why = "malformed PCD header: " + what;
    return false;
  };
  while (pos < got && !data) {
    const char* nl = static_cast<const char*>(std::memchr(buf + pos, '\n', got - pos));
    if (!nl) return bad("no DATA line in the first 4096 bytes");
    std::string line(buf + pos, static_cast<std::size_t>(nl - (buf + pos)));
    pos = static_cast<std::size_t>(nl - buf) + 1;
    const bool blank = !line.empty() && line.find_first_not_of(" \t\r\v\f") == std::string::npos;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ss(line);
    std::string key;
    // PCL's reader (ascii bodies go through it) dereferences null on a line of only whitespace
    // before FIELDS when the header has no COUNT.
    if (blank && names.empty()) return bad("a line of only whitespace before FIELDS");
    if (!(ss >> key) || key[0] == '#') continue;
    std::vector<std::string> v;
    for (std::string t; ss >> t;) v.push_back(t);
    auto integers = [&](std::vector<int>& out) {
      for (const auto& t : v) {
        char* end = nullptr;
        const long x = std::strtol(t.c_str(), &end, 10);
        if (*end || x <= 0 || x > INT_MAX) return false;
        out.push_back(static_cast<int>(x));
      }
      return true;
    };
    auto one = [&](long long& out) {
      char* end = nullptr;
      if (v.size() != 1) return false;
      out = std::strtoll(v[0].c_str(), &end, 10);
      return !*end && out >= 0 && out <= UINT32_MAX;  // PCL's width and height are 32-bit
    };
    if (key == "VERSION" || key == "VIEWPOINT") continue;
    if (key == "FIELDS" || key == "COLUMNS") {
      names = v;
    } else if (key == "SIZE") {
      if (!integers(sizes)) return bad("bad SIZE");
    } else if (key == "TYPE") {
      types = v;
    } else if (key == "COUNT") {
      if (!integers(counts)) return bad("bad COUNT");
    } else if (key == "WIDTH") {
      if (!one(width)) return bad("bad WIDTH");
    } else if (key == "HEIGHT") {
      if (!one(height)) return bad("bad HEIGHT");
    } else if (key == "POINTS") {
      if (!one(points)) return bad("bad POINTS");
    } else if (key == "DATA") {
      const std::string d = v.empty() ? "" : lower(v[0]);
      if (d == "ascii")
        data_type = 0;
      else if (d == "binary")
        data_type = 1;
      else if (d == "binary_compressed")
        data_type = 2;
      else
        return bad("unknown DATA '" + (v.empty() ? std::string() : v[0]) + "'");
      data = true;
    } else {
      return bad("unknown line '" + key + "'");
    }
  }
  if (!data) return bad("no DATA line");
  if (names.empty()) return bad("no FIELDS");
  if (counts.empty()) counts.assign(names.size(), 1);
  if (sizes.size() != names.size() || types.size() != names.size() || counts.size() != names.size())
    return bad("FIELDS, SIZE, TYPE and COUNT differ in length");
  if (width < 0) width = points;
  if (height < 0) height = 1;
  if (width < 0) return bad("no WIDTH or POINTS");
  if (points >= 0 && static_cast<std::uint64_t>(points) !=
                         static_cast<std::uint64_t>(width) * static_cast<std::uint64_t>(height))
    return bad("POINTS " + std::to_string(points) + " is not WIDTH x HEIGHT");
  h = pcl::PCLPointCloud2{};
  h.width = static_cast<std::uint32_t>(width);
  h.height = static_cast<std::uint32_t>(height);
  std::uint64_t off = 0;
  for (std::size_t i = 0; i < names.size(); ++i) {
    pcl::PCLPointField fl;
    fl.name = names[i];
    fl.offset = static_cast<std::uint32_t>(off);
    fl.count = static_cast<std::uint32_t>(counts[i]);
    const char t = types[i].size() == 1 ? types[i][0] : '?';
    const int z = sizes[i];
    using F = pcl::PCLPointField;
    fl.datatype = t == 'F' && z == 4   ? F::FLOAT32
                  : t == 'F' && z == 8 ? F::FLOAT64
                  : t == 'I' && z == 1 ? F::INT8
                  : t == 'I' && z == 2 ? F::INT16
                  : t == 'I' && z == 4 ? F::INT32
                  : t == 'U' && z == 1 ? F::UINT8
                  : t == 'U' && z == 2 ? F::UINT16
                  : t == 'U' && z == 4 ? F::UINT32
                                       : 0;
    if (fl.datatype == 0) return bad("bad TYPE/SIZE of '" + fl.name + "'");
    off += static_cast<std::uint64_t>(z) * fl.count;
    // A wrapped 32-bit point step would put fields' offsets beyond it: reads past each point.
    if (off > (std::uint64_t{1} << 24)) return bad("a point of over 16 MB (SIZE x COUNT)");
    h.fields.push_back(fl);
  }
  h.point_step = static_cast<std::uint32_t>(off);
  h.row_step = static_cast<std::uint32_t>(off * h.width);
  data_idx = static_cast<unsigned int>(pos);
  return true;
}

// PCL checks little of a PCD body against its header; do it here so that a truncated file is an
// error rather than zeros or a read past the end, and a size claim is refused before a buffer of
// that size is allocated. (An ascii body's values are checked as it is parsed.)
bool check_pcd_body(const std::string& path, const pcl::PCLPointCloud2& header, int data_type,
                    unsigned int data_idx, std::string& why) {
  std::error_code ec;
  const auto file_size = fs::file_size(path, ec);
  if (ec) {
    why = "cannot stat: " + ec.message();
    return false;
  }
  const std::uint64_t points = static_cast<std::uint64_t>(header.width) * header.height;
  std::uint64_t body_bytes = 0;
  if (__builtin_mul_overflow(points, std::uint64_t{header.point_step}, &body_bytes) ||
      body_bytes > (std::uint64_t{1} << 48)) {
    why = "malformed: WIDTH x HEIGHT x point size is too large";
    return false;
  }
  if (data_type == 0) {  // ascii: a point's line holds a character per value at least
    std::uint64_t values = 0;
    for (const auto& f : header.fields) values += f.count;
    const std::uint64_t body = file_size - std::min<std::uint64_t>(data_idx, file_size);
    if (points > body / std::max<std::uint64_t>(values, 1)) {
      why = "truncated: " + std::to_string(body) + " bytes of ascii data cannot hold the " +
            std::to_string(points) + " points the header declares";
      return false;
    }
  } else if (data_type == 1) {  // binary
    const std::uint64_t need = data_idx + body_bytes;
    if (file_size < need) {
      why = "truncated: " + std::to_string(file_size) + " bytes, the header needs " +
            std::to_string(need);
      return false;
    }
  } else if (data_type == 2) {  // binary_compressed: two uint32 sizes, then the LZF block
    if (file_size < data_idx + 8ull) {
      why = "truncated: no compressed data block";
      return false;
    }
    std::ifstream in(path, std::ios::binary);
    in.seekg(data_idx);
    std::uint32_t sizes[2] = {0, 0};
    in.read(reinterpret_cast<char*>(sizes), 8);
    if (!in) {
      why = "truncated: cannot read the compressed block sizes";
      return false;
    }
    if (file_size < data_idx + 8ull + sizes[0]) {
      why = "truncated: " + std::to_string(file_size) + " bytes, the compressed block needs " +
            std::to_string(data_idx + 8ull + sizes[0]);
      return false;
    }
    if (sizes[1] != body_bytes) {
      why = "malformed: compressed block holds " + std::to_string(sizes[1]) +
            " bytes, the header declares " + std::to_string(body_bytes);
      return false;
    }
    // LZF expands at most 264 bytes per 3-byte back reference: a larger claim is not LZF, and
    // would only make the reader allocate it (gigabytes from a file of a few bytes).
    if (body_bytes > 88ull * sizes[0] + 64) {
      why = "malformed: a compressed block of " + std::to_string(sizes[0]) + " bytes cannot hold " +
            std::to_string(body_bytes);
      return false;
    }
  }
  return true;
}

}  // namespace

namespace {

// One field of a decoded cloud: where its first value lies and the bytes between two points'
// values. Interleaved data (binary and ascii PCD, PLY): base = data + offset, stride
// = point step; binary_compressed PCD is field-major after decompression: base = the field's block,
// stride = its size * count.
struct Column {
  std::string name;
  const std::uint8_t* base = nullptr;
  std::size_t stride = 0;
  std::uint8_t type = 0;
  int size = 0;
  std::uint32_t offset = 0;  // in a point (interleaved data; binary PCD rows: Decoded::fetch)
};

struct Decoded {
  std::vector<Column> columns;
  std::uint32_t width = 0, height = 0;
  // Binary PCD: the rows are read on demand, a few at a time, each thread into a small buffer
  // of its own (`fetch(v, rows)` returns rows [v, v + rows); the columns' `offset` locates a
  // field in a point); reading a whole 5 MB frame at once costs more in page faults of its
  // buffer than in copying, and a small buffer stays in the cache for the conversion. Unset:
  // all rows are in memory, at the columns' `base`.
  std::function<const std::uint8_t*(std::uint32_t v, std::uint32_t rows, std::string& why)> fetch;
  int fd = -1;
  Decoded() = default;
  Decoded(const Decoded&) = delete;
  Decoded& operator=(const Decoded&) = delete;
  ~Decoded() {
    if (fd >= 0) ::close(fd);
  }
  pcl::PCLPointCloud2 blob;  // ascii PCD (parsed here) or padded binary_compressed PCD (PCL)
  model::PlyData ply;        // a PLY file's vertices, the columns' bytes
  const Column* find(const char* name) const {
    for (const auto& c : columns)
      if (c.name == name) return &c;
    return nullptr;
  }
};

void columns_of_blob(Decoded& d) {
  d.width = d.blob.width;
  d.height = d.blob.height;
  // No data (a header of 0 points): no base pointer (offsetting the null data() is UB).
  const bool empty = d.blob.data.empty();
  for (const auto& f : d.blob.fields)
    d.columns.push_back({f.name, empty ? nullptr : d.blob.data.data() + f.offset, d.blob.point_step,
                         f.datatype, type_size(f.datatype), f.offset});
}

// PLY vertices are organized when the file says so (obj_info num_cols / num_rows, as PCL writes).
void columns_of_ply(Decoded& d) {
  const model::PlyData& p = d.ply;
  d.width = p.rows > 0 ? p.cols : p.vertices;
  d.height = p.rows > 0 ? p.rows : 1;
  const bool empty = p.vertex_data.empty();
  for (const auto& f : p.properties)
    d.columns.push_back({f.name, empty ? nullptr : p.vertex_data.data() + f.offset, p.stride,
                         static_cast<std::uint8_t>(f.type), model::ply_type_size(f.type),
                         f.offset});
}

// One ascii PCD value into `to`, as the field's type; false if it is not a number of that type.
bool parse_ascii_value(std::string_view token, std::uint8_t type, std::uint8_t* to) {
  const char* b = token.data();
  const char* e = b + token.size();
  auto put = [to](auto v) { std::memcpy(to, &v, sizeof v); };
  if (type == pcl::PCLPointField::FLOAT32 || type == pcl::PCLPointField::FLOAT64) {
    double v = 0;
    const auto r = std::from_chars(b, e, v);
    if (r.ptr != e) return false;
    if (r.ec == std::errc::result_out_of_range)
      v = std::strtod(std::string(token).c_str(), nullptr);
    if (type == pcl::PCLPointField::FLOAT32) {
      const bool fits = !std::isfinite(v) || std::fabs(v) <= std::numeric_limits<float>::max();
      put(static_cast<float>(fits ? v : std::copysign(HUGE_VAL, v)));  // no UB cast
    } else {
      put(v);
    }
    return true;
  }
  std::int64_t v = 0;
  const auto r = std::from_chars(b, e, v);
  if (r.ptr != e || r.ec != std::errc()) return false;
  auto in = [v](auto lo, auto hi) {
    return v >= static_cast<std::int64_t>(lo) && v <= static_cast<std::int64_t>(hi);
  };
  switch (type) {
    case pcl::PCLPointField::INT8:
      if (!in(INT8_MIN, INT8_MAX)) return false;
      put(static_cast<std::int8_t>(v));
      return true;
    case pcl::PCLPointField::UINT8:
      if (!in(0, UINT8_MAX)) return false;
      put(static_cast<std::uint8_t>(v));
      return true;
    case pcl::PCLPointField::INT16:
      if (!in(INT16_MIN, INT16_MAX)) return false;
      put(static_cast<std::int16_t>(v));
      return true;
    case pcl::PCLPointField::UINT16:
      if (!in(0, UINT16_MAX)) return false;
      put(static_cast<std::uint16_t>(v));
      return true;
    case pcl::PCLPointField::INT32:
      if (!in(INT32_MIN, INT32_MAX)) return false;
      put(static_cast<std::int32_t>(v));
      return true;
    case pcl::PCLPointField::UINT32:
      if (!in(0, UINT32_MAX)) return false;
      put(static_cast<std::uint32_t>(v));
      return true;
    default:
      return false;
  }
}

// Reads an ascii PCD body into d.blob: one line per point, the header's values in field order,
// separated by blanks; blank lines are skipped. (Not PCL's reader: it corrupts the heap on some
// malformed bodies, a finding of the cloud fuzz target.)
bool read_pcd_ascii(const std::string& path, const pcl::PCLPointCloud2& header,
                    unsigned int data_idx, Decoded& d, std::string& why) {
  const std::uint64_t points = static_cast<std::uint64_t>(header.width) * header.height;
  std::ifstream in(path, std::ios::binary);
  in.seekg(data_idx);
  if (!in) {
    why = "cannot read the data";
    return false;
  }
  std::size_t values = 0;
  for (const auto& f : header.fields) values += f.count;
  d.blob.fields = header.fields;
  d.blob.width = header.width;
  d.blob.height = header.height;
  d.blob.point_step = header.point_step;
  d.blob.row_step = header.width * header.point_step;
  d.blob.data.assign(points * header.point_step, 0);
  std::string line;
  std::uint64_t n = 0, line_no = 0;
  while (n < points && std::getline(in, line)) {
    ++line_no;
    std::uint8_t* point = d.blob.data.data() + n * header.point_step;
    std::size_t at = 0, got = 0;
    auto next = [&]() -> std::string_view {
      at = line.find_first_not_of(" \t\r", at);
      if (at == std::string::npos) return {};
      const std::size_t end = std::min(line.find_first_of(" \t\r", at), line.size());
      const std::string_view t(line.data() + at, end - at);
      at = end;
      return t;
    };
    std::string_view token = next();
    if (token.empty()) continue;  // a blank line
    for (const auto& f : header.fields) {
      const int size = type_size(f.datatype);
      for (std::uint32_t k = 0; k < f.count; ++k, ++got, token = next()) {
        if (token.empty()) {
          why = "malformed: data line " + std::to_string(line_no) + " has " + std::to_string(got) +
                " values, the header declares " + std::to_string(values);
          return false;
        }
        if (!parse_ascii_value(token, f.datatype, point + f.offset + std::size_t{k} * size)) {
          why = "malformed: data line " + std::to_string(line_no) + ": '" +
                std::string(token.substr(0, 32)) + "' is not a value of field '" + f.name + "'";
          return false;
        }
      }
    }
    if (!token.empty()) {
      why = "malformed: data line " + std::to_string(line_no) + " has more than the " +
            std::to_string(values) + " values the header declares";
      return false;
    }
    ++n;
  }
  if (n < points) {
    why = "truncated: " + std::to_string(n) + " data lines, the header declares " +
          std::to_string(points) + " points";
    return false;
  }
  columns_of_blob(d);
  return true;
}

// Per-thread scratch buffers of the direct PCD reader, kept between frames: a fresh multi-MB
// allocation per frame costs more in page faults than the parse itself.
struct Scratch {
  std::unique_ptr<std::uint8_t[]> data;
  std::size_t capacity = 0;
  std::uint8_t* get(std::size_t n) {
    if (n > capacity) {
      data.reset(new std::uint8_t[n]);
      capacity = n;
    }
    return data.get();
  }
};

// Reads the body of a binary or binary_compressed PCD directly (no per-point conversion through
// PCL's point types). The header was parsed and checked against the file size before. Binary:
// sets up d.fetch, which reads the rows asked for.
bool read_pcd_body(const std::string& path, const pcl::PCLPointCloud2& header, int data_type,
                   unsigned int data_idx, Decoded& d, std::string& why) {
  const std::uint64_t points = static_cast<std::uint64_t>(header.width) * header.height;
  const std::size_t bytes = points * header.point_step;
  d.width = header.width;
  d.height = header.height;
  thread_local Scratch body, packed_buf;
  if (data_type == 1) {
    d.fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (d.fd < 0) {
      why = "cannot open: " + std::string(std::strerror(errno));
      return false;
    }
    const std::size_t step = header.point_step;
    for (const auto& fl : header.fields)
      d.columns.push_back({fl.name, nullptr, step, fl.datatype, type_size(fl.datatype), fl.offset});
    d.fetch = [&d, data_idx, step](std::uint32_t v, std::uint32_t rows,
                                   std::string& error) -> const std::uint8_t* {
      std::size_t left = std::size_t{rows} * d.width * step;
      std::uint8_t* buf = body.get(std::max<std::size_t>(left, 1));  // this thread's
      std::uint8_t* to = buf;
      std::uint64_t at = data_idx + std::uint64_t{v} * d.width * step;
      while (left > 0) {
        const ssize_t got = ::pread(d.fd, to, left, static_cast<off_t>(at));
        if (got <= 0) {
          error = "truncated: short read of the binary data";
          return nullptr;
        }
        to += got;
        left -= static_cast<std::size_t>(got);
        at += static_cast<std::uint64_t>(got);
      }
      return buf;
    };
    return true;
  }
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) {
    why = "cannot open: " + std::string(std::strerror(errno));
    return false;
  }
  struct Closer {
    std::FILE* f;
    ~Closer() { std::fclose(f); }
  } closer{f};
  std::uint8_t* dst = body.get(std::max<std::size_t>(bytes, 1));
  if (std::fseek(f, static_cast<long>(data_idx), SEEK_SET) != 0) {
    why = "cannot seek to the data";
    return false;
  }
  std::uint32_t sizes[2] = {0, 0};
  if (std::fread(sizes, 1, 8, f) != 8) {
    why = "truncated: cannot read the compressed block sizes";
    return false;
  }
  std::uint8_t* packed = packed_buf.get(std::max<std::uint32_t>(sizes[0], 1));
  if (std::fread(packed, 1, sizes[0], f) != sizes[0]) {
    why = "truncated: short read of the compressed block";
    return false;
  }
  if (bytes > 0 &&
      pcl::lzfDecompress(packed, sizes[0], dst, static_cast<unsigned int>(bytes)) != bytes) {
    why = "malformed: the compressed block does not decompress to " + std::to_string(bytes) +
          " bytes";
    return false;
  }
  std::size_t block = 0;
  for (const auto& fl : header.fields) {
    const std::size_t step = static_cast<std::size_t>(type_size(fl.datatype)) * fl.count;
    d.columns.push_back({fl.name, dst + block, step, fl.datatype, type_size(fl.datatype)});
    block += step * points;
  }
  return true;
}

inline const std::uint8_t* at(const Column& c, std::size_t i) { return c.base + i * c.stride; }
inline float read_f32(const Column& c, std::size_t i) {
  float v;
  std::memcpy(&v, at(c, i), 4);
  return v;
}
inline double read_any(const Column& c, std::size_t i) { return read_number(at(c, i), c.type); }
// A `label` value as stored: integers modulo 2^32 (an int32 -1 is 0xffffffff, as a cast of the
// integer gives), floats truncated likewise; NaN is 0 and floats beyond +-2^63 saturate (a plain
// cast of those to an integer is undefined behaviour).
inline std::uint32_t label_value(double x) {
  if (!(x == x)) return 0;
  constexpr double lim = 9.2e18;
  return static_cast<std::uint32_t>(static_cast<std::int64_t>(std::clamp(x, -lim, lim)));
}

// Least squares of u = fx x/z + cx and v = fy y/z + cy (two independent 1-D regressions) over
// the samples added, pixel (u, v) seeing camera-frame point (x, y, z). The samples are kept too:
// their largest residual bounds how far a point's pixel lies from its projection (the margin
// of roi_for_sphere).
struct IntrinsicsFit {
  struct Sample {
    float u, v;
    double a, b;  // x / z, y / z
  };
  double su = 0, sa = 0, saa = 0, sau = 0, sv = 0, sb = 0, sbb = 0, sbv = 0;
  std::vector<Sample> samples;
  void add(double u, double v, float x, float y, float z) {
    const double a = x / z, b = y / z;
    su += u;
    sa += a;
    saa += a * a;
    sau += a * u;
    sv += v;
    sb += b;
    sbb += b * b;
    sbv += b * v;
    samples.push_back({static_cast<float>(u), static_cast<float>(v), a, b});
  }
  void add(const IntrinsicsFit& o) {
    su += o.su;
    sa += o.sa;
    saa += o.saa;
    sau += o.sau;
    sv += o.sv;
    sb += o.sb;
    sbb += o.sbb;
    sbv += o.sbv;
    samples.insert(samples.end(), o.samples.begin(), o.samples.end());
  }
  // The intrinsics, and in `residual` the largest |u - (fx a + cx)| or |v - (fy b + cy)|.
  std::optional<sdk::CameraIntrinsics> solve(std::uint32_t width, std::uint32_t height,
                                             double& residual) const {
    residual = 0;
    if (samples.size() < 10) return std::nullopt;
    const double dm = static_cast<double>(samples.size());
    const double da = saa - sa * sa / dm, db = sbb - sb * sb / dm;
    sdk::CameraIntrinsics K;
    K.width = static_cast<int>(width);
    K.height = static_cast<int>(height);
    K.fx = da > 0 ? (sau - sa * su / dm) / da : 0;
    K.cx = (su - K.fx * sa) / dm;
    K.fy = db > 0 ? (sbv - sb * sv / dm) / db : 0;
    K.cy = (sv - K.fy * sb) / dm;
    if (!(std::isfinite(K.fx) && std::isfinite(K.fy) && K.fx > 0 && K.fy > 0)) return std::nullopt;
    for (const Sample& s : samples)
      residual = std::max(
          {residual, std::fabs(s.u - (K.fx * s.a + K.cx)), std::fabs(s.v - (K.fy * s.b + K.cy))});
    return K;
  }
};

// Decodes a .pcd or .ply file into `d` (its columns, or for binary PCD a row fetcher).
bool decode_file(const std::string& path, const std::string& ext, Decoded& d, std::string& why) {
  if (ext == ".ply") {
    if (!model::read_ply(path, d.ply, why, false)) return false;
    columns_of_ply(d);
    return true;
  }
  if (ext != ".pcd") {
    why = "unsupported extension '" + ext + "' (expected .pcd or .ply)";
    return false;
  }
  pcl::PCLPointCloud2 header;
  int data_type = 0;
  unsigned int data_idx = 0;
  if (!read_pcd_header(path, header, data_type, data_idx, why)) return false;
  bool padding = false;
  for (const auto& f : header.fields) {
    if (type_size(f.datatype) == 0) {
      why = "malformed PCD header: bad TYPE/SIZE of '" + f.name + "'";
      return false;
    }
    padding = padding || f.name == "_";
  }
  if (!check_pcd_body(path, header, data_type, data_idx, why)) return false;
  if (data_type == 0) return read_pcd_ascii(path, header, data_idx, d, why);
  if (data_type == 1 || !padding) return read_pcd_body(path, header, data_type, data_idx, d, why);
  // binary_compressed with padding fields: PCL's reader, quiet (it prints about what it skips)
  QuietPcl quiet;
  pcl::PCDReader reader;
  if (reader.read(path, d.blob) < 0) {
    why = "malformed PCD data";
    return false;
  }
  if (d.blob.data.size() <
      static_cast<std::uint64_t>(d.blob.width) * d.blob.height * d.blob.point_step) {
    why = "truncated: data shorter than the header";
    return false;
  }
  columns_of_blob(d);
  return true;
}

// The columns a cloud is made of, found by name (the first of PCL's and PLY's names present).
struct Fields {
  const Column *x = nullptr, *y = nullptr, *z = nullptr;
  const Column* rgb = nullptr;                            // packed rgb / rgba
  const Column *r = nullptr, *g = nullptr, *b = nullptr;  // separate channels (no packed one)
  const Column *nx = nullptr, *ny = nullptr, *nz = nullptr;
  const Column* label = nullptr;
  bool colors() const { return rgb || r; }
  bool normals() const { return nx; }
  bool xyz_f32() const {
    return x->type == pcl::PCLPointField::FLOAT32 && y->type == pcl::PCLPointField::FLOAT32 &&
           z->type == pcl::PCLPointField::FLOAT32;
  }
};

bool find_fields(const Decoded& d, const LoadOptions& options, const std::string& names, Fields& f,
                 std::string& why) {
  f.x = d.find("x");
  f.y = d.find("y");
  f.z = d.find("z");
  if (!f.x || !f.y || !f.z) {
    why = "wrong fields: need x y z, has " + names;
    return false;
  }
  for (const auto* c : {f.x, f.y, f.z})
    if (c->type != pcl::PCLPointField::FLOAT32 && c->type != pcl::PCLPointField::FLOAT64) {
      why = "wrong fields: '" + c->name + "' is not a float";
      return false;
    }
  f.rgb = d.find("rgba");
  if (!f.rgb) f.rgb = d.find("rgb");
  if (f.rgb && f.rgb->size != 4) {
    why = "wrong fields: '" + f.rgb->name + "' is not 4 bytes";
    return false;
  }
  const Column* r = d.find("r") ? d.find("r") : d.find("red");
  const Column* g = d.find("g") ? d.find("g") : d.find("green");
  const Column* b = d.find("b") ? d.find("b") : d.find("blue");
  if (!f.rgb && r && g && b) {
    f.r = r;
    f.g = g;
    f.b = b;
  }
  if (options.require_color && !f.colors()) {
    why = "wrong fields: no colour (rgb, rgba or r g b), has " + names;
    return false;
  }
  if (options.keep_normals) {
    const Column* nx = d.find("normal_x");
    const Column* ny = d.find("normal_y");
    const Column* nz = d.find("normal_z");
    if (nx && ny && nz) {
      f.nx = nx;
      f.ny = ny;
      f.nz = nz;
    }
  }
  if (options.keep_labels) f.label = d.find("label");
  return true;
}

// The pixels looked at: all, or the ROI's rectangle of an organized cloud.
struct Window {
  std::uint32_t u0 = 0, u1 = 0, v0 = 0, v1 = 0;
  std::size_t cols = 0, rows = 0;  // 0 when the rectangle is empty
  bool whole(const Decoded& d) const {
    return u0 == 0 && v0 == 0 && u1 == d.width - 1 && v1 == d.height - 1;
  }
};

Window window_of(const Decoded& d, const Roi& roi) {
  Window w{0, d.width - 1, 0, d.height - 1};
  if (roi.enabled && d.height > 1) {
    w.u0 = std::min(roi.u0, d.width - 1);
    w.u1 = std::min(roi.u1, d.width - 1);
    w.v0 = std::min(roi.v0, d.height - 1);
    w.v1 = std::min(roi.v1, d.height - 1);
  }
  if (w.u0 <= w.u1 && w.v0 <= w.v1) {
    w.cols = std::size_t{w.u1} - w.u0 + 1;
    w.rows = std::size_t{w.v1} - w.v0 + 1;
  }
  return w;
}

// Where the kept points' values go: per-thread scratch for every pixel of the window, written
// first and copied out at the final size. Sizing the cloud's vectors for all candidates would
// zero-fill megabytes (and fault their pages in) for the ~15 % of a region that the sphere test
// keeps; the scratch is not initialised, so only the pages of the points kept are touched.
struct Slots {
  float* xyz = nullptr;
  std::uint8_t* rgb = nullptr;
  float* normal = nullptr;
  std::uint32_t* pixel = nullptr;
  std::uint32_t* label = nullptr;
};

Slots scratch_slots(const Fields& f, bool pixels, std::size_t m) {
  thread_local Scratch s_xyz, s_rgb, s_normal, s_pixel, s_label;
  auto room = [m](Scratch& b, std::size_t bytes_per_point) {
    return b.get(std::max<std::size_t>(1, bytes_per_point * m));
  };
  Slots s;
  s.xyz = reinterpret_cast<float*>(room(s_xyz, 12));
  if (f.colors()) s.rgb = room(s_rgb, 3);
  if (f.normals()) s.normal = reinterpret_cast<float*>(room(s_normal, 12));
  if (pixels) s.pixel = reinterpret_cast<std::uint32_t*>(room(s_pixel, 4));
  if (f.label) s.label = reinterpret_cast<std::uint32_t*>(room(s_label, 4));
  return s;
}

// What a chunk of rows gave: its points' count (in its part of the slots), its intrinsics
// samples, or the error of its read.
struct Part {
  std::size_t kept = 0;
  IntrinsicsFit fit;
  std::string error;
};

// The fields' columns over one chunk's rows: a binary PCD's rows fetched into a buffer, else
// the decoded data.
struct ChunkColumns {
  Column x, y, z, rgb, r, g, b, nx, ny, nz, label;
  ChunkColumns(const Fields& f, const std::uint8_t* rows) {
    auto column = [rows](const Column* c) {
      Column out;
      if (!c) return out;
      out.base = rows ? rows + c->offset : c->base;
      out.stride = c->stride;
      out.type = c->type;
      out.size = c->size;
      return out;
    };
    x = column(f.x), y = column(f.y), z = column(f.z), rgb = column(f.rgb), r = column(f.r),
    g = column(f.g), b = column(f.b), nx = column(f.nx), ny = column(f.ny), nz = column(f.nz),
    label = column(f.label);
  }
};

std::uint8_t color_channel(const Column& f, std::size_t i) {
  double value = read_any(f, i);
  if (f.type == pcl::PCLPointField::FLOAT32 || f.type == pcl::PCLPointField::FLOAT64)
    value = value <= 1.0 ? value * 255.0 : value;
  if (!std::isfinite(value)) value = 0;
  return static_cast<std::uint8_t>(std::clamp(std::lround(value), 0L, 255L));
}

// Converts rows of the window into slots, in parallel by chunks of rows; each chunk writes its
// own part of the slots (from its first row's place), so nothing depends on the thread count.
class ChunkConverter {
 public:
  ChunkConverter(const Decoded& d, const Fields& f, const Window& w, const Roi& roi, const Slots& s,
                 bool fit)
      : d_(d),
        f_(f),
        w_(w),
        roi_(roi),
        s_(s),
        fit_(fit),
        lattice_(std::max<std::size_t>(1, std::size_t{d.width} * d.height / 5000)),
        r2_(roi.radius * roi.radius),
        spans_(!fit && roi.span.size() == 2 * (std::size_t{roi.v1} - roi.v0 + 1)) {}

  // Rows [vb, ve] of the window.
  void convert(std::size_t vb, std::size_t ve, Part& part) const {
    const std::uint8_t* rows = nullptr;  // rows [vb, ve] of a binary PCD
    if (d_.fetch) {
      rows = d_.fetch(static_cast<std::uint32_t>(vb), static_cast<std::uint32_t>(ve - vb + 1),
                      part.error);
      if (!rows) return;
    }
    const ChunkColumns c(f_, rows);
    Cursor at;
    at.row0 = rows ? vb : 0;
    // The first pixel of the chunk sampled for the fit: every lattice-th of the image.
    const std::size_t idx0 = vb * d_.width;
    at.until_sample = (idx0 + lattice_ - 1) / lattice_ * lattice_ - idx0 + 1;
    const std::size_t first = (vb - w_.v0) * w_.cols;  // this chunk's part of the slots
    at.k = first;
    for (std::size_t v = vb; v <= ve; ++v) {
      std::size_t ua = w_.u0, ub = w_.u1;
      if (spans_ && v >= roi_.v0 && v <= roi_.v1) {
        ua = std::max<std::size_t>(ua, roi_.span[2 * (v - roi_.v0)]);
        ub = std::min<std::size_t>(ub, roi_.span[2 * (v - roi_.v0) + 1]);
        if (ua > ub) continue;
      }
      const std::size_t u = simd(c) ? row_simd(c, at, v, ua, ub) : ua;
      row_scalar(c, at, part, v, u, ub);
    }
    part.kept = at.k - first;
  }

 private:
  struct Cursor {
    std::size_t row0 = 0;          // the first row the chunk's columns hold
    std::size_t until_sample = 0;  // pixels to the next intrinsics sample
    std::size_t k = 0;             // the next slot
  };

  // Point i (stored at pixel (u, v)) is kept: its values go to slot at.k.
  void emit(const ChunkColumns& c, Cursor& at, std::size_t i, std::size_t u, std::size_t v, float x,
            float y, float z) const {
    const std::size_t k = at.k++;
    s_.xyz[3 * k] = x;
    s_.xyz[3 * k + 1] = y;
    s_.xyz[3 * k + 2] = z;
    if (f_.rgb) {
      std::uint32_t word;
      std::memcpy(&word, seq::at(c.rgb, i), 4);
      s_.rgb[3 * k] = static_cast<std::uint8_t>((word >> 16) & 0xff);
      s_.rgb[3 * k + 1] = static_cast<std::uint8_t>((word >> 8) & 0xff);
      s_.rgb[3 * k + 2] = static_cast<std::uint8_t>(word & 0xff);
    } else if (f_.r) {
      s_.rgb[3 * k] = color_channel(c.r, i);
      s_.rgb[3 * k + 1] = color_channel(c.g, i);
      s_.rgb[3 * k + 2] = color_channel(c.b, i);
    }
    if (f_.normals()) {
      float nx = static_cast<float>(read_any(c.nx, i));
      float ny = static_cast<float>(read_any(c.ny, i));
      float nz = static_cast<float>(read_any(c.nz, i));
      const float len = std::sqrt(nx * nx + ny * ny + nz * nz);
      if (std::isfinite(len) && len > 1e-6f) {
        nx /= len;
        ny /= len;
        nz /= len;
      } else {
        nx = ny = nz = std::nanf("");
      }
      s_.normal[3 * k] = nx;
      s_.normal[3 * k + 1] = ny;
      s_.normal[3 * k + 2] = nz;
    }
    if (s_.pixel) s_.pixel[k] = static_cast<std::uint32_t>(v * d_.width + u);
    if (f_.label) s_.label[k] = label_value(read_any(c.label, i));
  }

  // The interleaved float x y z of a binary PCD (x, y, z at 0, 4, 8 bytes of a point of at
  // least 16) under a sphere test with no intrinsics fit: 4 pixels at a time.
  bool simd(const ChunkColumns& c) const {
    return roi_.enabled && !fit_ && f_.xyz_f32() && c.y.base == c.x.base + 4 &&
           c.z.base == c.x.base + 8 && c.x.stride >= 16 && c.y.stride == c.x.stride &&
           c.z.stride == c.x.stride && f_.x->offset + 16 <= c.x.stride;
  }

  // Pixels [ua, ub] of row v, 4 at a time, one 16-byte load each, the sphere test in SSE (the
  // scalar expression: a NaN or inf coordinate fails it as the finite test would). Returns the
  // first pixel it left to the scalar loop.
  std::size_t row_simd(const ChunkColumns& c, Cursor& at, std::size_t v, std::size_t ua,
                       std::size_t ub) const {
    const __m128 vcx = _mm_set1_ps(roi_.center[0]), vcy = _mm_set1_ps(roi_.center[1]),
                 vcz = _mm_set1_ps(roi_.center[2]), vr2 = _mm_set1_ps(r2_);
    const std::size_t s = c.x.stride;
    std::size_t u = ua;
    for (; u + 3 <= ub; u += 4) {
      const std::size_t i = (v - at.row0) * d_.width + u;
      const std::uint8_t* p = seq::at(c.x, i);
      __m128 X = _mm_loadu_ps(reinterpret_cast<const float*>(p));
      __m128 Y = _mm_loadu_ps(reinterpret_cast<const float*>(p + s));
      __m128 Z = _mm_loadu_ps(reinterpret_cast<const float*>(p + 2 * s));
      __m128 W = _mm_loadu_ps(reinterpret_cast<const float*>(p + 3 * s));
      _MM_TRANSPOSE4_PS(X, Y, Z, W);
      const __m128 dx = _mm_sub_ps(X, vcx), dy = _mm_sub_ps(Y, vcy), dz = _mm_sub_ps(Z, vcz);
      const __m128 d2 =
          _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
      unsigned mask = static_cast<unsigned>(_mm_movemask_ps(_mm_cmple_ps(d2, vr2)));
      if (mask == 0) continue;
      alignas(16) float lx[4], ly[4], lz[4];
      _mm_store_ps(lx, X);
      _mm_store_ps(ly, Y);
      _mm_store_ps(lz, Z);
      for (; mask; mask &= mask - 1) {
        const int l = __builtin_ctz(mask);
        emit(c, at, i + static_cast<std::size_t>(l), u + static_cast<std::size_t>(l), v, lx[l],
             ly[l], lz[l]);
      }
    }
    return u;
  }

  // Pixels [u, ub] of row v one by one: the finite test, an intrinsics sample every lattice-th
  // pixel (when fitting), the sphere test.
  void row_scalar(const ChunkColumns& c, Cursor& at, Part& part, std::size_t v, std::size_t u,
                  std::size_t ub) const {
    const bool f32 = f_.xyz_f32();
    for (; u <= ub; ++u) {
      const bool sample = fit_ && --at.until_sample == 0;
      if (sample) at.until_sample = lattice_;
      const std::size_t i = (v - at.row0) * d_.width + u;  // where the point is stored
      float x, y, z;
      if (f32) {
        x = read_f32(c.x, i);
        y = read_f32(c.y, i);
        z = read_f32(c.z, i);
        if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) continue;
      } else {
        const double dx = read_any(c.x, i), dy = read_any(c.y, i), dz = read_any(c.z, i);
        // Finite and within the float range (a finite double beyond it is no finite float).
        constexpr double fmax = std::numeric_limits<float>::max();
        if (!(std::fabs(dx) <= fmax && std::fabs(dy) <= fmax && std::fabs(dz) <= fmax)) continue;
        x = static_cast<float>(dx);
        y = static_cast<float>(dy);
        z = static_cast<float>(dz);
      }
      if (sample && z > 0) part.fit.add(static_cast<double>(u), static_cast<double>(v), x, y, z);
      if (roi_.enabled) {
        const float dx = x - roi_.center[0], dy = y - roi_.center[1], dz = z - roi_.center[2];
        if (dx * dx + dy * dy + dz * dz > r2_) continue;
      }
      emit(c, at, i, u, v, x, y, z);
    }
  }

  const Decoded& d_;
  const Fields& f_;
  const Window& w_;
  const Roi& roi_;
  const Slots& s_;
  const bool fit_;
  const std::size_t lattice_;
  const float r2_;
  const bool spans_;
};

// The chunks' slots joined in row order (reserve + append: no zero fill of what is then
// overwritten).
template <class T>
void join(std::vector<T>& to, const T* from, std::size_t per_point, const std::vector<Part>& parts,
          std::size_t slots_per_chunk, std::size_t kept) {
  to.clear();
  to.reserve(per_point * kept);
  for (std::size_t c = 0; c < parts.size(); ++c) {
    const T* part = from + per_point * (c * slots_per_chunk);
    to.insert(to.end(), part, part + per_point * parts[c].kept);
  }
}

}  // namespace

bool load_cloud(const std::string& path, LoadedCloud& out, std::string& error,
                const LoadOptions& options) {
  out = LoadedCloud{};
  auto fail = [&](const std::string& why) {
    error = path + ": " + why;
    return false;
  };
  std::error_code ec;
  if (!fs::exists(path, ec)) return fail("no such file");
  if (fs::is_directory(path, ec)) return fail("is a directory, not a cloud file");
  if (fs::file_size(path, ec) == 0) return fail("empty file");

  Decoded d;
  std::string why;
  try {
    if (!decode_file(path, lower(fs::path(path).extension().string()), d, why)) return fail(why);
  } catch (const std::exception& e) {
    return fail(std::string("read failed: ") + e.what());
  }
  const std::uint64_t n = static_cast<std::uint64_t>(d.width) * d.height;
  if (n == 0) return fail("no points");
  std::string names;
  for (const auto& c : d.columns) {
    out.fields.push_back(c.name);
    names += (names.empty() ? "" : " ") + c.name;
  }
  Fields f;
  if (!find_fields(d, options, names.empty() ? "none" : names, f, why)) return fail(why);
  out.width = d.width;
  out.height = d.height;
  out.total_points = n;

  const Window w = window_of(d, options.roi);
  const bool organized = d.height > 1;
  const Slots slots = scratch_slots(f, organized && options.keep_pixels, w.cols * w.rows);
  // Intrinsics are fitted when the whole organized image is looked at.
  const bool fit = organized && w.whole(d);
  // Rows in chunks of ~256 kB (read on demand into their thread's buffer for a binary PCD);
  // their intrinsics sums are added in chunk order.
  const std::size_t chunk =
      d.fetch ? std::max<std::size_t>(
                    1, (std::size_t{256} << 10) / (std::size_t{d.width} * d.columns[0].stride))
              : std::max<std::size_t>(1, w.rows);
  const std::size_t chunks = (w.rows + chunk - 1) / chunk;
  std::vector<Part> parts(chunks);
  const ChunkConverter converter(d, f, w, options.roi, slots, fit);
  const int threads = options.threads > 0 ? options.threads : omp_get_max_threads();
#pragma omp parallel for schedule(static) num_threads(threads) if (chunks > 1 && threads > 1)
  for (std::ptrdiff_t c = 0; c < static_cast<std::ptrdiff_t>(chunks); ++c) {
    const std::size_t vb = w.v0 + static_cast<std::size_t>(c) * chunk;
    converter.convert(vb, std::min<std::size_t>(w.v1, vb + chunk - 1),
                      parts[static_cast<std::size_t>(c)]);
  }
  std::size_t kept = 0;
  IntrinsicsFit fit_sums;
  for (const Part& p : parts) {
    if (!p.error.empty()) return fail(p.error);
    kept += p.kept;
    fit_sums.add(p.fit);
  }
  if (kept == 0)
    return fail("no finite point (all " + std::to_string(n) + " points are NaN or inf)");
  sdk::PointCloud& pc = out.cloud;
  pc.frame_id = "camera";
  const std::size_t per_chunk = chunk * w.cols;
  join(pc.xyz, slots.xyz, 3, parts, per_chunk, kept);
  if (slots.rgb) join(pc.rgb, slots.rgb, 3, parts, per_chunk, kept);
  if (slots.normal) join(pc.normal, slots.normal, 3, parts, per_chunk, kept);
  if (slots.pixel) join(out.pixel, slots.pixel, 1, parts, per_chunk, kept);
  if (slots.label) join(out.label, slots.label, 1, parts, per_chunk, kept);
  pc.viewpoints = {{0.0f, 0.0f, 0.0f}};
  out.intrinsics = fit_sums.solve(d.width, d.height, out.intrinsics_residual);
  return true;
}

bool save_pcd(const std::string& path, const sdk::PointCloud& cloud, std::string& error,
              std::uint32_t width, std::uint32_t height) {
  const std::size_t n = cloud.size();
  if (width == 0 || static_cast<std::size_t>(width) * height != n) {
    width = static_cast<std::uint32_t>(n);
    height = 1;
  }
  const bool normals = cloud.has_normals();
  const bool colors = cloud.has_colors();
  std::ofstream f(path, std::ios::binary);
  if (!f) {
    error = path + ": cannot write";
    return false;
  }
  f << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z rgb"
    << (normals ? " normal_x normal_y normal_z" : "") << "\nSIZE 4 4 4 4"
    << (normals ? " 4 4 4" : "") << "\nTYPE F F F U" << (normals ? " F F F" : "")
    << "\nCOUNT 1 1 1 1" << (normals ? " 1 1 1" : "") << "\nWIDTH " << width << "\nHEIGHT "
    << height << "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n << "\nDATA binary\n";
  std::vector<char> buf;
  const std::size_t step = normals ? 28 : 16;
  buf.resize(n * step);
  for (std::size_t i = 0; i < n; ++i) {
    char* p = buf.data() + i * step;
    std::memcpy(p, &cloud.xyz[3 * i], 12);
    std::uint32_t rgb = 0xffffffu;
    if (colors)
      rgb = (static_cast<std::uint32_t>(cloud.rgb[3 * i]) << 16) |
            (static_cast<std::uint32_t>(cloud.rgb[3 * i + 1]) << 8) | cloud.rgb[3 * i + 2];
    std::memcpy(p + 12, &rgb, 4);
    if (normals) std::memcpy(p + 16, &cloud.normal[3 * i], 12);
  }
  f.write(buf.data(), static_cast<std::streamsize>(buf.size()));
  if (!f) {
    error = path + ": write failed";
    return false;
  }
  return true;
}

std::size_t keep_in_sphere(sdk::PointCloud& cloud, const float center[3], float radius) {
  const std::size_t n = cloud.size();
  const bool normals = cloud.has_normals(), colors = cloud.has_colors();
  const bool sensors = cloud.sensor.size() == n;
  const float r2 = radius * radius;
  std::size_t m = 0;
  for (std::size_t j = 0; j < n; ++j) {
    const float* p = &cloud.xyz[3 * j];
    const float dx = p[0] - center[0], dy = p[1] - center[1], dz = p[2] - center[2];
    if (dx * dx + dy * dy + dz * dz > r2) continue;  // as load_cloud's ROI test
    for (int a = 0; a < 3; ++a) {
      cloud.xyz[3 * m + a] = p[a];
      if (normals) cloud.normal[3 * m + a] = cloud.normal[3 * j + a];
      if (colors) cloud.rgb[3 * m + a] = cloud.rgb[3 * j + a];
    }
    if (sensors) cloud.sensor[m] = cloud.sensor[j];
    ++m;
  }
  cloud.xyz.resize(3 * m);
  if (normals) cloud.normal.resize(3 * m);
  if (colors) cloud.rgb.resize(3 * m);
  if (sensors) cloud.sensor.resize(m);
  return m;
}

Roi roi_for_sphere(const float center[3], float radius, const sdk::CameraIntrinsics& K,
                   double margin) {
  Roi r;
  r.enabled = true;
  for (int k = 0; k < 3; ++k) r.center[k] = center[k];
  r.radius = radius;
  const double X = center[0], Y = center[1], Z = center[2], R = radius;
  if (Z - R < 0.05 || K.width <= 0 || K.height <= 0 || !(K.fx > 0) || !(K.fy > 0))
    return r;  // whole image, sphere test only
  margin = std::max(0.0, margin);
  const double pad = margin + 1.0;
  // Normalised image coordinates a = x / z, b = y / z. The silhouette's extreme a are the rays
  // tangent to the sphere's disc in the xz plane (angles th -+ al); its leftmost / rightmost
  // points lie on the rows b_left / b_right (the tangent points' y / z). Likewise for b.
  const double thx = std::atan2(X, Z), alx = std::asin(R / std::hypot(X, Z));
  const double thy = std::atan2(Y, Z), aly = std::asin(R / std::hypot(Y, Z));
  const double a_min = std::tan(thx - alx), a_max = std::tan(thx + alx);
  const double b_min = std::tan(thy - aly), b_max = std::tan(thy + aly);
  const double b_left = Y / (Z + R * std::sin(thx - alx));
  const double b_right = Y / (Z - R * std::sin(thx + alx));
  auto clamp_range = [&](double l, double h, int size, std::uint32_t& lo, std::uint32_t& hi) {
    l = std::floor(l);
    h = std::ceil(h);
    if (h < 0 || l > size - 1 || l > h) {  // outside the image: an empty range
      lo = 1;
      hi = 0;
      return;
    }
    lo = static_cast<std::uint32_t>(std::max(0.0, l));
    hi = static_cast<std::uint32_t>(std::min<double>(size - 1, h));
  };
  clamp_range(K.cx + K.fx * a_min - pad, K.cx + K.fx * a_max + pad, K.width, r.u0, r.u1);
  clamp_range(K.cy + K.fy * b_min - pad, K.cy + K.fy * b_max + pad, K.height, r.v0, r.v1);
  if (r.u0 > r.u1 || r.v0 > r.v1) {
    r.u0 = r.v0 = 1;
    r.u1 = r.v1 = 0;
    return r;
  }
  // Row b of the silhouette: the rays (a, b, 1) within R of the centre,
  // A a^2 - 2 X k a + (Q (b^2 + 1) - k^2) <= 0 with Q = |c|^2 - R^2, k = Y b + Z, A = Q - X^2
  // (> 0: the sphere lies in z > R).
  const double Q = X * X + Y * Y + Z * Z - R * R, A = Q - X * X;
  auto row_lo_hi = [&](double b, double& lo, double& hi) {
    const double k = Y * b + Z;
    const double q = X * X * k * k - A * (Q * (b * b + 1.0) - k * k);
    const double s = std::sqrt(std::max(0.0, q));
    lo = (X * k - s) / A;
    hi = (X * k + s) / A;
  };
  const std::size_t rows = std::size_t{r.v1} - r.v0 + 1;
  r.span.resize(2 * rows);
  for (std::size_t j = 0; j < rows; ++j) {
    // The rows of the silhouette a pixel of row v may see: [v - pad, v + pad], within the
    // silhouette's own rows. Over such an interval the leftmost a (a convex function of b) is at
    // an end or at b_left; the rightmost likewise.
    const double v = static_cast<double>(r.v0 + j);
    const double b1 = std::max(b_min, (v - pad - K.cy) / K.fy);
    const double b2 = std::min(b_max, (v + pad - K.cy) / K.fy);
    std::uint32_t& lo = r.span[2 * j];
    std::uint32_t& hi = r.span[2 * j + 1];
    if (b1 > b2) {
      lo = 1;
      hi = 0;
      continue;
    }
    double l1, h1, l2, h2;
    row_lo_hi(b1, l1, h1);
    row_lo_hi(b2, l2, h2);
    double l = std::min(l1, l2), h = std::max(h1, h2);
    if (b_left >= b1 && b_left <= b2) l = a_min;
    if (b_right >= b1 && b_right <= b2) h = a_max;
    clamp_range(K.cx + K.fx * l - pad, K.cx + K.fx * h + pad, K.width, lo, hi);
    if (lo <= hi) {  // within the rectangle (its bounds are these, up to rounding)
      lo = std::max(lo, r.u0);
      hi = std::min(hi, r.u1);
    }
  }
  return r;
}

}  // namespace tpsc::seq
