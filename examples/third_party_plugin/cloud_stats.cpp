// example.cloud_stats: a sink that summarises the clouds it receives. Per frame it writes one
// row (frame, points, centroid) to <out>/<node>/stats.csv; at the end it reports the number of
// frames and the mean/min/max point count (metrics.json: nodes.<node>.*).
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <string>

#include "tpsc/sdk/sdk.h"

namespace {

using namespace tpsc::sdk;

class CloudStats : public Node {
 public:
  static ComponentInfo info() {
    ComponentInfo i;
    i.type = "example.cloud_stats";
    i.kind = ComponentKind::Sink;
    i.description = "Per-frame point count and centroid of a cloud (stats.csv), summary metrics";
    i.params = {
        ParamSpec::integer("min_points", 0, "warn about frames with fewer points").at_least(0)};
    i.inputs = {port<PointCloud>("cloud", "the cloud to summarise")};
    i.factory = make_component<CloudStats>;
    return i;
  }

  void configure(const Config& config) override {
    min_points_ = config.params.get_int("min_points");
    log_ = config.log;
    if (config.out_dir.empty()) return;
    const auto dir = std::filesystem::path(config.out_dir) / config.name;
    std::filesystem::create_directories(dir);
    const std::string file = (dir / "stats.csv").string();
    csv_ = std::fopen(file.c_str(), "w");
    if (!csv_) throw std::runtime_error("cannot write " + file);
    std::fprintf(csv_, "frame,points,cx,cy,cz\n");
  }

  bool process(FrameIO& io) override {
    auto cloud = io.input<PointCloud>("cloud");
    if (!cloud) return true;
    const std::size_t n = cloud->size();
    double c[3] = {0, 0, 0};
    for (std::size_t i = 0; i < n; ++i)
      for (int k = 0; k < 3; ++k) c[k] += cloud->xyz[3 * i + k];
    for (double& v : c) v = n ? v / static_cast<double>(n) : 0.0;
    if (static_cast<std::int64_t>(n) < min_points_)
      log_(LogLevel::Warn,
           "frame " + std::to_string(io.index) + ": only " + std::to_string(n) + " points");
    if (csv_) std::fprintf(csv_, "%d,%zu,%.6f,%.6f,%.6f\n", io.index, n, c[0], c[1], c[2]);
    ++frames_;
    sum_ += static_cast<double>(n);
    min_ = std::min(min_, n);
    max_ = std::max(max_, n);
    return true;
  }

  void finish(Report& report) override {
    if (csv_) std::fclose(csv_);
    csv_ = nullptr;
    report.set("frames", frames_);
    report.set("mean_points", frames_ ? sum_ / frames_ : 0.0);
    report.set("min_points", frames_ ? static_cast<double>(min_) : 0.0);
    report.set("max_points", static_cast<double>(max_));
  }

 private:
  std::int64_t min_points_ = 0;
  std::function<void(LogLevel, const std::string&)> log_;
  std::FILE* csv_ = nullptr;
  int frames_ = 0;
  double sum_ = 0;
  std::size_t min_ = std::numeric_limits<std::size_t>::max(), max_ = 0;
};

}  // namespace

TPSC_PLUGIN("tpsc_example", "0.1.0", registry) { registry.add(CloudStats::info()); }
