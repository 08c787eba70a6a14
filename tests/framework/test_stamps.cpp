// The source's stamps reach every later node of the frame (docs/architecture.md, "Stamps"): the
// real pipelines, with prefetch off and on, write the source's stamps into the estimate's
// trajectory, the ground truth and the per-frame errors.
#include <gtest/gtest.h>

#include <boost/filesystem.hpp>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tpsc/framework/host.h"

namespace {

namespace fw = tpsc::fw;

const fw::PluginRegistry& registry() {
  static fw::PluginRegistry* reg = [] {
    auto* r = new fw::PluginRegistry();
    r->load_directories({TPSC_BUILD_PLUGIN_DIR});
    return r;
  }();
  return *reg;
}

// The first column of every non-comment line (TUM files) or of every data row after the header
// (errors.csv: frame,stamp,...: the second column).
std::vector<double> column(const std::string& path, int col, bool header) {
  std::ifstream in(path);
  std::vector<double> out;
  std::string line;
  bool first = true;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header && first) {
      first = false;
      continue;
    }
    for (char& c : line)
      if (c == ',') c = ' ';
    std::istringstream ss(line);
    double v = 0;
    for (int k = 0; k <= col; ++k) ss >> v;
    out.push_back(v);
  }
  return out;
}

void expect_stamps(const std::string& dir, const std::vector<double>& want) {
  SCOPED_TRACE(dir);
  for (const auto& [file, col, header] :
       {std::tuple<const char*, int, bool>{"trajectory.txt", 0, false},
        {"groundtruth.txt", 0, false},
        {"errors.csv", 1, true}}) {
    const std::vector<double> got = column(dir + "/" + file, col, header);
    ASSERT_EQ(got.size(), want.size()) << file;
    for (std::size_t i = 0; i < want.size(); ++i) EXPECT_NEAR(got[i], want[i], 1e-6) << file << i;
  }
}

std::string run(const std::string& pipeline, const std::string& name, int prefetch,
                std::vector<std::string> overrides) {
  const std::string out =
      std::string(TPSC_TEST_TMP) + "/stamps_" + name + "_" + std::to_string(prefetch);
  boost::filesystem::remove_all(out);
  fw::RunOptions opt;
  opt.quiet = true;
  opt.progress = false;
  opt.prefetch = prefetch;
  opt.out_dir = out;
  opt.overrides = std::move(overrides);
  auto p =
      fw::Pipeline::load(std::string(TPSC_SOURCE_DIR) + "/pipelines/" + pipeline, registry(), opt);
  p.run();
  return out + "/evaluation";
}

// A 10 Hz recording: 6 frames named by their stamps (1000.0, 1000.1, ...), each an ascii PCD of
// the juice carton's faces (every 4 mm) at its ground-truth pose, camera at the world origin,
// and the TUM ground truth.
std::string ten_hz_sequence(std::vector<double>& stamps) {
  const std::string dir = std::string(TPSC_TEST_TMP) + "/stamps_10hz";
  boost::filesystem::remove_all(dir);
  boost::filesystem::create_directories(dir + "/frames");
  std::ofstream gt(dir + "/groundtruth.txt");
  const double hx = 0.032, hy = 0.0475, hz = 0.0975;
  for (int f = 0; f < 6; ++f) {
    const double stamp = 1000.0 + 0.1 * f;
    stamps.push_back(stamp);
    const double x = 0.002 * f, y = 0.0, z = 1.0;
    char name[64];
    std::snprintf(name, sizeof name, "%.6f", stamp);
    std::vector<std::array<double, 3>> pts;
    for (double a = -hx; a <= hx + 1e-9; a += 0.004)
      for (double b = -hy; b <= hy + 1e-9; b += 0.004) pts.push_back({a, b, -hz});
    for (double a = -hx; a <= hx + 1e-9; a += 0.004)
      for (double c = -hz; c <= hz + 1e-9; c += 0.004) pts.push_back({a, -hy, c});
    for (double b = -hy; b <= hy + 1e-9; b += 0.004)
      for (double c = -hz; c <= hz + 1e-9; c += 0.004) pts.push_back({-hx, b, c});
    std::ofstream pcd(dir + "/frames/" + name + ".pcd");
    pcd << "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " << pts.size()
        << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << pts.size() << "\nDATA ascii\n";
    for (const auto& p : pts) pcd << p[0] + x << " " << p[1] + y << " " << p[2] + z << "\n";
    gt << name << " " << x << " " << y << " " << z << " 0 0 0 1\n";
  }
  return dir;
}

}  // namespace

TEST(Stamps, TenHzSequenceStampsReachTheEstimateAndTrajectoryWithAndWithoutPrefetch) {
  if (!registry().find("tpsc.source.sequence") || !registry().find("tpsc.filter.particle"))
    GTEST_SKIP() << "tpsc_sequence / tpsc_filter not built";
  std::vector<double> stamps;
  const std::string seq = ten_hz_sequence(stamps);
  const std::vector<std::string> set = {
      "source.path=" + seq + "/frames", "source.groundtruth=" + seq + "/groundtruth.txt",
      "model.file=" + std::string(TPSC_SOURCE_DIR) + "/models/juice.yaml"};
  for (int prefetch : {0, 2}) expect_stamps(run("pcd_sequence.yaml", "seq", prefetch, set), stamps);
}

TEST(Stamps, SyntheticSourceAtTenHzStampsFrameIAtIOverTen) {
  if (!registry().find("tpsc.source.synthetic") || !registry().find("tpsc.filter.particle"))
    GTEST_SKIP() << "tpsc_synthetic / tpsc_filter not built";
  const std::vector<double> want = {0.0, 0.1, 0.2, 0.3, 0.4, 0.5};
  for (int prefetch : {0, 2})
    expect_stamps(run("only3d.yaml", "synthetic", prefetch,
                      {"source.rate_hz=10", "source.frames=6", "filter.particles=100"}),
                  want);
}
