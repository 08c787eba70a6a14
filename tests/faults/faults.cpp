// Plugin `tpsc_faults` (tests only, never installed): nodes that misbehave on purpose, so that the
// tests can put them into real pipelines beside the real plugins and check what the host does
// with each fault (docs/reliability.md, "Fault injection").
//   fault.throw   Preprocessor: passes `cloud` through; throws in process() on frame `frame`.
//   fault.stall   Preprocessor: passes `cloud` through; sleeps `sleep_ms` on every frame listed
//                 in `frames` (past a deadline_ms of the pipeline or the node).
//   fault.nan     Filter-side relay: passes `estimate` through; NaN in its translation (or, with
//                 what: quaternion, its rotation) on the frames listed in `frames`.
//   fault.clock   Source without inputs, first in the file: sets the frame's stamp to
//                 index / rate_hz, except on `duplicate` frames (the previous stamp again) and
//                 `back` frames (a step back by `back_s`). Output `tick` (the stamp, optional).
//   fault.drop    Relay on the camera rig: passes `frame` through, except on `frames` (nothing
//                 at all: the whole frame is lost) and on `camera_frames` (camera `camera`'s view
//                 is gone from the frame).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>

#include "tpsc/sdk/plugin.h"

namespace {
using namespace tpsc::sdk;

bool listed(const std::vector<double>& frames, int index) {
  return std::find(frames.begin(), frames.end(), static_cast<double>(index)) != frames.end();
}

class Throw : public Node {
 public:
  void configure(const Config& c) override { frame_ = c.params.get_int("frame"); }
  bool process(FrameIO& io) override {
    if (io.index == frame_)
      throw std::runtime_error("injected fault on frame " + std::to_string(io.index));
    if (auto in = io.input<PointCloud>("cloud")) io.output("cloud", in);
    return true;
  }

 private:
  std::int64_t frame_ = 0;
};

class Stall : public Node {
 public:
  void configure(const Config& c) override {
    frames_ = c.params.get_list("frames");
    sleep_ms_ = c.params.get_double("sleep_ms");
  }
  bool process(FrameIO& io) override {
    if (listed(frames_, io.index))
      std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(sleep_ms_));
    if (auto in = io.input<PointCloud>("cloud")) io.output("cloud", in);
    return true;
  }

 private:
  std::vector<double> frames_;
  double sleep_ms_ = 0;
};

class Nan : public Node {
 public:
  void configure(const Config& c) override {
    frames_ = c.params.get_list("frames");
    rotation_ = c.params.get_string("what") == "quaternion";
  }
  bool process(FrameIO& io) override {
    auto in = io.input<Estimate>("estimate");
    if (!in) return true;
    if (!listed(frames_, io.index)) {
      io.output("estimate", in);
      return true;
    }
    Estimate e = *in;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    if (rotation_)
      e.world_from_object.q = {nan, nan, nan, nan};
    else
      e.world_from_object.t[0] = nan;
    io.output("estimate", std::move(e));
    return true;
  }

 private:
  std::vector<double> frames_;
  bool rotation_ = false;
};

class Clock : public Node {
 public:
  void configure(const Config& c) override {
    rate_ = c.params.get_double("rate_hz");
    duplicate_ = c.params.get_list("duplicate");
    back_ = c.params.get_list("back");
    back_s_ = c.params.get_double("back_s");
  }
  bool process(FrameIO& io) override {
    double s = io.index / rate_;
    if (listed(duplicate_, io.index)) s = last_;
    if (listed(back_, io.index)) s = last_ - back_s_;
    io.stamp = s;
    last_ = s;
    PointCloud tick;
    tick.stamp = s;
    io.output("tick", std::move(tick));
    return true;
  }

 private:
  double rate_ = 30, back_s_ = 1, last_ = 0;
  std::vector<double> duplicate_, back_;
};

class Drop : public Node {
 public:
  void configure(const Config& c) override {
    frames_ = c.params.get_list("frames");
    camera_frames_ = c.params.get_list("camera_frames");
    camera_ = static_cast<int>(c.params.get_int("camera"));
  }
  bool process(FrameIO& io) override {
    auto in = io.input<RgbdFrame>("frame");
    if (!in || listed(frames_, io.index)) return true;  // the frame is lost
    if (!listed(camera_frames_, io.index) || camera_ >= static_cast<int>(in->cameras.size())) {
      io.output("frame", in);
      return true;
    }
    RgbdFrame f = *in;
    f.cameras.erase(f.cameras.begin() + camera_);
    f.views.erase(f.views.begin() + camera_);
    io.output("frame", std::move(f));
    return true;
  }

 private:
  std::vector<double> frames_, camera_frames_;
  int camera_ = 0;
};

}  // namespace

TPSC_PLUGIN("tpsc_faults", "1.0.0", registry) {
  {
    ComponentInfo i;
    i.type = "fault.throw";
    i.kind = ComponentKind::Preprocessor;
    i.description = "passes the cloud through; throws on frame `frame`";
    i.params = {ParamSpec::integer("frame", 0, "frame to throw on").mandatory().at_least(0)};
    i.inputs = {port<PointCloud>("cloud", "in")};
    i.outputs = {port<PointCloud>("cloud", "out")};
    i.factory = make_component<Throw>;
    registry.add(i);
  }
  {
    ComponentInfo i;
    i.type = "fault.stall";
    i.kind = ComponentKind::Preprocessor;
    i.description = "passes the cloud through; sleeps sleep_ms on the listed frames";
    i.params = {ParamSpec::list("frames", {}, "frames to stall on"),
                ParamSpec::real("sleep_ms", 200, "how long").range(0, 60000)};
    i.inputs = {port<PointCloud>("cloud", "in")};
    i.outputs = {port<PointCloud>("cloud", "out")};
    i.factory = make_component<Stall>;
    registry.add(i);
  }
  {
    ComponentInfo i;
    i.type = "fault.nan";
    i.kind = ComponentKind::Filter;
    i.description = "passes the estimate through; NaN in it on the listed frames";
    i.params = {ParamSpec::list("frames", {}, "frames whose estimate gets a NaN"),
                ParamSpec::string("what", "translation", "which part of the pose")
                    .one_of({"translation", "quaternion"})};
    i.inputs = {port<Estimate>("estimate", "in")};
    i.outputs = {port<Estimate>("estimate", "out")};
    i.factory = make_component<Nan>;
    registry.add(i);
  }
  {
    ComponentInfo i;
    i.type = "fault.clock";
    i.kind = ComponentKind::Source;
    i.description = "sets the frame's stamp; duplicates or steps back on the listed frames";
    i.params = {ParamSpec::real("rate_hz", 30, "stamp rate").range(1, 1000),
                ParamSpec::list("duplicate", {}, "frames that repeat the previous stamp"),
                ParamSpec::list("back", {}, "frames stamped back_s before the previous one"),
                ParamSpec::real("back_s", 1.0, "how far back").range(0, 1e6)};
    i.outputs = {port<PointCloud>("tick", "an empty cloud with the stamp")};
    i.factory = make_component<Clock>;
    registry.add(i);
  }
  {
    ComponentInfo i;
    i.type = "fault.drop";
    i.kind = ComponentKind::Preprocessor;
    i.description = "passes the rig's frame through; loses whole frames or one camera's view";
    i.params = {ParamSpec::list("frames", {}, "frames lost entirely"),
                ParamSpec::list("camera_frames", {}, "frames without camera `camera`"),
                ParamSpec::integer("camera", 0, "the camera lost on camera_frames").at_least(0)};
    i.inputs = {port<RgbdFrame>("frame", "in")};
    i.outputs = {port<RgbdFrame>("frame", "out")};
    i.factory = make_component<Drop>;
    registry.add(i);
  }
}
