// tpsc publish --sequence PATH | --synthetic [--camera K] [--topic T] [--rate HZ] [--start T0]
// One camera of a recording (or of the built-in synthetic scene) as sensor_msgs/PointCloud2 over
// Cyclone DDS, in real time, with the frames' own stamps (docs/live.md). One process per camera.
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <thread>

#include "common.h"
#include "run_util.h"
#if defined(TPSC_HAVE_DDS)
#include "tpsc/dds/dds.h"
#include "tpsc/dds/plugins.h"
#include "tpsc/sequence/sequence.h"
#endif

namespace {

std::atomic<bool> g_quit{false};
extern "C" void on_quit(int) { g_quit.store(true); }

struct PublishArgs {
  std::string sequence, topic, config, object = "juice", fmt_groundtruth;
  bool synthetic = false;
  int camera = 0, frames = -1, domain = -1;
  double rate = 0, start = 0, max_late = 0.1, wait_readers = 1.0;
  bool quiet = false;
};

std::string yaml_quote(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    o += c;
  }
  return o + "\"";
}

#if defined(TPSC_HAVE_DDS)
int publish(const PublishArgs& a) {
  namespace fs = std::filesystem;
  auto& reg = tpsc::cli::registry();
  std::shared_ptr<tpsc::sdk::Node> src;
  bool selected = false;  // the source reads camera K only
  if (a.synthetic) {
    std::string p = "{object: " + yaml_quote(a.object) + ", cameras: 3";
    if (a.frames > 0) p += ", frames: " + std::to_string(a.frames);
    if (a.rate > 0) p += ", rate_hz: " + std::to_string(a.rate);
    src = tpsc::cli::make_node(reg, "tpsc.source.synthetic", p + "}");
  } else {
    const fs::path path = a.sequence;
    if (!fs::exists(path)) throw tpsc::fw::ConfigError("--sequence " + a.sequence + ": not found");
    const std::string ext = path.extension().string();
    const bool cameras = fs::is_regular_file(path) && (ext == ".yaml" || ext == ".yml");
    std::string params = "{path: " + yaml_quote(a.sequence) + "}";
    if (cameras) {  // read only camera K's frames, under its own name
      std::vector<tpsc::seq::CameraSpec> cams;
      std::string err;
      if (!tpsc::seq::read_cameras(a.sequence, cams, err)) throw tpsc::fw::ConfigError(err);
      if (a.camera >= static_cast<int>(cams.size()))
        throw tpsc::fw::ConfigError("--camera " + std::to_string(a.camera) + ": " + a.sequence +
                                    " has " + std::to_string(cams.size()) + " camera(s)");
      const auto& c = cams[static_cast<std::size_t>(a.camera)];
      if (c.path.empty())
        throw tpsc::fw::ConfigError(a.sequence + ": camera " + c.name + " has no path");
      params = "{path: " + yaml_quote(c.path) + ", camera_name: " + yaml_quote(c.name) + "}";
      selected = true;
    }
    src = tpsc::cli::make_node(reg, "tpsc.source.sequence", params);
  }
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> gt(nullptr, std::fclose);
  if (!a.fmt_groundtruth.empty()) {
    gt.reset(std::fopen(a.fmt_groundtruth.c_str(), "w"));
    if (!gt) throw std::runtime_error("--groundtruth " + a.fmt_groundtruth + ": cannot write");
  }
  const int domain = tpsc::dds::resolve_domain(a.domain);
  std::unique_ptr<tpsc::dds::CloudPublisher> pub;
  using clock = std::chrono::system_clock;
  const double t_start = a.start > 0 ? a.start : 0.0;
  double t0 = t_start, s0 = 0;  // wall time of the first frame's due time, its stamp
  bool first = true;
  std::size_t sent = 0, late = 0;
  for (int i = 0; !g_quit.load() && (a.frames < 0 || i < a.frames); ++i) {
    tpsc::sdk::FrameIO io;
    io.index = i;
    io.stamp = i / 30.0;
    if (!src->process(io)) break;
    auto it = io.outputs().find("frame");
    if (it == io.outputs().end() || !it->second.data) continue;
    const auto& frame = *static_cast<const tpsc::sdk::RgbdFrame*>(it->second.data.get());
    const int k = selected ? 0 : a.camera;
    if (k < 0 || k >= static_cast<int>(frame.views.size()))
      throw tpsc::fw::ConfigError("--camera " + std::to_string(a.camera) + ": the " +
                                  (a.synthetic ? "scene" : "sequence") + " has " +
                                  std::to_string(frame.views.size()) + " camera(s)");
    const std::string name = frame.cameras[static_cast<std::size_t>(k)].name;
    if (!pub) {
      const std::string topic = a.topic.empty() ? tpsc::dds::default_camera_topic(name) : a.topic;
      pub = std::make_unique<tpsc::dds::CloudPublisher>(domain, topic, a.config);
      // Best effort: what is written before a reader is matched is lost, so give discovery
      // a moment (unless a common start time says when to begin).
      const auto until =
          std::chrono::steady_clock::now() + std::chrono::duration<double>(a.wait_readers);
      while (a.start <= 0 && pub->matched_readers() == 0 &&
             std::chrono::steady_clock::now() < until && !g_quit.load())
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      if (!a.quiet)
        std::fprintf(stderr, "tpsc publish: camera %d (%s) on %s, DDS domain %d, %d reader(s)\n",
                     a.camera, name.c_str(), pub->topic().c_str(), domain, pub->matched_readers());
    }
    const double stamp = frame.stamp;
    if (first) {
      first = false;
      s0 = stamp;
      if (t0 <= 0) t0 = std::chrono::duration<double>(clock::now().time_since_epoch()).count();
    }
    // Due at the first frame's time + the recording's time since it (or index / rate).
    const double offset = a.rate > 0 && !a.synthetic ? i / a.rate : stamp - s0;
    const double due = t0 + offset;
    const double now = std::chrono::duration<double>(clock::now().time_since_epoch()).count();
    if (now - due > a.max_late) {  // behind (or restarted mid-run): the present, not the past
      ++late;
      continue;
    }
    if (due > now)
      std::this_thread::sleep_until(clock::time_point(
          std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(due))));
    pub->publish(frame.views[static_cast<std::size_t>(k)], stamp, name);
    ++sent;
    if (gt) {
      auto g = io.outputs().find("groundtruth");
      if (g != io.outputs().end() && g->second.data) {
        const auto& p =
            static_cast<const tpsc::sdk::GroundTruth*>(g->second.data.get())->world_from_object;
        std::fprintf(gt.get(), "%.6f %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", stamp, p.t[0], p.t[1],
                     p.t[2], p.q[0], p.q[1], p.q[2], p.q[3]);
      }
    }
  }
  tpsc::sdk::Report r;
  src->finish(r);
  if (!a.quiet)
    std::fprintf(stderr, "tpsc publish: %zu frames published, %zu skipped (late)\n", sent, late);
  if (sent == 0 && !g_quit.load()) throw std::runtime_error("no frame published");
  return tpsc::cli::kOk;
}
#endif

tpsc::cli::CommandRegistrar reg("publish", [](CLI::App& app, int& rc) {
  auto a = std::make_shared<PublishArgs>();
  auto* sub = app.add_subcommand(
      "publish",
      "Publish one camera of a recording or of the synthetic scene as ROS 2 PointCloud2 over "
      "Cyclone DDS, in real time with the frames' own stamps (docs/live.md)");
  auto* seq = sub->add_option("--sequence", a->sequence,
                              "Recording: a directory or list file of PCD/PLY frames, or a "
                              "cameras YAML file of several (tpsc.source.sequence's `cameras`)");
  auto* syn = sub->add_flag("--synthetic", a->synthetic, "The built-in synthetic scene");
  seq->excludes(syn);
  sub->add_option("--camera", a->camera, "Which camera (0-based)")->check(CLI::NonNegativeNumber);
  sub->add_option("--topic", a->topic,
                  "ROS 2 topic (default /tpsc/<camera name>/points; rt/ is added)");
  sub->add_option("--rate", a->rate,
                  "Pace at HZ instead of the stamps' spacing (synthetic: its frame rate)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--start", a->start,
                  "Wall-clock time (s since the epoch) the first frame is due; processes of "
                  "one rig given the same start stay in step, a restarted one rejoins at the "
                  "present frame")
      ->check(CLI::PositiveNumber);
  sub->add_option("--frames", a->frames, "At most N frames")->check(CLI::PositiveNumber);
  sub->add_option("--object", a->object, "Synthetic scene: the object");
  sub->add_option("--domain", a->domain, "DDS domain id (default $ROS_DOMAIN_ID, else 0)")
      ->check(CLI::Range(0, 232));
  sub->add_option("--config", a->config, "Cyclone DDS configuration (XML or file:// URI)");
  sub->add_option("--max-late", a->max_late, "Skip a frame more than S seconds past due")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--wait-readers", a->wait_readers,
                  "Without --start: wait up to S seconds for a reader before the first frame")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--groundtruth", a->fmt_groundtruth,
                  "Also write the frames' ground truth (TUM) to this file");
  sub->add_flag("-q,--quiet", a->quiet, "No progress lines");
  sub->callback([a, seq, syn, &rc] {
    tpsc::cli::guarded(rc, [&] {
      if (!seq->count() && !syn->count())
        throw tpsc::fw::ConfigError("publish: give --sequence PATH or --synthetic");
#if defined(TPSC_HAVE_DDS)
      std::signal(SIGINT, on_quit);
      std::signal(SIGTERM, on_quit);
      const int r = publish(*a);
      std::signal(SIGINT, SIG_DFL);
      std::signal(SIGTERM, SIG_DFL);
      return r;
#else
      throw tpsc::fw::ConfigError(
          "publish: this tpsc was built without Cyclone DDS (apt-get install cyclonedds-dev "
          "cyclonedds-tools, then rebuild)");
#endif
    });
  });
});

}  // namespace
