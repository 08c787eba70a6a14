// Helpers of the real-data tests: where the shared data lies, temporary folders, small files.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "tpsc/sdk/types.h"

#ifndef TPSC_REALDATA_DIR
#define TPSC_REALDATA_DIR "tests/data/real"
#endif

namespace realdata {
namespace fs = std::filesystem;

inline std::string dir() { return TPSC_REALDATA_DIR; }

// A pose as a transform.
inline Eigen::Isometry3d iso(const tpsc::sdk::Pose& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(p.q[3], p.q[0], p.q[1], p.q[2]).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.t[0], p.t[1], p.t[2]);
  return T;
}

struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& tag) {
    path = fs::temp_directory_path() / ("tpsc_realdata_" + tag + "_" + std::to_string(::getpid()));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// An ASCII PCD with the given fields (all F, 4 bytes; a field named rgb is written as U).
inline void write_ascii_pcd(const fs::path& p, const std::string& fields,
                            const std::vector<std::vector<float>>& rows) {
  std::vector<std::string> names;
  {
    std::string s = fields, tok;
    std::size_t pos = 0;
    while ((pos = s.find(' ')) != std::string::npos) {
      names.push_back(s.substr(0, pos));
      s.erase(0, pos + 1);
    }
    names.push_back(s);
  }
  std::ofstream f(p);
  f << "# .PCD v0.7\nVERSION 0.7\nFIELDS " << fields << "\nSIZE";
  for (std::size_t i = 0; i < names.size(); ++i) f << " 4";
  f << "\nTYPE";
  for (const auto& n : names) f << (n == "rgb" || n == "rgba" ? " U" : " F");
  f << "\nCOUNT";
  for (std::size_t i = 0; i < names.size(); ++i) f << " 1";
  f << "\nWIDTH " << rows.size() << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << rows.size()
    << "\nDATA ascii\n";
  for (const auto& r : rows) {
    for (std::size_t i = 0; i < r.size(); ++i) {
      if (i) f << ' ';
      if (std::isnan(r[i]))
        f << "nan";
      else
        f << r[i];
    }
    f << '\n';
  }
}

inline void copy_prefix(const fs::path& src, const fs::path& dst, std::uintmax_t bytes) {
  std::ifstream in(src, std::ios::binary);
  std::vector<char> buf(bytes);
  in.read(buf.data(), static_cast<std::streamsize>(bytes));
  std::ofstream out(dst, std::ios::binary);
  out.write(buf.data(), in.gcount());
}

}  // namespace realdata
