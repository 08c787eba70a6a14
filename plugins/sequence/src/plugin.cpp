// tpsc.source.sequence: recorded PCD / PLY frames as a pipeline source.
#include "tpsc/sdk/plugin.h"

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <filesystem>
#include <functional>
#include <mutex>
#if defined(__linux__)
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>
#endif
#include <optional>
#include <stdexcept>
#include <thread>

#include "tpsc/sdk/sdk.h"
#include "tpsc/sequence/sequence.h"

namespace {
using namespace tpsc;
namespace fs = std::filesystem;

std::string resolve(const std::string& p, const sdk::Config& c) {
  if (p.empty() || fs::path(p).is_absolute() || fs::exists(p)) return p;
  for (const auto& d : c.data_path)
    if (fs::exists(fs::path(d) / p)) return (fs::path(d) / p).string();
  if (!c.pipeline_dir.empty() && fs::exists(fs::path(c.pipeline_dir) / p))
    return (fs::path(c.pipeline_dir) / p).string();
  return p;
}

// One background job at a time on a thread of its own (started with the first job): the read of
// the next frame while the pipeline works on this one.
class Worker {
 public:
  Worker() = default;
  Worker(const Worker&) = delete;
  Worker& operator=(const Worker&) = delete;
  ~Worker() {
    wait();
    {
      std::lock_guard<std::mutex> lk(m_);
      stop_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }
  // Runs `job` in the background (after the previous one has finished).
  void submit(std::function<void()> job) {
    wait();
    {
      std::lock_guard<std::mutex> lk(m_);
      job_ = std::move(job);
      busy_ = true;
    }
    if (!thread_.joinable()) thread_ = std::thread([this] { loop(); });
    cv_.notify_all();
  }
  // Until the submitted job (if any) has finished; what it wrote is then visible here.
  void wait() {
    std::unique_lock<std::mutex> lk(m_);
    cv_.wait(lk, [this] { return !busy_; });
  }

 private:
  void loop() {
    lower_priority();
    std::unique_lock<std::mutex> lk(m_);
    for (;;) {
      cv_.wait(lk, [this] { return stop_ || job_; });
      if (stop_) return;
      std::function<void()> job = std::move(job_);
      job_ = nullptr;
      lk.unlock();
      job();
      lk.lock();
      busy_ = false;
      cv_.notify_all();
    }
  }
  // Nice 10 for this thread: where it and the frame loop's OpenMP teams want the same core, the
  // teams get most of it (on 2 cores the read fills the gaps between them; SCHED_IDLE starved
  // it behind a large box's frame, nice 0 slowed the teams: docs/real-data.md).
  static void lower_priority() {
#if defined(__linux__)
    setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 10);
#endif
  }
  std::mutex m_;
  std::condition_variable cv_;
  std::function<void()> job_;
  bool busy_ = false, stop_ = false;
  std::thread thread_;
};

class SequenceSource : public sdk::Node {
 public:
  static sdk::ComponentInfo info() {
    using P = sdk::ParamSpec;
    sdk::ComponentInfo i;
    i.type = "tpsc.source.sequence";
    i.kind = sdk::ComponentKind::Source;
    i.description =
        "Recorded point cloud frames (a directory or list file of PCD/PLY), with timestamps, "
        "camera pose(s) and optional ground truth (TUM or Choi & Christensen .motion)";
    i.params = {
        P::string("path", "",
                  "directory of .pcd/.ply frames, or a list file ('[stamp] file' per line)"),
        P::string("pattern", "", "only files whose name contains this"),
        P::string("timestamps", "auto", "auto: list file, then file names, then rate_hz")
            .one_of({"auto", "list", "names", "rate"}),
        P::real("rate_hz", 30.0, "frame rate when no stamps come from a list or the names")
            .range(1e-3, 1e4),
        P::string("groundtruth", "", "TUM trajectory (stamp tx ty tz qx qy qz qw) or .motion file"),
        P::string("groundtruth_format", "auto", "auto: by extension (.motion, else TUM)")
            .one_of({"auto", "tum", "motion"}),
        P::string("groundtruth_frame", "auto",
                  "frame of the ground truth poses; auto: TUM world, .motion camera")
            .one_of({"auto", "world", "camera"}),
        P::string("object", "object", "object name in the ground truth output"),
        P::list("camera_pose", {0, 0, 0, 0, 0, 0, 1}, "world_from_camera [x y z qx qy qz qw]")
            .size(7),
        P::string("camera_name", "camera", "name of the camera (single-camera recordings)"),
        P::string("cameras", "", "YAML cameras file [{name, pose: [7], path}] for several cameras"),
        P::boolean("realtime", false,
                   "pace frames at the recording's stamps (else as fast as possible)"),
        P::real("speed", 1.0, "realtime speed factor").range(1e-3, 1e3),
        P::string("on_error", "skip", "bad frame: skip it (warning) or stop the run (error)")
            .one_of({"skip", "stop"}),
        P::boolean("require_color", false, "frames without rgb/rgba are errors"),
        P::integer("start", 0, "first frame (index in the sorted list)").at_least(0),
        P::integer("max_frames", -1, "at most this many frames (-1: all)").at_least(-1),
        P::integer("stride", 1, "use every n-th frame").at_least(1),
        P::boolean("loop", false,
                   "play the frames forth and back without end (soak runs; end it with "
                   "--frames): no jump at the turns, stamps keep rising by the recording's steps"),
        P::boolean("keep_memory", true,
                   "ask the host to keep freed multi-MB frame buffers in the heap (the pipeline's "
                   "`memory: auto` then retains them: glibc mmap threshold 32 MB, trim threshold "
                   "256 MB, process-wide) instead of returning them to the OS each frame; the page "
                   "faults of fresh buffers cost more than reading a frame"),
        P::real("roi_radius", 0.0,
                "> 0 with `estimate` connected: read only the points within this radius [m] of "
                "the previous estimate (organized binary PCD: only the rows its projection "
                "covers); the whole frame while there is no estimate or the track is lost. With "
                "`model` connected and roi_radius 0 the region is the model's sphere + margin; "
                "roi_radius > 0 wins over the model")
            .range(0.0, 100.0),
        P::real("margin", 0.02,
                "with `model`: the region is the model's bounding sphere placed by the previous "
                "estimate and moved on by its motion to this frame's stamp, radius = bounding "
                "radius + margin + the filter's search radius [m]")
            .range(0.0, 10.0),
        P::real("start_margin", 0.02,
                "with `model` and roi_initial: groundtruth: added to margin on frame 0 [m]")
            .range(0.0, 10.0),
        P::integer("threads", 1, "threads reading and converting a frame (0: OpenMP's default)")
            .range(0, 256),
        P::real("read_ahead", 0.0,
                "> 0 with a region (roi_radius or model): read frame i+1 in a background thread "
                "while the pipeline "
                "works on frame i, around frame i's centre moved by its last step, with frame i's "
                "radius + read_ahead [m]; frame i+1 is then delivered with exactly the points "
                "it would have without (trimmed to its own sphere), or read "
                "again when that sphere is not inside what was read (0: off)")
            .range(0.0, 10.0),
        P::string("roi_initial", "whole",
                  "roi_radius before the first estimate (frame 0): whole = read the whole frame, "
                  "groundtruth = only the points within roi_radius of this frame's ground-truth "
                  "pose (for filters that start from it, init: groundtruth)")
            .one_of({"whole", "groundtruth"}),
    };
    i.inputs = {
        sdk::port<sdk::Estimate>("estimate",
                                 "previous frame's estimate, the region's centre "
                                 "(connect with delay: 1)",
                                 true),
        sdk::port<sdk::ObjectModel>(
            "model", "the tracked object: the region is its bounding sphere + margin", true)};
    i.outputs = {
        sdk::port<sdk::RgbdFrame>("frame", "one view per camera, in camera frame"),
        sdk::port<sdk::GroundTruth>("groundtruth", "world_from_object, when the file has it")};
    i.factory = sdk::make_component<SequenceSource>;
    i.check = [](const sdk::Params& p) {
      if (p.get_string("path").empty() && p.get_string("cameras").empty())
        throw sdk::ParamError({"path", "cameras"},
                              "no frames given: set path (a directory or list file) or cameras");
    };
    return i;
  }

  void configure(const sdk::Config& c) override {
    log_ = c.log;
    name_ = c.name;
    const auto& p = c.params;
    seq::SequenceOptions o;
    o.path = resolve(p.get_string("path"), c);
    o.pattern = p.get_string("pattern");
    o.timestamps = p.get_string("timestamps");
    o.rate_hz = p.get_double("rate_hz");
    o.groundtruth = resolve(p.get_string("groundtruth"), c);
    o.groundtruth_format = p.get_string("groundtruth_format");
    o.groundtruth_frame = p.get_string("groundtruth_frame");
    o.object = p.get_string("object");
    o.require_color = p.get_bool("require_color");
    o.start = static_cast<int>(p.get_int("start"));
    o.max_frames = static_cast<int>(p.get_int("max_frames"));
    o.stride = static_cast<int>(p.get_int("stride"));
    o.threads = static_cast<int>(p.get_int("threads"));
    std::string err;
    const std::string cams = resolve(p.get_string("cameras"), c);
    if (!cams.empty()) {
      if (!seq::read_cameras(cams, o.cameras, err)) throw std::runtime_error(err);
    } else {
      seq::CameraSpec cam;
      cam.name = p.get_string("camera_name");
      cam.world_from_camera = seq::pose_from_list(p.get_list("camera_pose"));
      o.cameras.push_back(cam);
    }
    // Frames are ~5-10 MB each; the heap policy is the host's (process-wide), so the source asks
    // and the host applies it before the first frame (host_services.h).
    if (p.get_bool("keep_memory") && c.host)
      c.host->request_heap_policy(sdk::HeapPolicy::Retain, c.name);
    roi_radius_ = static_cast<float>(p.get_double("roi_radius"));
    roi_from_groundtruth_ = p.get_string("roi_initial") == "groundtruth";
    read_ahead_ = static_cast<float>(p.get_double("read_ahead"));
    loop_ = p.get_bool("loop");
    margin_ = p.get_double("margin");
    start_margin_ = p.get_double("start_margin");
    cameras_ = o.cameras;
    realtime_ = p.get_bool("realtime");
    speed_ = p.get_double("speed");
    stop_on_error_ = p.get_string("on_error") == "stop";
    if (!seq_.open(o, err)) throw std::runtime_error(err);
    log_(sdk::LogLevel::Info, name_ + ": " + std::to_string(seq_.size()) + " frames from " +
                                  o.path + " (timestamps: " + seq_.timestamp_source() + ")");
  }

  bool process(sdk::FrameIO& io) override {
    auto model = io.input<sdk::ObjectModel>("model");
    if (model && model != sphere_model_) {
      sphere_model_ = model;
      model_sphere_ = sdk::bounding_sphere(*model);
    }
    if (!model) sphere_model_.reset();
    auto est = io.input<sdk::Estimate>("estimate");
    if (est) had_estimate_ = true;
    if (est && est->state != sdk::TrackState::Lost)
      estimate_ = est;
    else
      estimate_.reset();
    std::size_t failed = 0;  // in a row: with loop, a sequence none of whose frames reads ends
    while (next_ < seq_.size() && failed <= 2 * seq_.size()) {
      const std::size_t i = next_;
      step();
      seq::SequenceFrame f;
      std::string err;
      // Region of interest around the previous estimate; before the first estimate, around
      // this frame's ground truth with roi_initial: groundtruth. Its pixel rectangle needs the
      // intrinsics (fitted to the first frame, read whole: then only the sphere test applies).
      const std::optional<sdk::Sphere> region = region_of(i);
      if (!(region && take_read_ahead(i, *region, f)) &&
          !read(i, region ? &*region : nullptr, f, err)) {
        errors_.push_back(err);
        if (stop_on_error_) throw std::runtime_error(err);
        log_(sdk::LogLevel::Warn, name_ + ": skipped frame " + std::to_string(i) + ": " + err);
        last_centre_.reset();
        ++failed;
        continue;
      }
      if (!have_intrinsics()) {
        bool all = true;
        for (const auto& cam : f.frame.cameras) all = all && cam.intrinsics.width > 0;
        if (all && f.frame.cameras.size() == cameras_.size()) {
          for (const auto& cam : f.frame.cameras) intrinsics_.push_back(cam.intrinsics);
          residuals_ = f.intrinsics_residual;
        }
      }
      if (region && read_ahead_ > 0 && have_intrinsics() && next_ < seq_.size())
        start_read_ahead(next_, *region);
      last_centre_ = region ? std::optional<sdk::Vec3>(region->centre) : std::nullopt;
      if (realtime_) pace(f.frame.stamp);
      f.frame.index = io.index;
      f.groundtruth.index = io.index;
      if (loop_) {  // the recording's steps, forth and back, added up
        const double src = f.frame.stamp;
        loop_stamp_ = delivered_ ? loop_stamp_ + std::abs(src - loop_src_) : src;
        loop_src_ = src;
        f.frame.stamp = f.groundtruth.stamp = loop_stamp_;
      }
      io.stamp = f.frame.stamp;
      const bool gt = f.groundtruth.valid;
      if (gt) ++with_gt_;
      io.output<sdk::RgbdFrame>("frame", std::move(f.frame));
      if (gt) io.output<sdk::GroundTruth>("groundtruth", std::move(f.groundtruth));
      ++delivered_;
      return true;
    }
    return false;
  }

  void finish(sdk::Report& r) override {
    r.set("frames", static_cast<double>(delivered_));
    r.set("skipped", static_cast<double>(errors_.size()));
    r.set("with_groundtruth", static_cast<double>(with_gt_));
    r.set("timestamps", seq_.timestamp_source());
    if (read_ahead_ > 0) {
      r.set("read_ahead_used", static_cast<double>(ahead_used_));
      r.set("read_ahead_missed", static_cast<double>(ahead_missed_));
      worker_.wait();
      if (ahead_.reads > 0)
        r.set("read_ahead_ms_mean", ahead_.ms / static_cast<double>(ahead_.reads));
    }
    if (!errors_.empty()) r.set("first_error", errors_.front());
  }

 private:
  // The region of frame i, if it has one: around the previous estimate unless lost; before the
  // first estimate, around frame i's ground truth with roi_initial: groundtruth. With a model,
  // its bounding sphere (moved on to frame i's stamp) + margin (+ start_margin from the ground
  // truth); roi_radius > 0 wins: that radius around the pose's origin, the model unused.
  std::optional<sdk::Sphere> region_of(std::size_t i) const {
    const bool model = sphere_model_ != nullptr && !(roi_radius_ > 0);
    if (!model && !(roi_radius_ > 0)) return std::nullopt;
    std::optional<sdk::Sphere> s;
    sdk::Pose gt;
    if (estimate_ && have_intrinsics()) {
      s = model ? sdk::predicted_region(model_sphere_, *estimate_, seq_.stamp(i), margin_)
                : sdk::Sphere{estimate_->world_from_object.t, roi_radius_};
    } else if (!had_estimate_ && roi_from_groundtruth_ && seq_.groundtruth(i, gt)) {
      s = model ? sdk::placed_region(model_sphere_, gt, margin_ + start_margin_)
                : sdk::Sphere{gt.t, roi_radius_};
    }
    return s;
  }

  // A world point in camera k's frame, as load_cloud tests the sphere.
  void camera_centre(std::size_t k, const sdk::Vec3& centre, float out[3]) const {
    sdk::Pose p;
    p.t = centre;
    const sdk::Pose c = seq::compose(seq::inverse(cameras_[k].world_from_camera), p);
    for (int a = 0; a < 3; ++a) out[a] = static_cast<float>(c.t[a]);
  }

  // Reads frame i: within the sphere when given, else whole.
  bool read(std::size_t i, const sdk::Sphere* sphere, seq::SequenceFrame& f,
            std::string& err) const {
    if (!sphere) return seq_.read(i, f, err, nullptr);
    const float radius = static_cast<float>(sphere->radius);
    seq::Sequence::ReadHints hints;
    if (have_intrinsics()) hints.intrinsics = intrinsics_;
    for (std::size_t k = 0; k < cameras_.size(); ++k) {
      float c[3];
      camera_centre(k, sphere->centre, c);
      sdk::CameraIntrinsics none;
      none.width = none.height = 0;  // whole image, sphere test only
      hints.roi.push_back(have_intrinsics()
                              ? seq::roi_for_sphere(c, radius, intrinsics_[k], residuals_[k])
                              : seq::roi_for_sphere(c, radius, none));
    }
    return seq_.read(i, f, err, &hints);
  }

  // Frame i+1 in the background, around frame i's centre moved by its last step (constant
  // velocity), with frame i's radius grown by read_ahead.
  void start_read_ahead(std::size_t i, const sdk::Sphere& region) {
    worker_.wait();  // a job for a frame not taken (its frame had no centre) may still run
    ahead_.index = i;
    ahead_.sphere = region;
    if (last_centre_)
      for (int a = 0; a < 3; ++a) ahead_.sphere.centre[a] += region.centre[a] - (*last_centre_)[a];
    ahead_.sphere.radius = static_cast<float>(region.radius) + read_ahead_;
    ahead_.pending = true;
    worker_.submit([this] {
      const auto t0 = std::chrono::steady_clock::now();
      ahead_.frame = seq::SequenceFrame{};
      ahead_.ok = read(ahead_.index, &ahead_.sphere, ahead_.frame, ahead_.error);
      ahead_.ms +=
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      ++ahead_.reads;
    });
  }

  // The frame read ahead for i, if there is one and its sphere holds the sphere of `centre`:
  // trimmed to that sphere (the points, in the order, that the direct read gives). A view left
  // empty is read again directly (which then reads it whole, as without read-ahead).
  bool take_read_ahead(std::size_t i, const sdk::Sphere& region, seq::SequenceFrame& f) {
    if (!ahead_.pending) return false;
    worker_.wait();
    ahead_.pending = false;
    const float radius = static_cast<float>(region.radius);
    double d2 = 0;
    for (int a = 0; a < 3; ++a)
      d2 += (region.centre[a] - ahead_.sphere.centre[a]) *
            (region.centre[a] - ahead_.sphere.centre[a]);
    // 0.1 mm to spare: far above the float rounding of the two sphere tests.
    const bool inside = std::sqrt(d2) + radius + 1e-4 <= ahead_.sphere.radius;
    if (ahead_.index != i || !ahead_.ok || !inside ||
        ahead_.frame.frame.views.size() != cameras_.size()) {
      ++ahead_missed_;
      return false;
    }
    for (std::size_t k = 0; k < cameras_.size(); ++k) {
      float c[3];
      camera_centre(k, region.centre, c);
      if (seq::keep_in_sphere(ahead_.frame.frame.views[k], c, radius) == 0) {
        ++ahead_missed_;
        return false;
      }
    }
    f = std::move(ahead_.frame);
    ++ahead_used_;
    return true;
  }

  // The next frame to read: the following one; with loop, forth and back (0 1 .. n-1 n-2 .. 0 1).
  void step() {
    const std::size_t n = seq_.size();
    if (!loop_) {
      ++next_;
    } else if (n < 2) {
      next_ = 0;
    } else {
      if ((dir_ > 0 && next_ + 1 >= n) || (dir_ < 0 && next_ == 0)) dir_ = -dir_;
      next_ = dir_ > 0 ? next_ + 1 : next_ - 1;
    }
  }

  void pace(double stamp) {
    using clock = std::chrono::steady_clock;
    if (!started_) {
      started_ = true;
      t0_ = clock::now();
      s0_ = stamp;
      return;
    }
    const auto due = t0_ + std::chrono::duration_cast<clock::duration>(
                               std::chrono::duration<double>((stamp - s0_) / speed_));
    std::this_thread::sleep_until(due);
  }

  seq::Sequence seq_;
  std::vector<seq::CameraSpec> cameras_;
  bool have_intrinsics() const { return intrinsics_.size() == cameras_.size(); }
  std::vector<sdk::CameraIntrinsics> intrinsics_;  // per camera, from the first whole frame
  std::vector<double> residuals_;  // their fits' largest residuals (pixels): the ROI's margin
  float roi_radius_ = 0.0f, read_ahead_ = 0.0f;
  double margin_ = 0.02, start_margin_ = 0.02;
  bool roi_from_groundtruth_ = false;
  bool had_estimate_ = false;
  std::shared_ptr<const sdk::Estimate> estimate_;         // the previous estimate (when not lost)
  std::shared_ptr<const sdk::ObjectModel> sphere_model_;  // model_sphere_ is its sphere
  sdk::Sphere model_sphere_;
  std::optional<sdk::Vec3> last_centre_;  // the ROI centre of the frame delivered last
  struct Ahead {
    bool pending = false, ok = false;
    std::size_t index = 0;
    sdk::Sphere sphere;
    seq::SequenceFrame frame;
    std::string error;
    double ms = 0;  // wall time of the reads (the report's read_ahead_ms_mean)
    std::size_t reads = 0;
  } ahead_;  // written by worker_'s job, read after wait()
  std::size_t ahead_used_ = 0, ahead_missed_ = 0;
  std::function<void(sdk::LogLevel, const std::string&)> log_;
  std::string name_;
  bool realtime_ = false, stop_on_error_ = false, started_ = false;
  double speed_ = 1.0, s0_ = 0.0;
  std::chrono::steady_clock::time_point t0_;
  std::size_t next_ = 0, delivered_ = 0, with_gt_ = 0;
  bool loop_ = false;
  int dir_ = 1;
  double loop_stamp_ = 0, loop_src_ = 0;
  std::vector<std::string> errors_;
  Worker worker_;  // last: destroyed (its job finished) before the rest
};

}  // namespace

TPSC_PLUGIN("tpsc_sequence", "0.1.0", registry) { registry.add(SequenceSource::info()); }
