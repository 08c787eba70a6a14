// tpsc.dds.source.pointcloud: one or several cameras' sensor_msgs/PointCloud2 topics as a live
// source, synchronised by their header stamps (approximate time), newest frame first
// (docs/live.md).
#include <dds/ddsi/ddsi_serdata.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <filesystem>
#include <mutex>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "board.h"
#include "common.h"
#include "tpsc/dds/plugins.h"
#include "tpsc/sdk/sdk.h"

namespace tpsc::dds {

namespace {
namespace fs = std::filesystem;
using steady = std::chrono::steady_clock;
constexpr const char* kCloudType = "sensor_msgs::msg::dds_::PointCloud2_";

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(p * (v.size() - 1) + 0.5));
  return v[i];
}

sdk::Pose pose_of(const std::vector<double>& v, const std::string& what) {
  if (v.size() != 7) throw std::invalid_argument(what + ": a pose is [x y z qx qy qz qw]");
  sdk::Pose p;
  p.t = {v[0], v[1], v[2]};
  const double n = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
  if (!(n > 1e-9)) throw std::invalid_argument(what + ": the quaternion is zero");
  p.q = {v[3] / n, v[4] / n, v[5] / n, v[6] / n};
  return p;
}
}  // namespace

std::string default_camera_topic(const std::string& camera) {
  return "rt/tpsc/" + camera + "/points";
}

struct CameraConf {
  std::string name, topic;
  sdk::Pose world_from_camera;
};

// The cameras file: a list (or {cameras: [...]}) of {name, topic, pose: [x y z qx qy qz qw]} or
// {name, topic, world_from_camera: {t: [3], q: [4]}} (the synthetic scene's cameras.yaml).
std::vector<CameraConf> read_camera_file(const std::string& path) {
  std::vector<CameraConf> out;
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const std::exception& e) {
    throw std::invalid_argument("cameras file " + path + ": " + e.what());
  }
  const YAML::Node list = root.IsMap() ? root["cameras"] : root;
  if (!list || !list.IsSequence() || list.size() == 0)
    throw std::invalid_argument("cameras file " + path +
                                ": expected a list of cameras (or {cameras: [...]})");
  for (std::size_t i = 0; i < list.size(); ++i) {
    const YAML::Node c = list[i];
    CameraConf cam;
    try {
      cam.name = c["name"] ? c["name"].as<std::string>() : "camera" + std::to_string(i);
      cam.topic =
          ros_topic(c["topic"] ? c["topic"].as<std::string>() : default_camera_topic(cam.name));
      const std::string what = "cameras file " + path + ": camera " + cam.name;
      if (c["pose"]) {
        cam.world_from_camera = pose_of(c["pose"].as<std::vector<double>>(), what);
      } else if (c["world_from_camera"]) {
        auto t = c["world_from_camera"]["t"].as<std::vector<double>>();
        auto q = c["world_from_camera"]["q"].as<std::vector<double>>();
        t.insert(t.end(), q.begin(), q.end());
        cam.world_from_camera = pose_of(t, what);
      }
    } catch (const YAML::Exception& e) {
      throw std::invalid_argument("cameras file " + path + ": camera " + std::to_string(i) + ": " +
                                  e.what());
    }
    out.push_back(cam);
  }
  return out;
}

class DdsCloudSource : public sdk::Node {
 public:
  static sdk::ComponentInfo info() {
    using P = sdk::ParamSpec;
    sdk::ComponentInfo i;
    i.type = "tpsc.dds.source.pointcloud";
    i.kind = sdk::ComponentKind::Source;
    i.description =
        "Live sensor_msgs/PointCloud2 from ROS 2 camera drivers or `tpsc publish` over Cyclone "
        "DDS (rt/ topics, sensor-data QoS), one topic per camera, synchronised by header stamps; "
        "always the newest frame (older ones are dropped and counted); needs `live: true`";
    i.params = {
        P::strings("topics", {},
                   "the cameras' ROS 2 topics in camera order ([/cam0/points, /cam1/points]; rt/ "
                   "is added)"),
        P::string("cameras", "",
                  "YAML file: a list of {name, topic, pose: [x y z qx qy qz qw]} (or the "
                  "synthetic scene's cameras.yaml: topic rt/tpsc/<name>/points); wins over "
                  "topics/poses"),
        P::list("poses", {},
                "world_from_camera of each topic, 7 values [x y z qx qy qz qw] per topic "
                "(empty: every camera at the world origin)"),
        P::integer("domain", -1, "DDS domain id (-1: $ROS_DOMAIN_ID, else 0)").range(-1, 232),
        P::string("config", "",
                  "Cyclone DDS configuration (XML or file:// URI), applied after tpsc's "
                  "defaults and $CYCLONEDDS_URI"),
        P::real("sync_window", 0.010,
                "header stamps within this of each other belong to one frame [s]")
            .range(0.0, 10.0),
        P::real("sync_wait", 0.015,
                "how long a frame waits for its other cameras after its first arrived [s]; a "
                "camera later than that is left out (the frame degrades, the camera is reported "
                "missing until it delivers again)")
            .range(0.0, 10.0),
        P::real("idle", 0.1,
                "with nothing to deliver, give the frame loop back after this [s] (it checks for "
                "Ctrl-C and asks again)")
            .range(0.001, 10.0),
        P::real("type_check", 0.5,
                "at configure, wait this long [s] for writers on the topics and refuse one of "
                "another type than PointCloud2 (exit 2)")
            .range(0.0, 60.0),
        P::integer("depth", 5, "reader history: keep last N per topic (ROS 2 sensor data: 5)")
            .range(1, 100),
        P::boolean("in_place", true,
                   "read each PointCloud2 from the received CDR without deserializing it first "
                   "(false: deserialize, then convert; one more copy of the cloud)"),
        P::string("extrinsics", "yaml",
                  "where each camera's world_from_camera comes from: yaml (poses, or the cameras "
                  "file) or tf (the transforms on tf_topic from world_frame to the frame_id of "
                  "the cloud's header, chained; a camera without one is not fused until it "
                  "arrives)")
            .one_of({"yaml", "tf"}),
        P::string("world_frame", "world", "extrinsics: tf: the frame the cameras are fused in"),
        P::string("tf_topic", "/tf_static",
                  "extrinsics: tf: the tf2_msgs/TFMessage topic (ROS 2 name; reliable, transient "
                  "local, as the static broadcaster publishes)"),
    };
    i.outputs = {sdk::port<sdk::RgbdFrame>(
        "frame", "one view per camera that delivered within the sync window, in camera frame")};
    i.factory = sdk::make_component<DdsCloudSource>;
    i.check = [](const sdk::Params& p) {
      if (!p.get_string("cameras").empty()) return;
      const std::size_t topics = p.get_strings("topics").size();
      if (topics == 0)
        throw sdk::ParamError({"topics", "cameras"},
                              "no cameras: give topics ([/cam0/points, ...]) or cameras");
      const std::size_t poses = p.get_list("poses").size();
      if (poses != 0 && p.get_string("extrinsics") == "tf")
        throw sdk::ParamError({"poses", "extrinsics"},
                              "poses are not used with extrinsics: tf (the cameras' poses come "
                              "from tf_topic); leave poses empty");
      if (poses != 0 && poses != 7 * topics)
        throw sdk::ParamError({"poses"}, std::to_string(poses) + " values for " +
                                             std::to_string(topics) + " topic(s); 7 per topic");
    };
    return i;
  }

  ~DdsCloudSource() override { stop(); }

  void configure(const sdk::Config& c) override {
    name_ = c.name;
    log_ = c.log;
    const auto& p = c.params;
    std::string file = p.get_string("cameras");
    if (!file.empty()) {
      if (!fs::exists(file) && !c.pipeline_dir.empty() &&
          fs::exists(fs::path(c.pipeline_dir) / file))
        file = (fs::path(c.pipeline_dir) / file).string();
      try {
        cams_ = read_camera_file(file);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(name_ + ".cameras: " + e.what());
      }
    } else {
      const auto& topics = p.get_strings("topics");  // i.check: not empty
      const auto& poses = p.get_list("poses");       // i.check: 7 per topic
      for (std::size_t k = 0; k < topics.size(); ++k) {
        CameraConf cam;
        cam.topic = ros_topic(topics[k]);
        cam.name = "cam" + std::to_string(k);
        if (!poses.empty())
          cam.world_from_camera =
              pose_of(std::vector<double>(poses.begin() + 7 * k, poses.begin() + 7 * k + 7),
                      name_ + ".poses[" + std::to_string(k) + "]");
        cams_.push_back(cam);
      }
    }
    for (std::size_t a = 0; a < cams_.size(); ++a)
      for (std::size_t b = a + 1; b < cams_.size(); ++b)
        if (cams_[a].topic == cams_[b].topic)
          throw std::invalid_argument(name_ + ": topic " + cams_[a].topic + " given twice");
    use_tf_ = p.get_string("extrinsics") == "tf";
    in_place_ = p.get_bool("in_place");
    world_frame_ = p.get_string("world_frame");
    window_ = p.get_double("sync_window");
    wait_ = p.get_double("sync_wait");
    idle_ = p.get_double("idle");
    const int domain = resolve_domain(p.get_int("domain"));
    participant_ = Entity(make_participant(domain, p.get_string("config")));
    const double type_wait = p.get_double("type_check");
    for (std::size_t k = 0; k < cams_.size(); ++k) {
      const std::string other = foreign_type_on(participant_.get(), cams_[k].topic, kCloudType,
                                                k == 0 ? type_wait : std::min(type_wait, 0.05));
      if (!other.empty())
        throw std::invalid_argument(name_ + ": topic " + cams_[k].topic + " carries " + other +
                                    ", not sensor_msgs/msg/PointCloud2");
    }
    dds_qos_t* q = sensor_qos();
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, static_cast<int32_t>(p.get_int("depth")));
    waitset_ = Entity(check(dds_create_waitset(participant_.get()), name_ + ": waitset"));
    guard_ = check(dds_create_guardcondition(participant_.get()), name_ + ": guard condition");
    check(dds_waitset_attach(waitset_.get(), guard_, 0), name_ + ": waitset");
    cam_state_.resize(cams_.size());
    for (std::size_t k = 0; k < cams_.size(); ++k) {
      auto& s = cam_state_[k];
      s.topic =
          Entity(check(dds_create_topic(participant_.get(), &sensor_msgs_msg_dds__PointCloud2__desc,
                                        cams_[k].topic.c_str(), nullptr, nullptr),
                       name_ + ": topic " + cams_[k].topic));
      s.reader = Entity(check(dds_create_reader(participant_.get(), s.topic.get(), q, nullptr),
                              name_ + ": reader of " + cams_[k].topic));
      s.cond = check(dds_create_readcondition(s.reader.get(), DDS_ANY_STATE),
                     name_ + ": read condition of " + cams_[k].topic);
      check(dds_waitset_attach(waitset_.get(), s.cond, static_cast<dds_attach_t>(k + 1)),
            name_ + ": waitset");
    }
    dds_delete_qos(q);
    if (use_tf_) open_tf(p.get_string("tf_topic"));
    LiveBoard::get().set_cameras(cams_.size());
    std::string list;
    for (const auto& cam : cams_) list += (list.empty() ? "" : ", ") + cam.name + " " + cam.topic;
    log_(sdk::LogLevel::Info,
         name_ + ": DDS domain " + std::to_string(domain) + ", " + list +
             (use_tf_ ? "; extrinsics from " + tf_name_ + " (world frame '" + world_frame_ + "')"
                      : std::string()));
    thread_ = std::thread([this] { receive(); });
  }

  bool process(sdk::FrameIO& io) override {
    std::unique_lock<std::mutex> lk(mu_);
    const auto idle_until = steady::now() + std::chrono::duration_cast<steady::duration>(
                                                std::chrono::duration<double>(idle_));
    for (;;) {
      // The newest stamp not delivered yet: the frame to deliver (older ones are stale).
      std::optional<double> newest;
      steady::time_point first{};
      for (const auto& s : cam_state_)
        for (const auto& smp : s.pending)
          if (smp.stamp > last_stamp_ + window_ && (!newest || smp.stamp > *newest)) {
            newest = smp.stamp;
            first = smp.arrived;
          }
      if (!newest) {
        if (steady::now() >= idle_until) return true;  // nothing: the host asks again
        cv_.wait_until(lk, idle_until);
        continue;
      }
      bool complete = true;
      for (std::size_t k = 0; k < cam_state_.size(); ++k)
        if (!cam_state_[k].missing && match(k, *newest) < 0) complete = false;
      for (const auto& s : cam_state_)
        for (const auto& smp : s.pending)
          if (std::abs(smp.stamp - *newest) <= window_ && smp.arrived < first) first = smp.arrived;
      const auto due = first + std::chrono::duration_cast<steady::duration>(
                                   std::chrono::duration<double>(wait_));
      if (!complete && steady::now() < due) {
        cv_.wait_until(lk, due);
        continue;
      }
      deliver(io, *newest);
      return true;
    }
  }

  void finish(sdk::Report& r) override {
    stop();
    std::lock_guard<std::mutex> lk(mu_);
    r.set("frames", static_cast<double>(delivered_));
    r.set("dropped", static_cast<double>(dropped_));
    r.set("degraded", static_cast<double>(degraded_));
    if (use_tf_) {
      r.set("untransformed", static_cast<double>(untransformed_));
      r.set("transforms", static_cast<double>(tf_.size()));
    }
    std::size_t malformed = 0;
    std::vector<double> transport, received;
    for (std::size_t k = 0; k < cams_.size(); ++k) {
      const auto& s = cam_state_[k];
      const std::string key = "cameras." + cams_[k].name;
      r.set(key + ".topic", cams_[k].topic);
      r.set(key + ".received", static_cast<double>(s.received));
      r.set(key + ".malformed", static_cast<double>(s.malformed));
      r.set(key + ".missing_frames", static_cast<double>(s.missing_frames));
      r.set(key + ".outages", static_cast<double>(s.outages));
      r.set(key + ".rejoined", static_cast<double>(s.rejoined));
      r.set(key + ".state", s.missing ? "missing" : "active");
      if (use_tf_) {
        r.set(key + ".frame_id", s.frame_id);
        r.set(key + ".untransformed", static_cast<double>(s.untransformed));
      }
      r.set(key + ".transport_ms.p50", percentile(s.transport_ms, 0.5));
      r.set(key + ".transport_ms.p99", percentile(s.transport_ms, 0.99));
      r.set(key + ".convert_ms.p50", percentile(s.convert_ms, 0.5));
      r.set(key + ".convert_ms.p99", percentile(s.convert_ms, 0.99));
      r.set(key + ".received_ms.p50", percentile(s.received_ms, 0.5));
      r.set(key + ".received_ms.p99", percentile(s.received_ms, 0.99));
      malformed += s.malformed;
      transport.insert(transport.end(), s.transport_ms.begin(), s.transport_ms.end());
      received.insert(received.end(), s.received_ms.begin(), s.received_ms.end());
    }
    r.set("malformed", static_cast<double>(malformed));
    r.set("transport_ms.p50", percentile(transport, 0.5));
    r.set("transport_ms.p99", percentile(transport, 0.99));
    r.set("transport_ms.max", percentile(transport, 1.0));
    r.set("received_ms.p50", percentile(received, 0.5));
    r.set("received_ms.p99", percentile(received, 0.99));
    r.set("received_ms.max", percentile(received, 1.0));
    std::ostringstream s;
    s << delivered_ << " frames from " << cams_.size() << " camera(s), " << dropped_
      << " dropped (tracker behind), " << degraded_ << " degraded (a camera missing), " << malformed
      << " malformed; transport p50 " << percentile(transport, 0.5) << " ms, p99 "
      << percentile(transport, 0.99) << " ms";
    r.set("summary", s.str());
  }

 private:
  struct Sample {
    std::string frame_id;    // the header's: the camera's frame for extrinsics: tf
    double stamp = 0;        // header stamp
    double camera_time = 0;  // wall clock of the capture (latency start)
    steady::time_point arrived;
    std::shared_ptr<sdk::PointCloud> cloud;
  };
  struct SampleFree {
    void operator()(sensor_msgs_msg_dds__PointCloud2_* m) const {
      dds_sample_free(m, &sensor_msgs_msg_dds__PointCloud2__desc, DDS_FREE_ALL);
    }
  };
  // Zeroed: empty sequences and strings, which the first take allocates.
  static sensor_msgs_msg_dds__PointCloud2_* new_cloud_sample() {
    auto* m = static_cast<sensor_msgs_msg_dds__PointCloud2_*>(
        dds_alloc(sizeof(sensor_msgs_msg_dds__PointCloud2_)));
    std::memset(m, 0, sizeof *m);
    return m;
  }
  struct CamState {
    Entity topic, reader;
    dds_entity_t cond = 0;
    std::deque<Sample> pending;
    bool missing = false;
    std::size_t received = 0, malformed = 0, missing_frames = 0, outages = 0, rejoined = 0;
    std::size_t run = 0;            // frames in a row without this camera
    steady::time_point logged{};    // last "missing" line: at most one per 2 s (flapping)
    bool outage_logged = false;     // this outage's "missing" line was printed: so is its end
    std::string frame_id;           // of its last cloud (extrinsics: tf)
    bool tf_warned = false;         // "no transform" was said for frame_id: its arrival is too
    std::size_t untransformed = 0;  // clouds left out for want of a transform
    // write -> taken; taken -> converted (decoding the CDR or deserializing it, and the
    // conversion: the reading side's own cost); write -> converted (queued for the frame)
    std::vector<double> transport_ms, convert_ms, received_ms;
    std::unique_ptr<sensor_msgs_msg_dds__PointCloud2_, SampleFree> sample{new_cloud_sample()};
  };

  // Index into cam_state_[k].pending of the sample closest to `stamp` within the window, or -1.
  int match(std::size_t k, double stamp) const {
    int best = -1;
    double bd = window_;
    const auto& p = cam_state_[k].pending;
    for (std::size_t i = 0; i < p.size(); ++i) {
      const double d = std::abs(p[i].stamp - stamp);
      if (d <= bd) {
        bd = d;
        best = static_cast<int>(i);
      }
    }
    return best;
  }

  // A camera that flaps (late by a little, again and again) is reported missing at most once per
  // 2 s (and back when it was); every outage and return is still counted (metrics.json
  // cameras.<name>.outages, .rejoined).
  static bool may_log(CamState& s) {
    const auto now = steady::now();
    if (s.logged != steady::time_point{} && now - s.logged < std::chrono::seconds(2)) return false;
    s.logged = now;
    return true;
  }

  void deliver(sdk::FrameIO& io, double stamp) {
    sdk::RgbdFrame f;
    f.index = io.index;
    f.stamp = stamp;
    double camera_time = 0;
    std::vector<std::string> missing;
    std::vector<double> skipped;  // stamps of older frames never delivered
    for (std::size_t k = 0; k < cam_state_.size(); ++k) {
      auto& s = cam_state_[k];
      const int m = match(k, stamp);
      if (m >= 0) {
        Sample smp = std::move(s.pending[static_cast<std::size_t>(m)]);
        if (s.missing) {
          s.missing = false;
          ++s.rejoined;
          if (s.outage_logged)
            log_(sdk::LogLevel::Warn, name_ + ": camera " + cams_[k].name + " (" + cams_[k].topic +
                                          ") rejoined at stamp " + fmt(stamp) + " after " +
                                          std::to_string(s.run) + " frame(s) without it");
        }
        s.run = 0;
        sdk::Camera cam;
        cam.name = cams_[k].name;
        cam.world_from_camera = cams_[k].world_from_camera;
        if (use_tf_ && !extrinsics_from_tf(k, smp.frame_id, stamp, cam.world_from_camera)) {
          erase_delivered(s, stamp, skipped);
          continue;
        }
        f.cameras.push_back(cam);
        smp.cloud->frame_id = cam.name;
        f.views.push_back(std::move(*smp.cloud));
        if (camera_time == 0 || smp.camera_time < camera_time) camera_time = smp.camera_time;
      } else {
        if (!s.missing) {
          s.missing = true;
          ++s.outages;
          s.outage_logged = may_log(s);
          if (s.outage_logged)
            log_(sdk::LogLevel::Warn,
                 name_ + ": camera " + cams_[k].name + " (" + cams_[k].topic +
                     ") missing from the frame at stamp " + fmt(stamp) +
                     " (nothing within sync_window after sync_wait); frames go on without it");
        }
        ++s.run;
        ++s.missing_frames;
        missing.push_back(cams_[k].name);
      }
      erase_delivered(s, stamp, skipped);
    }
    // Frames skipped: clusters of the stale stamps (one per frame, whatever the cameras).
    std::sort(skipped.begin(), skipped.end());
    std::size_t frames_skipped = 0;
    for (std::size_t i = 0; i < skipped.size(); ++i)
      if (std::abs(skipped[i] - stamp) > window_ &&
          (i == 0 || skipped[i] - skipped[i - 1] > window_))
        ++frames_skipped;
    dropped_ += frames_skipped;
    if (frames_skipped) LiveBoard::get().add_dropped(frames_skipped);
    last_stamp_ = stamp;
    if (f.views.empty()) {  // every camera that delivered lacks its transform: nothing to fuse
      ++untransformed_;
      return;
    }
    if (!missing.empty()) ++degraded_;
    ++delivered_;
    LiveBoard::get().frame(io.index, camera_time, missing);
    io.stamp = stamp;
    io.output<sdk::RgbdFrame>("frame", std::move(f));
  }

  // Drops the camera's samples up to the delivered stamp; stale ones (never delivered) are
  // recorded in `skipped`.
  void erase_delivered(CamState& s, double stamp, std::vector<double>& skipped) {
    for (auto it = s.pending.begin(); it != s.pending.end();) {
      if (it->stamp <= stamp + window_) {
        if (it->cloud && it->stamp > last_stamp_ + window_) skipped.push_back(it->stamp);
        it = s.pending.erase(it);
      } else {
        ++it;
      }
    }
  }

  // extrinsics: tf: world_from_camera of camera k's cloud in `frame`, chained through the
  // received transforms. Without one the cloud is left out, with one warning line per camera and
  // frame until the transform arrives (then one line saying so).
  bool extrinsics_from_tf(std::size_t k, const std::string& frame, double stamp,
                          sdk::Pose& world_from_camera) {
    auto& s = cam_state_[k];
    if (frame != s.frame_id) s.tf_warned = false;
    s.frame_id = frame;
    const auto pose = tf_.lookup(world_frame_, frame);
    const std::string who = name_ + ": camera " + cams_[k].name + " (" + cams_[k].topic + ")";
    if (!pose) {
      ++s.untransformed;
      if (!s.tf_warned)
        log_(sdk::LogLevel::Warn, who + ": no transform from '" + world_frame_ +
                                      "' to its frame '" + frame + "' on " + tf_name_ +
                                      " yet: not fused until it arrives");
      s.tf_warned = true;
      return false;
    }
    if (s.tf_warned)
      log_(sdk::LogLevel::Warn,
           who + ": the transform to '" + frame + "' arrived; fused from stamp " + fmt(stamp));
    s.tf_warned = false;
    world_from_camera = *pose;
    return true;
  }

  void open_tf(const std::string& ros_name) {
    tf_name_ = ros_topic(ros_name);
    tf_topic_ =
        Entity(check(dds_create_topic(participant_.get(), &tf2_msgs_msg_dds__TFMessage__desc,
                                      tf_name_.c_str(), nullptr, nullptr),
                     name_ + ": topic " + tf_name_));
    dds_qos_t* q = static_tf_qos();
    tf_reader_ = Entity(check(dds_create_reader(participant_.get(), tf_topic_.get(), q, nullptr),
                              name_ + ": reader of " + tf_name_));
    dds_delete_qos(q);
    tf_cond_ = check(dds_create_readcondition(tf_reader_.get(), DDS_ANY_STATE),
                     name_ + ": read condition of " + tf_name_);
    check(dds_waitset_attach(waitset_.get(), tf_cond_, static_cast<dds_attach_t>(cams_.size() + 1)),
          name_ + ": waitset");
  }

  // The transforms received on tf_topic into the tree (a later one of a child replaces it).
  void take_tf() {
    if (!use_tf_) return;
    for (;;) {
      void* samples[4] = {};
      dds_sample_info_t infos[4];
      const dds_return_t n = dds_take(tf_reader_.get(), samples, infos, 4, 4);
      if (n <= 0) return;
      {
        std::lock_guard<std::mutex> lk(mu_);
        for (dds_return_t i = 0; i < n; ++i) {
          if (!infos[i].valid_data) continue;
          const auto* msg = static_cast<const tf2_msgs_msg_dds__TFMessage_*>(samples[i]);
          for (std::uint32_t j = 0; j < msg->transforms._length; ++j)
            add_transform(msg->transforms._buffer[j]);
        }
      }
      dds_return_loan(tf_reader_.get(), samples, n);
      cv_.notify_all();
    }
  }

  void add_transform(const geometry_msgs_msg_dds__TransformStamped_& t) {
    const std::string parent = t.header.frame_id ? t.header.frame_id : "";
    const std::string child = t.child_frame_id ? t.child_frame_id : "";
    sdk::Pose p;
    p.t = {t.transform.translation.x, t.transform.translation.y, t.transform.translation.z};
    p.q = {t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
           t.transform.rotation.w};
    if (!tf_.set(parent, child, p) && bad_transforms_++ == 0)
      log_(sdk::LogLevel::Warn, name_ + ": " + tf_name_ + ": transform '" + parent + "' -> '" +
                                    child +
                                    "' ignored (empty or equal frame names, or a "
                                    "non-finite or zero rotation); further ones are counted");
  }

  static std::string fmt(double v) {
    char b[64];
    std::snprintf(b, sizeof b, "%.6f", v);
    return b;
  }

  // The receive thread: takes every sample as it arrives and converts it, so process() only
  // picks the newest set.
  void receive() {
    std::vector<dds_attach_t> triggered(cam_state_.size() + 2);
    for (;;) {
      const dds_return_t n =
          dds_waitset_wait(waitset_.get(), triggered.data(), triggered.size(), DDS_SECS(1));
      {
        std::lock_guard<std::mutex> lk(mu_);
        if (quit_) return;
      }
      if (n <= 0) continue;
      take_tf();  // first: a cloud that arrives with its transform is fused at once
      for (std::size_t k = 0; k < cam_state_.size(); ++k) take(k);
    }
  }

  // Takes camera k's samples. In place (the default): the PointCloud2 is read from the CDR that
  // Cyclone received, without deserializing it first (a 300k-point cloud's 4.8 MB copy, and its
  // allocation); another encoding than XCDR1 little endian, or in_place off, is deserialized
  // into the camera's own sample, whose buffers Cyclone grows to the largest cloud and then
  // reuses (a loaned sample's are allocated and freed again for every message).
  void take(std::size_t k) {
    auto& s = cam_state_[k];
    for (;;) {
      ddsi_serdata* sd = nullptr;
      dds_sample_info_t info;
      if (dds_takecdr(s.reader.get(), &sd, 1, &info, DDS_ANY_STATE) <= 0) return;
      if (info.valid_data) take_one(k, *sd, static_cast<double>(info.source_timestamp) * 1e-9);
      ddsi_serdata_unref(sd);
      cv_.notify_all();
    }
  }

  void take_one(std::size_t k, const ddsi_serdata& sd, double source) {
    auto& s = cam_state_[k];
    const double taken = wall_now();
    const auto t0 = steady::now();  // the reading side's own cost starts here
    ddsrt_iovec_t ref{};
    ddsi_serdata* held = ddsi_serdata_to_ser_ref(&sd, 0, ddsi_serdata_size(&sd), &ref);
    CloudMessage m;
    std::string why;
    if (in_place_ &&
        cloud_from_cdr(static_cast<const std::uint8_t*>(ref.iov_base), ref.iov_len, m, why)) {
      accept(k, m, source, taken, t0);
    } else if (ddsi_serdata_to_sample(&sd, s.sample.get(), nullptr, nullptr)) {
      accept(k, view_of(*s.sample), source, taken, t0);
    } else {
      refuse(k, "cannot deserialize it");
    }
    ddsi_serdata_to_ser_unref(held, &ref);
  }

  static CloudMessage view_of(const sensor_msgs_msg_dds__PointCloud2_& msg) {
    CloudMessage m;
    m.stamp = from_time(msg.header.stamp);
    m.frame_id = msg.header.frame_id ? msg.header.frame_id : "";
    m.height = msg.height;
    m.width = msg.width;
    m.point_step = msg.point_step;
    m.row_step = msg.row_step;
    m.is_bigendian = msg.is_bigendian;
    m.is_dense = msg.is_dense;
    for (std::uint32_t f = 0; f < msg.fields._length; ++f) {
      const auto& pf = msg.fields._buffer[f];
      m.fields.push_back({pf.name ? pf.name : "", pf.offset, pf.datatype, pf.count});
    }
    m.data = msg.data._buffer;
    m.data_size = msg.data._length;
    return m;
  }

  // One PointCloud2 of camera k, written at `source` and taken at `taken` (wall clock), decoding
  // since `t0`: converted and queued, or counted as malformed.
  void accept(std::size_t k, const CloudMessage& m, double source, double taken,
              steady::time_point t0) {
    auto& s = cam_state_[k];
    Sample smp;
    smp.frame_id = m.frame_id;
    smp.stamp = m.stamp;
    // A replayed recording keeps its own (old) stamps: its capture time is the write time.
    smp.camera_time = std::abs(m.stamp - source) < 1.0 ? m.stamp : source;
    smp.cloud = std::make_shared<sdk::PointCloud>();
    std::string why;
    const bool ok = read_cloud(m, *smp.cloud, why);
    const double conv = std::chrono::duration<double, std::milli>(steady::now() - t0).count();
    if (!ok) return refuse(k, why);
    std::lock_guard<std::mutex> lk(mu_);
    ++s.received;
    if (s.transport_ms.size() < 100000) {
      s.transport_ms.push_back(1e3 * (taken - source));
      s.convert_ms.push_back(conv);
      s.received_ms.push_back(1e3 * (wall_now() - source));
    }
    smp.arrived = steady::now();
    s.pending.push_back(std::move(smp));
    while (s.pending.size() > 8) s.pending.pop_front();
  }

  // A PointCloud2 of camera k that cannot be read: counted, the first one said.
  void refuse(std::size_t k, const std::string& why) {
    auto& s = cam_state_[k];
    std::lock_guard<std::mutex> lk(mu_);
    ++s.received;
    if (s.malformed++ == 0)
      log_(sdk::LogLevel::Warn, name_ + ": topic " + cams_[k].topic +
                                    ": malformed PointCloud2 skipped (" + why +
                                    "); further ones are counted (metrics.json nodes." + name_ +
                                    ".cameras." + cams_[k].name + ".malformed)");
  }

  void stop() {
    {
      std::lock_guard<std::mutex> lk(mu_);
      quit_ = true;
    }
    if (guard_ > 0) dds_set_guardcondition(guard_, true);
    if (thread_.joinable()) thread_.join();
  }

  std::string name_;
  std::function<void(sdk::LogLevel, const std::string&)> log_;
  std::vector<CameraConf> cams_;
  double window_ = 0.01, wait_ = 0.015, idle_ = 0.1;
  // extrinsics: tf
  bool use_tf_ = false, in_place_ = true;
  std::string world_frame_, tf_name_;
  Entity tf_topic_, tf_reader_;
  dds_entity_t tf_cond_ = 0;
  TfTree tf_;  // under mu_
  std::size_t untransformed_ = 0, bad_transforms_ = 0;
  Entity participant_, waitset_;
  dds_entity_t guard_ = 0;
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<CamState> cam_state_;
  double last_stamp_ = -1e300;
  std::size_t delivered_ = 0, dropped_ = 0, degraded_ = 0;
  bool quit_ = false;
  std::thread thread_;
};

sdk::ComponentInfo cloud_source_info() { return DdsCloudSource::info(); }

}  // namespace tpsc::dds
