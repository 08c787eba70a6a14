// Helpers of the fault tests: the real only3d chain (synthetic scene, preprocessing, particle
// filter, evaluation) with fault nodes spliced in, run by the real `tpsc`.
#pragma once

#include <nlohmann/json.hpp>
#include <regex>
#include <string>

#include "test_util.h"

namespace tpsc::test {

// pipelines/only3d.yaml, `frames` long, plots off, with `replacements` applied in order
// ({from, to} of the YAML text). Written to <tmp>/<name>.yaml.
inline std::string only3d_with(const std::string& name, int frames,
                               const std::vector<std::pair<std::string, std::string>>& edits) {
  std::string y = read_file(std::string(TPSC_SOURCE_DIR) + "/pipelines/only3d.yaml");
  y = std::regex_replace(y, std::regex("\nframes: [0-9]+"), "\nframes: " + std::to_string(frames));
  y = std::regex_replace(y, std::regex("type: tpsc.sink.evaluation"),
                         "type: tpsc.sink.evaluation\n    params: {plots: false}");
  for (const auto& [from, to] : edits) {
    const auto at = y.find(from);
    EXPECT_NE(at, std::string::npos) << "not in only3d.yaml: " << from;
    if (at != std::string::npos) y.replace(at, from.size(), to);
  }
  return write_file(name + ".yaml", y);
}

inline Cmd tpsc_cmd(const std::string& args) { return tpsc::test::tpsc(args); }

inline std::string fault_args() { return "--plugin-path " + quote(TPSC_TEST_PLUGIN_DIR) + " "; }

inline nlohmann::json metrics(const std::string& out) {
  return nlohmann::json::parse(read_file(out + "/metrics.json"));
}

// The data lines of a TUM trajectory, each checked: 8 finite numbers, nothing else.
inline std::vector<std::vector<double>> tum_rows(const std::string& path) {
  const std::string text = read_file(path);
  EXPECT_TRUE(text.empty() || text.back() == '\n') << path << " ends in a partial line";
  std::vector<std::vector<double>> rows;
  for (const auto& l : lines(text)) {
    if (l.empty() || l[0] == '#') continue;
    std::istringstream ss(l);
    std::vector<double> v;
    std::string tok;
    while (ss >> tok) {
      std::size_t used = 0;
      double d = std::nan("");
      try {
        d = std::stod(tok, &used);
      } catch (const std::exception&) {
      }
      EXPECT_EQ(used, tok.size()) << "not a number '" << tok << "' in: " << l;
      EXPECT_TRUE(std::isfinite(d)) << "non-finite value in " << path << ": " << l;
      v.push_back(d);
    }
    EXPECT_EQ(v.size(), 8u) << "not a TUM line: " << l;
    rows.push_back(v);
  }
  return rows;
}

// errors.csv: the `frame` column of every row (each row checked for its 18 fields).
inline std::vector<int> csv_frames(const std::string& path) {
  const std::string text = read_file(path);
  EXPECT_TRUE(text.empty() || text.back() == '\n') << path << " ends in a partial line";
  std::vector<int> frames;
  bool header = true;
  for (const auto& l : lines(text)) {
    if (header) {
      header = false;
      continue;
    }
    EXPECT_EQ(std::count(l.begin(), l.end(), ','), 17) << "incomplete row: " << l;
    frames.push_back(std::stoi(l));
  }
  return frames;
}

}  // namespace tpsc::test
