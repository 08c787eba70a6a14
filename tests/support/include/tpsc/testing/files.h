// Files of the tests: a fresh folder of this process, a whole file read back, data lines counted.
#pragma once

#include <unistd.h>

#include <boost/filesystem.hpp>
#include <fstream>
#include <sstream>
#include <string>

namespace tpsc::test {

// An empty folder `name` below `base`, one per process: ctest runs the tests of one file in
// parallel processes, which would otherwise empty and fill each other's folders.
inline std::string fresh_dir(const std::string& base, const std::string& name) {
  const auto p = boost::filesystem::path(base) / (name + "_" + std::to_string(getpid()));
  boost::filesystem::remove_all(p);
  boost::filesystem::create_directories(p);
  return p.string();
}

inline std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Lines that are neither empty nor a '#' comment (a TUM trajectory's poses).
inline int count_data_lines(const std::string& path) {
  std::ifstream in(path);
  std::string l;
  int n = 0;
  while (std::getline(in, l))
    if (!l.empty() && l[0] != '#') ++n;
  return n;
}

}  // namespace tpsc::test
