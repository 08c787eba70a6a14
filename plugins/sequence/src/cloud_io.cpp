#include "tpsc/sequence/cloud_io.h"

#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace tpsc::seq {
namespace fs = std::filesystem;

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

const pcl::PCLPointField* find_field(const pcl::PCLPointCloud2& c, const char* name) {
  for (const auto& f : c.fields)
    if (f.name == name) return &f;
  return nullptr;
}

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

std::string field_list(const pcl::PCLPointCloud2& c) {
  std::string s;
  for (const auto& f : c.fields) s += (s.empty() ? "" : " ") + f.name;
  return s.empty() ? "none" : s;
}

// PCL checks little of a PCD body against its header; do it here so that a truncated file is an
// error rather than zeros or a read past the end.
bool check_pcd_body(const std::string& path, const pcl::PCLPointCloud2& header, int data_type,
                    unsigned int data_idx, std::string& why) {
  std::error_code ec;
  const auto file_size = fs::file_size(path, ec);
  if (ec) {
    why = "cannot stat: " + ec.message();
    return false;
  }
  const std::uint64_t points = static_cast<std::uint64_t>(header.width) * header.height;
  if (data_type == 1) {  // binary
    const std::uint64_t need = data_idx + points * header.point_step;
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
    if (sizes[1] != points * header.point_step) {
      why = "malformed: compressed block holds " + std::to_string(sizes[1]) +
            " bytes, the header declares " + std::to_string(points * header.point_step);
      return false;
    }
  } else {  // ascii: count the data lines
    std::ifstream in(path);
    in.seekg(data_idx);
    std::string line;
    std::uint64_t n = 0;
    while (std::getline(in, line)) {
      if (line.find_first_not_of(" \t\r") != std::string::npos) ++n;
    }
    if (n < points) {
      why = "truncated: " + std::to_string(n) + " data lines, the header declares " +
            std::to_string(points) + " points";
      return false;
    }
  }
  return true;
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
  const std::string ext = lower(fs::path(path).extension().string());

  pcl::PCLPointCloud2 c;
  QuietPcl quiet;
  try {
    if (ext == ".pcd") {
      pcl::PCDReader reader;
      pcl::PCLPointCloud2 header;
      Eigen::Vector4f origin;
      Eigen::Quaternionf orientation;
      int version = 0, data_type = 0;
      unsigned int data_idx = 0;
      if (reader.readHeader(path, header, origin, orientation, version, data_type, data_idx) < 0)
        return fail("malformed PCD header");
      if (header.fields.empty()) return fail("malformed PCD header: no FIELDS");
      for (const auto& f : header.fields)
        if (type_size(f.datatype) == 0)
          return fail("malformed PCD header: bad TYPE/SIZE of '" + f.name + "'");
      std::string why;
      if (!check_pcd_body(path, header, data_type, data_idx, why)) return fail(why);
      if (reader.read(path, c) < 0) return fail("malformed PCD data");
    } else if (ext == ".ply") {
      pcl::PLYReader reader;
      if (reader.read(path, c) < 0) return fail("malformed or truncated PLY");
    } else {
      return fail("unsupported extension '" + ext + "' (expected .pcd or .ply)");
    }
  } catch (const std::exception& e) {
    return fail(std::string("read failed: ") + e.what());
  }

  const std::uint64_t n = static_cast<std::uint64_t>(c.width) * c.height;
  if (n == 0) return fail("no points");
  if (c.data.size() < n * c.point_step) return fail("truncated: data shorter than the header");
  for (const auto& f : c.fields) out.fields.push_back(f.name);
  out.width = c.width;
  out.height = c.height;
  out.total_points = n;

  const pcl::PCLPointField* fx = find_field(c, "x");
  const pcl::PCLPointField* fy = find_field(c, "y");
  const pcl::PCLPointField* fz = find_field(c, "z");
  if (!fx || !fy || !fz) return fail("wrong fields: need x y z, has " + field_list(c));
  for (const auto* f : {fx, fy, fz})
    if (f->datatype != pcl::PCLPointField::FLOAT32 && f->datatype != pcl::PCLPointField::FLOAT64)
      return fail("wrong fields: '" + f->name + "' is not a float");
  const pcl::PCLPointField* frgb = find_field(c, "rgba");
  if (!frgb) frgb = find_field(c, "rgb");
  if (frgb && type_size(frgb->datatype) != 4)
    return fail("wrong fields: '" + frgb->name + "' is not 4 bytes");
  const pcl::PCLPointField* fr = find_field(c, "r");
  const pcl::PCLPointField* fg = find_field(c, "g");
  const pcl::PCLPointField* fb = find_field(c, "b");
  if (!fr) fr = find_field(c, "red");
  if (!fg) fg = find_field(c, "green");
  if (!fb) fb = find_field(c, "blue");
  const bool separate_rgb = !frgb && fr && fg && fb;
  const bool colors = frgb || separate_rgb;
  if (options.require_color && !colors)
    return fail("wrong fields: no colour (rgb, rgba or r g b), has " + field_list(c));
  const pcl::PCLPointField* fnx = options.keep_normals ? find_field(c, "normal_x") : nullptr;
  const pcl::PCLPointField* fny = options.keep_normals ? find_field(c, "normal_y") : nullptr;
  const pcl::PCLPointField* fnz = options.keep_normals ? find_field(c, "normal_z") : nullptr;
  const bool normals = fnx && fny && fnz;
  const pcl::PCLPointField* flabel = options.keep_labels ? find_field(c, "label") : nullptr;
  for (const auto* f : {fx, fy, fz, frgb, fr, fg, fb, fnx, fny, fnz, flabel}) {
    if (f && f->offset + type_size(f->datatype) > c.point_step)
      return fail("malformed: field '" + f->name + "' lies outside the point");
  }

  sdk::PointCloud& pc = out.cloud;
  pc.frame_id = "camera";
  pc.reserve(n, normals, colors);
  const bool organized = c.height > 1;
  if (organized) out.pixel.reserve(n);
  if (flabel) out.label.reserve(n);
  for (std::uint64_t i = 0; i < n; ++i) {
    const std::uint8_t* p = c.data.data() + i * c.point_step;
    const double x = read_number(p + fx->offset, fx->datatype);
    const double y = read_number(p + fy->offset, fy->datatype);
    const double z = read_number(p + fz->offset, fz->datatype);
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) continue;
    pc.xyz.push_back(static_cast<float>(x));
    pc.xyz.push_back(static_cast<float>(y));
    pc.xyz.push_back(static_cast<float>(z));
    if (colors) {
      std::uint8_t r, g, b;
      if (frgb) {
        std::uint32_t v;
        std::memcpy(&v, p + frgb->offset, 4);
        r = static_cast<std::uint8_t>((v >> 16) & 0xff);
        g = static_cast<std::uint8_t>((v >> 8) & 0xff);
        b = static_cast<std::uint8_t>(v & 0xff);
      } else {
        auto chan = [&](const pcl::PCLPointField* f) {
          double v = read_number(p + f->offset, f->datatype);
          if (f->datatype == pcl::PCLPointField::FLOAT32 ||
              f->datatype == pcl::PCLPointField::FLOAT64)
            v = v <= 1.0 ? v * 255.0 : v;
          return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
        };
        r = chan(fr);
        g = chan(fg);
        b = chan(fb);
      }
      pc.rgb.push_back(r);
      pc.rgb.push_back(g);
      pc.rgb.push_back(b);
    }
    if (normals) {
      float nx = static_cast<float>(read_number(p + fnx->offset, fnx->datatype));
      float ny = static_cast<float>(read_number(p + fny->offset, fny->datatype));
      float nz = static_cast<float>(read_number(p + fnz->offset, fnz->datatype));
      const float len = std::sqrt(nx * nx + ny * ny + nz * nz);
      if (std::isfinite(len) && len > 1e-6f) {
        nx /= len;
        ny /= len;
        nz /= len;
      } else {
        nx = ny = nz = std::nanf("");
      }
      pc.normal.push_back(nx);
      pc.normal.push_back(ny);
      pc.normal.push_back(nz);
    }
    if (organized) out.pixel.push_back(static_cast<std::uint32_t>(i));
    if (flabel)
      out.label.push_back(
          static_cast<std::uint32_t>(read_number(p + flabel->offset, flabel->datatype)));
  }
  if (pc.empty())
    return fail("no finite point (all " + std::to_string(n) + " points are NaN or inf)");
  pc.viewpoints = {{0.0f, 0.0f, 0.0f}};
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

bool estimate_intrinsics(const LoadedCloud& loaded, sdk::CameraIntrinsics& out) {
  if (!loaded.organized() || loaded.pixel.size() < 10) return false;
  // Two independent 1-D regressions: u ~ fx * (x/z) + cx, v ~ fy * (y/z) + cy.
  double su = 0, sa = 0, saa = 0, sau = 0, sv = 0, sb = 0, sbb = 0, sbv = 0;
  std::size_t m = 0;
  const std::size_t n = loaded.pixel.size();
  const std::size_t stride = std::max<std::size_t>(1, n / 5000);
  for (std::size_t i = 0; i < n; i += stride) {
    const float* p = &loaded.cloud.xyz[3 * i];
    if (p[2] <= 0) continue;
    const double u = loaded.pixel[i] % loaded.width, v = loaded.pixel[i] / loaded.width;
    const double a = p[0] / p[2], b = p[1] / p[2];
    su += u;
    sa += a;
    saa += a * a;
    sau += a * u;
    sv += v;
    sb += b;
    sbb += b * b;
    sbv += b * v;
    ++m;
  }
  if (m < 10) return false;
  const double dm = static_cast<double>(m);
  const double da = saa - sa * sa / dm, db = sbb - sb * sb / dm;
  if (da <= 0 || db <= 0) return false;
  out.width = static_cast<int>(loaded.width);
  out.height = static_cast<int>(loaded.height);
  out.fx = (sau - sa * su / dm) / da;
  out.cx = (su - out.fx * sa) / dm;
  out.fy = (sbv - sb * sv / dm) / db;
  out.cy = (sv - out.fy * sb) / dm;
  return std::isfinite(out.fx) && std::isfinite(out.fy) && out.fx > 0 && out.fy > 0;
}

}  // namespace tpsc::seq
