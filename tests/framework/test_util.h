// Helpers of the framework tests: the real plugins, temp files, and running the real binary.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <boost/filesystem.hpp>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tpsc/framework/host.h"

namespace tpsc::test {

// The basic plugin (build tree) and the test nodes, loaded once for the whole test binary.
inline const fw::PluginRegistry& registry() {
  static fw::PluginRegistry* reg = [] {
    auto* r = new fw::PluginRegistry();
    r->load_directories({TPSC_TEST_PLUGIN_DIR, TPSC_BUILD_PLUGIN_DIR});
    return r;
  }();
  return *reg;
}

inline std::string tmp_dir(const std::string& name) {
  const auto p = boost::filesystem::path(TPSC_TEST_TMP) / name;
  boost::filesystem::remove_all(p);
  boost::filesystem::create_directories(p);
  return p.string();
}

// In a folder of this process: ctest runs tests in parallel processes, which would otherwise
// overwrite each other's files of the same name.
inline std::string write_file(const std::string& name, const std::string& text) {
  const auto dir = boost::filesystem::path(TPSC_TEST_TMP) / ("files_" + std::to_string(getpid()));
  boost::filesystem::create_directories(dir);
  const std::string path = (dir / name).string();
  std::ofstream(path) << text;
  return path;
}

inline std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string l;
  while (std::getline(ss, l)) out.push_back(l);
  return out;
}

struct Cmd {
  int rc = -1;
  std::string out, err;
};

// Runs the real `tpsc` with the given arguments (already shell-quoted where needed), under
// `env ENV` when `env` is not empty (e.g. "-u OMP_WAIT_POLICY OMP_DISPLAY_ENV=verbose").
inline Cmd tpsc(const std::string& args, const std::string& env = "") {
  static int counter = 0;
  const std::string base = (boost::filesystem::path(TPSC_TEST_TMP) / "cmd").string();
  boost::filesystem::create_directories(base);
  const std::string stem =
      base + "/" + std::to_string(::getpid()) + "_" + std::to_string(counter++);
  const std::string cmd = (env.empty() ? "" : "env " + env + " ") + "'" + TPSC_EXE + "' " + args +
                          " >'" + stem + ".out' 2>'" + stem + ".err' </dev/null";
  const int status = std::system(cmd.c_str());
  Cmd c;
  c.rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  c.out = read_file(stem + ".out");
  c.err = read_file(stem + ".err");
  return c;
}

// The one "tpsc: error:" line of stderr (asserting there is exactly one, and that every other
// line is a warning).
inline std::string single_error_line(const std::string& err) {
  std::string found;
  int n = 0;
  for (const auto& l : lines(err)) {
    if (l.rfind("tpsc: error: ", 0) == 0) {
      ++n;
      found = l;
    } else {
      EXPECT_EQ(l.rfind("tpsc: warning: ", 0), 0u) << "unexpected stderr line: " << l;
    }
  }
  EXPECT_EQ(n, 1) << "stderr:\n" << err;
  return found;
}

inline std::string quote(const std::string& s) { return "'" + s + "'"; }

}  // namespace tpsc::test
