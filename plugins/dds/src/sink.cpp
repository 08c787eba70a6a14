// tpsc.dds.sink.pose: the filter's estimate as geometry_msgs/PoseStamped,
// geometry_msgs/PoseWithCovarianceStamped, tf2_msgs/TFMessage and tpsc_msgs/TrackStatus (ROS 2
// default QoS), the live status line, end-to-end latency, and the TUM trajectory stamped with the
// frames' own stamps (docs/live.md).
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "board.h"
#include "common.h"
#include "tpsc/dds/plugins.h"
#include "tpsc/sdk/sdk.h"

namespace tpsc::dds {

namespace {
double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * (v.size() - 1) + 0.5))];
}
// sqrt of the largest eigenvalue of the 3x3 block at (first, first) of a row-major 6x6 covariance:
// the standard deviation along the worst direction (0 for an all-zero, i.e. absent, covariance).
double largest_std(const std::array<double, 36>& c, int first) {
  Eigen::Matrix3d b;
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) b(r, k) = c[static_cast<std::size_t>(6 * (first + r) + first + k)];
  const double top = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(b, Eigen::EigenvaluesOnly)
                         .eigenvalues()
                         .maxCoeff();
  return std::sqrt(std::max(0.0, top));
}
struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f) std::fclose(f);
  }
};
}  // namespace

class DdsPoseSink : public sdk::Node {
 public:
  static sdk::ComponentInfo info() {
    using P = sdk::ParamSpec;
    sdk::ComponentInfo i;
    i.type = "tpsc.dds.sink.pose";
    i.kind = sdk::ComponentKind::Sink;
    i.description =
        "Publishes the estimate over Cyclone DDS for ROS 2 (geometry_msgs/PoseStamped, "
        "geometry_msgs/PoseWithCovarianceStamped, tf2_msgs/TFMessage, tpsc_msgs/TrackStatus; "
        "default QoS), prints the live status line, "
        "measures end-to-end latency (camera stamp to estimate published) and writes "
        "<out>/trajectory.txt with the frames' own stamps";
    i.params = {
        P::integer("domain", -1, "DDS domain id (-1: $ROS_DOMAIN_ID, else 0)").range(-1, 232),
        P::string("config", "",
                  "Cyclone DDS configuration (XML or file:// URI), applied after tpsc's "
                  "defaults and $CYCLONEDDS_URI"),
        P::string("topic", "/tpsc/pose", "PoseStamped topic (ROS 2 name; '' = off)"),
        P::string("covariance_topic", "/tpsc/pose_with_covariance",
                  "PoseWithCovarianceStamped topic: the pose and the filter's 6x6 covariance "
                  "(x y z, rotation about x y z; ROS 2 name; '' = off)"),
        P::string("status_topic", "/tpsc/status", "TrackStatus topic (ROS 2 name; '' = off)"),
        P::string("tf_topic", "/tf", "TFMessage topic: frame_id -> child_frame_id ('' = off)"),
        P::string("frame_id", "world", "the pose's parent frame (RViz's fixed frame)"),
        P::string("child_frame_id", "tpsc_object", "the tracked object's TF frame"),
        P::boolean("publish_lost", false, "also publish the pose (and TF) of a lost track"),
        P::boolean("trajectory", true, "write <out>/trajectory.txt (TUM) when the run has --out"),
        P::boolean("status_line", true,
                   "print a status line on stderr once a second (frame, state, free DoF, "
                   "particles, fps, dropped, cameras, latency)"),
    };
    i.inputs = {sdk::port<sdk::Estimate>("estimate", "the filter's estimate")};
    i.factory = sdk::make_component<DdsPoseSink>;
    return i;
  }

  void configure(const sdk::Config& c) override {
    name_ = c.name;
    const auto& p = c.params;
    frame_id_ = p.get_string("frame_id");
    child_ = p.get_string("child_frame_id");
    publish_lost_ = p.get_bool("publish_lost");
    status_line_ = p.get_bool("status_line");
    participant_ =
        Entity(make_participant(resolve_domain(p.get_int("domain")), p.get_string("config")));
    dds_qos_t* q = default_qos();
    auto make = [&](const std::string& ros, const dds_topic_descriptor_t* d, Entity& topic,
                    Entity& writer) {
      if (ros.empty()) return;
      const std::string t = ros_topic(ros);
      topic = Entity(check(dds_create_topic(participant_.get(), d, t.c_str(), nullptr, nullptr),
                           name_ + ": topic " + t));
      writer = Entity(check(dds_create_writer(participant_.get(), topic.get(), q, nullptr),
                            name_ + ": writer of " + t));
      topics_ += (topics_.empty() ? "" : ", ") + t;
    };
    make(p.get_string("topic"), &geometry_msgs_msg_dds__PoseStamped__desc, pose_topic_, pose_w_);
    make(p.get_string("covariance_topic"), &geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc,
         cov_topic_, cov_w_);
    make(p.get_string("status_topic"), &tpsc_msgs_msg_dds__TrackStatus__desc, status_topic_,
         status_w_);
    make(p.get_string("tf_topic"), &tf2_msgs_msg_dds__TFMessage__desc, tf_topic_, tf_w_);
    dds_delete_qos(q);
    if (p.get_bool("trajectory") && !c.out_dir.empty()) {
      traj_path_ = (std::filesystem::path(c.out_dir) / "trajectory.txt").string();
      traj_.reset(std::fopen(traj_path_.c_str(), "w"));
      if (!traj_) throw std::runtime_error(name_ + ": cannot write " + traj_path_);
    }
    t0_ = std::chrono::steady_clock::now();
    last_line_ = t0_;
    c.log(sdk::LogLevel::Info, name_ + ": publishing " + topics_);
  }

  bool process(sdk::FrameIO& io) override {
    auto est = io.input<sdk::Estimate>("estimate");
    if (!est) return true;
    const bool lost = est->state == sdk::TrackState::Lost;
    std::vector<std::string> missing;
    const double camera_time = LiveBoard::get().camera_time(est->index, &missing);
    const auto& P = est->world_from_object;
    const auto stamp = to_time(est->stamp);
    std::string frame_id = frame_id_, child = child_;
    if (pose_w_.get() && (!lost || publish_lost_)) {
      geometry_msgs_msg_dds__PoseStamped_ m{};
      m.header.stamp = stamp;
      m.header.frame_id = frame_id.data();
      m.pose.position = {P.t[0], P.t[1], P.t[2]};
      m.pose.orientation = {P.q[0], P.q[1], P.q[2], P.q[3]};
      check(dds_write(pose_w_.get(), &m), name_ + ": cannot write the pose");
    }
    if (cov_w_.get() && (!lost || publish_lost_)) {
      geometry_msgs_msg_dds__PoseWithCovarianceStamped_ m{};
      m.header.stamp = stamp;
      m.header.frame_id = frame_id.data();
      m.pose.pose.position = {P.t[0], P.t[1], P.t[2]};
      m.pose.pose.orientation = {P.q[0], P.q[1], P.q[2], P.q[3]};
      std::copy(est->covariance.begin(), est->covariance.end(), m.pose.covariance);
      check(dds_write(cov_w_.get(), &m), name_ + ": cannot write the pose with covariance");
    }
    if (tf_w_.get() && (!lost || publish_lost_)) {
      geometry_msgs_msg_dds__TransformStamped_ t{};
      t.header.stamp = stamp;
      t.header.frame_id = frame_id.data();
      t.child_frame_id = child.data();
      t.transform.translation = {P.t[0], P.t[1], P.t[2]};
      t.transform.rotation = {P.q[0], P.q[1], P.q[2], P.q[3]};
      tf2_msgs_msg_dds__TFMessage_ m{};
      m.transforms._buffer = &t;
      m.transforms._length = m.transforms._maximum = 1;
      m.transforms._release = false;
      check(dds_write(tf_w_.get(), &m), name_ + ": cannot write the TF");
    }
    std::string state = sdk::to_string(est->state);
    const double position_std = largest_std(est->covariance, 0);
    const double rotation_std = largest_std(est->covariance, 3);
    if (!lost && position_std_mm_.size() < 1000000) {
      position_std_mm_.push_back(1e3 * position_std);
      rotation_std_deg_.push_back(rotation_std * 180.0 / M_PI);
    }
    if (status_w_.get()) {
      std::vector<char*> names;
      for (auto& s : missing) names.push_back(s.data());
      tpsc_msgs_msg_dds__TrackStatus_ m{};
      m.header.stamp = stamp;
      m.header.frame_id = frame_id.data();
      m.state = state.data();
      m.free_dof = est->free_dof;
      m.particles = est->particles;
      m.likelihood = est->best_likelihood;
      m.effective_sample_size = est->effective_sample_size;
      m.frames_dropped = static_cast<std::uint32_t>(LiveBoard::get().dropped());
      m.missing_cameras._buffer = names.data();
      m.missing_cameras._length = m.missing_cameras._maximum =
          static_cast<std::uint32_t>(names.size());
      m.missing_cameras._release = false;
      m.position_std = position_std;
      m.rotation_std = rotation_std;
      check(dds_write(status_w_.get(), &m), name_ + ": cannot write the status");
    }
    const double now = wall_now();
    if (camera_time > 0 && latency_ms_.size() < 1000000)
      latency_ms_.push_back(1e3 * (now - camera_time));
    ++published_;
    ++states_[static_cast<int>(est->state)];
    if (traj_) {
      std::fprintf(traj_.get(), "%.6f %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", est->stamp, P.t[0],
                   P.t[1], P.t[2], P.q[0], P.q[1], P.q[2], P.q[3]);
    }
    const auto t = std::chrono::steady_clock::now();
    if (std::chrono::duration<double>(t - last_line_).count() >= 1.0) {
      if (traj_) std::fflush(traj_.get());  // a killed run loses at most a second of it
      if (status_line_) print_status(*est, missing, t);
      last_line_ = t;
      window_start_ = published_;
    }
    return true;
  }

  void finish(sdk::Report& r) override {
    if (traj_) {
      std::fflush(traj_.get());
      traj_.reset();
      r.set("trajectory", traj_path_);
    }
    r.set("published", static_cast<double>(published_));
    r.set("tracking", static_cast<double>(states_[0]));
    r.set("degraded", static_cast<double>(states_[1]));
    r.set("lost", static_cast<double>(states_[2]));
    r.set("frames_dropped", static_cast<double>(LiveBoard::get().dropped()));
    r.set("latency_ms.p50", pct(latency_ms_, 0.5));
    r.set("latency_ms.p99", pct(latency_ms_, 0.99));
    r.set("latency_ms.max", pct(latency_ms_, 1.0));
    r.set("latency_ms.samples", static_cast<double>(latency_ms_.size()));
    // The published covariance's worst-direction deviations over the frames not lost.
    r.set("position_std_mm.p50", pct(position_std_mm_, 0.5));
    r.set("position_std_mm.p99", pct(position_std_mm_, 0.99));
    r.set("rotation_std_deg.p50", pct(rotation_std_deg_, 0.5));
    r.set("rotation_std_deg.p99", pct(rotation_std_deg_, 0.99));
    r.set("topics", topics_);
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "%zu estimates published (%zu tracking, %zu degraded, %zu lost), %zu frames "
                  "dropped; end-to-end latency p50 %.1f ms, p99 %.1f ms",
                  published_, states_[0], states_[1], states_[2], LiveBoard::get().dropped(),
                  pct(latency_ms_, 0.5), pct(latency_ms_, 0.99));
    r.set("summary", std::string(buf));
  }

 private:
  void print_status(const sdk::Estimate& e, const std::vector<std::string>& missing,
                    std::chrono::steady_clock::time_point t) {
    const double dt = std::chrono::duration<double>(t - last_line_).count();
    const double fps = dt > 0 ? static_cast<double>(published_ - window_start_) / dt : 0.0;
    std::vector<double> recent(
        latency_ms_.end() -
            static_cast<std::ptrdiff_t>(std::min<std::size_t>(latency_ms_.size(), 300)),
        latency_ms_.end());
    const std::size_t cams = LiveBoard::get().cameras();
    std::string miss;
    for (const auto& m : missing) miss += " -" + m;
    std::fprintf(stderr,
                 "tpsc live: frame %d  %s  dof %d  particles %d  L %.3g  %.1f fps  dropped %zu  "
                 "cameras %zu/%zu%s  latency p50 %.1f p99 %.1f ms\n",
                 e.index, sdk::to_string(e.state), e.free_dof, e.particles, e.best_likelihood, fps,
                 LiveBoard::get().dropped(), cams - std::min(cams, missing.size()), cams,
                 miss.c_str(), pct(recent, 0.5), pct(recent, 0.99));
    std::fflush(stderr);
  }

  std::string name_, frame_id_, child_, topics_, traj_path_;
  bool publish_lost_ = false, status_line_ = true;
  Entity participant_, pose_topic_, pose_w_, cov_topic_, cov_w_, status_topic_, status_w_,
      tf_topic_, tf_w_;
  std::unique_ptr<std::FILE, FileCloser> traj_;
  std::vector<double> latency_ms_, position_std_mm_, rotation_std_deg_;
  std::size_t published_ = 0, window_start_ = 0, states_[3] = {0, 0, 0};
  std::chrono::steady_clock::time_point t0_, last_line_;
};

sdk::ComponentInfo pose_sink_info() { return DdsPoseSink::info(); }

}  // namespace tpsc::dds
