// Loopback transport of PointCloud2 between two processes (docs/live.md, "Numbers"): a child
// publishes `cameras` topics of N-point clouds at `rate`, this process receives them through the
// real tpsc.dds.source.pointcloud and prints the write -> taken-and-converted times and lost
// frames.
//   tpsc_live_bench POINTS [FRAMES] [RATE] [CAMERAS]   (run it in `unshare -rn` or alone)
// $TPSC_PLUGIN_PATH: load the plugins from there instead of the build tree (to compare two
// builds of the source on the same machine, one run after the other); $TPSC_BENCH_PARAMS: more
// source parameters ("in_place: false").
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "tpsc/dds/dds.h"
#include "tpsc/framework/host.h"
#include "tpsc/sdk/host_services.h"

using namespace tpsc;

namespace {
std::string extra_params() {
  const char* p = std::getenv("TPSC_BENCH_PARAMS");
  return p && *p ? std::string(", ") + p : std::string();
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s POINTS [FRAMES] [RATE] [CAMERAS]\n", argv[0]);
    return 2;
  }
  const std::size_t points = std::strtoul(argv[1], nullptr, 10);
  const int frames = argc > 2 ? std::atoi(argv[2]) : 200;
  const double rate = argc > 3 ? std::atof(argv[3]) : 30.0;
  const int cameras = argc > 4 ? std::atoi(argv[4]) : 1;
  const int domain = dds::resolve_domain(-1);
  std::string topics;
  for (int k = 0; k < cameras; ++k)
    topics += (k ? ", " : "") + std::string("/bench/cam") + std::to_string(k) + "/points";
  fw::PluginRegistry reg;
  // TPSC_PLUGIN_PATH first, so the bench also runs from a copied build (the GPU machine's pack)
  // or against another build's plugins (before/after comparisons).
  std::vector<std::string> dirs = sdk::search_path_from_env("TPSC_PLUGIN_PATH");
  if (dirs.empty()) dirs.push_back(TPSC_BUILD_PLUGIN_DIR);
  reg.load_directories(dirs);
  const double start = dds::wall_now() + 2.0;
  const pid_t child = fork();
  if (child == 0) {
    std::vector<std::unique_ptr<dds::CloudPublisher>> pubs;
    for (int k = 0; k < cameras; ++k)
      pubs.push_back(std::make_unique<dds::CloudPublisher>(
          domain, "/bench/cam" + std::to_string(k) + "/points"));
    sdk::PointCloud c;
    for (std::size_t i = 0; i < points; ++i) {
      c.xyz.insert(c.xyz.end(), {0.001f * (i % 640), 0.001f * (i / 640), 1.5f});
      c.rgb.insert(c.rgb.end(), {10, 20, 30});
    }
    for (int f = 0; f < frames; ++f) {
      const double due = start + f / rate;
      while (dds::wall_now() < due) std::this_thread::sleep_for(std::chrono::microseconds(200));
      for (auto& p : pubs) p->publish(c, f / rate, "bench");
    }
    _exit(0);
  }
  // Cyclone's threads do not survive fork(): each process starts its own after it.
  auto src = std::dynamic_pointer_cast<sdk::Node>(fw::create_component(
      reg, "tpsc.dds.source.pointcloud",
      "{topics: [" + topics + "], type_check: 0, idle: 0.5" + extra_params() + "}"));
  int got = 0;
  sdk::FrameIO io;
  const double end = start + frames / rate + 1.0;
  while (dds::wall_now() < end) {
    io.outputs().clear();
    src->process(io);
    if (!io.outputs().empty()) ++got;
    ++io.index;
  }
  waitpid(child, nullptr, 0);
  sdk::Report r;
  src->finish(r);
  std::string p50, p99, mx, dropped, degraded, conv, conv99 = "?", r50 = "?", r99 = "?";
  for (const auto& [k, v] : r.entries()) {
    if (k == "transport_ms.p50") p50 = v;
    if (k == "transport_ms.p99") p99 = v;
    if (k == "transport_ms.max") mx = v;
    if (k == "dropped") dropped = v;
    if (k == "degraded") degraded = v;
    if (k == "cameras.cam0.convert_ms.p50") conv = v;
    if (k == "cameras.cam0.convert_ms.p99") conv99 = v;
    if (k == "received_ms.p50") r50 = v;
    if (k == "received_ms.p99") r99 = v;
  }
  std::printf(
      "%zu points x %d camera(s) @ %.0f Hz: %d/%d frames, dropped %s, degraded %s; "
      "transport p50 %s ms, p99 %s ms, max %s ms; convert p50 %s ms, p99 %s ms; write to "
      "converted p50 %s ms, p99 %s ms\n",
      points, cameras, rate, got, frames, dropped.c_str(), degraded.c_str(), p50.c_str(),
      p99.c_str(), mx.c_str(), conv.c_str(), conv99.c_str(), r50.c_str(), r99.c_str());
  return 0;
}
