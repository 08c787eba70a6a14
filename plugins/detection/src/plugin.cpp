// Plugin tpsc_detection: global pose detectors as sdk::PoseDetector components (held by a
// filter through its `detector` parameter; `tpsc detect` runs one on a frame).
#include "tpsc/sdk/plugin.h"

#include <functional>
#include <memory>
#include <stdexcept>
#include <string>

#include "tpsc/detection/primitive_matcher.h"

namespace {

using tpsc::sdk::ParamSpec;

class Primitives final : public tpsc::sdk::PoseDetector {
 public:
  void configure(const tpsc::sdk::Config& c) override {
    const auto& p = c.params;
    tpsc::detection::MatcherOptions o;
    const auto& up = p.get_list("up");
    o.up = {up[0], up[1], up[2]};
    o.inlier_radius = p.get_double("inlier_radius");
    o.max_normal_angle_deg = p.get_double("max_normal_angle_deg");
    o.refine_iterations = static_cast<int>(p.get_int("refine_iterations"));
    o.refine_candidates = static_cast<int>(p.get_int("refine_candidates"));
    o.cluster_tolerance = p.get_double("cluster_tolerance");
    o.min_height = p.get_double("min_height");
    o.height_margin = p.get_double("height_margin");
    o.min_cluster_points = static_cast<int>(p.get_int("min_cluster_points"));
    o.max_clusters = static_cast<int>(p.get_int("max_clusters"));
    o.yaw_steps = static_cast<int>(p.get_int("yaw_steps"));
    o.min_score = p.get_double("min_score");
    o.primitive_seeds = p.get_bool("primitive_seeds");
    o.radius_tolerance = p.get_double("radius_tolerance");
    impl_ = std::make_unique<tpsc::detection::PrimitiveMatcher>(o);  // invalid_argument on bad
    log_ = c.log;
    name_ = c.name;
  }
  void set_model(const tpsc::sdk::ObjectModel& model) override {
    impl().set_model(model);
    for (const auto& n : impl_->notes()) log_(tpsc::sdk::LogLevel::Info, name_ + ": " + n);
  }
  std::vector<tpsc::sdk::PoseHypothesis> detect(const tpsc::sdk::PointCloud& scene,
                                                const tpsc::sdk::PrimitiveSet* primitives,
                                                int top_k) override {
    auto out = impl().detect(scene, primitives, top_k);
    const auto& s = impl_->stats();
    ++calls_;
    ms_sum_ += s.ms_total;
    found_ += out.empty() ? 0 : 1;
    if (!s.support_found && !warned_support_) {
      warned_support_ = true;
      log_(tpsc::sdk::LogLevel::Warn, name_ + ": no support plane in the scene: no hypothesis");
    }
    return out;
  }
  void finish(tpsc::sdk::Report& report) override {
    if (calls_ == 0) return;
    report.set("detect_calls", static_cast<double>(calls_));
    report.set("detect_ms_mean", ms_sum_ / calls_);
    report.set("detect_found", static_cast<double>(found_));
  }

  static tpsc::sdk::ComponentInfo info() {
    tpsc::sdk::ComponentInfo i;
    i.type = "tpsc.pose_detector.primitives";
    i.kind = tpsc::sdk::ComponentKind::PoseDetector;
    i.description =
        "primitive matching: the object rests on the support (its environment constraint), "
        "x/y/yaw seeded per cluster above the support from scene planes and cylinders matched "
        "to model faces plus a yaw sweep; verified, ICP-refined and ranked (docs/detection.md)";
    i.params = {
        ParamSpec::list("up", {0.0, 0.0, 1.0}, "world up (the support's normal)").size(3),
        ParamSpec::real("inlier_radius", 0.01, "verification match radius [m]").range(1e-4, 0.2),
        ParamSpec::real("max_normal_angle_deg", 45.0, "verification normal agreement [deg]")
            .range(0.1, 180.0),
        ParamSpec::integer("refine_iterations", 10,
                           "point-to-plane ICP iterations per refined "
                           "candidate")
            .range(0, 100),
        ParamSpec::integer("refine_candidates", 24, "at most this many seeds are refined")
            .range(1, 10000),
        ParamSpec::real("cluster_tolerance", 0.012, "cluster grid cell [m]").range(1e-3, 1.0),
        ParamSpec::real("min_height", 0.006, "points at least this above the support [m]")
            .range(0.0, 1.0),
        ParamSpec::real("height_margin", 0.02, "and at most the model's resting height + this [m]")
            .range(0.0, 10.0),
        ParamSpec::integer("min_cluster_points", 25, "smaller clusters are noise")
            .range(1, 100000000),
        ParamSpec::integer("max_clusters", 12, "clusters seeded, plausible and largest first")
            .range(1, 10000),
        ParamSpec::integer("yaw_steps", 16, "coarse yaw sweep per position").range(1, 3600),
        ParamSpec::real("min_score", 0.4, "hypotheses scoring below are dropped").range(0.0, 1.0),
        ParamSpec::boolean("primitive_seeds", true,
                           "seed from planes/cylinders fitted in each cluster"),
        ParamSpec::real("radius_tolerance", 0.25,
                        "a scene cylinder matches a model cylinder within this share of radius")
            .range(0.0, 10.0),
    };
    i.factory = []() -> std::unique_ptr<tpsc::sdk::Component> {
      return std::make_unique<Primitives>();
    };
    return i;
  }

 private:
  tpsc::detection::PrimitiveMatcher& impl() {
    if (!impl_) impl_ = std::make_unique<tpsc::detection::PrimitiveMatcher>();
    return *impl_;
  }
  std::unique_ptr<tpsc::detection::PrimitiveMatcher> impl_;
  std::function<void(tpsc::sdk::LogLevel, const std::string&)> log_ = [](tpsc::sdk::LogLevel,
                                                                         const std::string&) {};
  std::string name_;
  bool warned_support_ = false;
  int calls_ = 0, found_ = 0;
  double ms_sum_ = 0;
};

// Two detectors in turn: the first (fast, for objects resting on the support) answers when its
// best hypothesis explains enough of the model; otherwise the second (e.g. local features, for an
// object held in the air) is asked as well, and the better best hypothesis wins. Inlier shares
// are comparable between detectors (the shared verifier's), scores are not.
class Cascade final : public tpsc::sdk::PoseDetector {
 public:
  void configure(const tpsc::sdk::Config& c) override {
    first_ = c.component<tpsc::sdk::PoseDetector>("first");
    then_ = c.component<tpsc::sdk::PoseDetector>("then");
    accept_ = c.params.get_double("accept_inlier_share");
  }
  // The second detector learns the model when it is first asked: building its model (FPFH of
  // the surface) costs a run that never needs it ~0.1 s.
  void set_model(const tpsc::sdk::ObjectModel& model) override {
    first_->set_model(model);
    model_ = model;
    then_has_model_ = false;
  }
  std::vector<tpsc::sdk::PoseHypothesis> detect(const tpsc::sdk::PointCloud& scene,
                                                const tpsc::sdk::PrimitiveSet* primitives,
                                                int top_k) override {
    auto a = first_->detect(scene, primitives, top_k);
    ++calls_;
    if (!a.empty() && a.front().inlier_share >= accept_) return a;
    ++second_calls_;
    if (!then_has_model_) {
      then_->set_model(model_);
      then_has_model_ = true;
    }
    auto b = then_->detect(scene, primitives, top_k);
    if (b.empty() || (!a.empty() && a.front().inlier_share >= b.front().inlier_share)) return a;
    ++second_wins_;
    return b;
  }
  void finish(tpsc::sdk::Report& report) override {
    if (calls_ == 0) return;
    report.set("cascade_calls", static_cast<double>(calls_));
    report.set("cascade_second_calls", static_cast<double>(second_calls_));
    report.set("cascade_second_wins", static_cast<double>(second_wins_));
  }

  static tpsc::sdk::ComponentInfo info() {
    tpsc::sdk::ComponentInfo i;
    i.type = "tpsc.pose_detector.cascade";
    i.kind = tpsc::sdk::ComponentKind::PoseDetector;
    i.description =
        "the first detector, and the second one too when the first one's best hypothesis "
        "matches less than accept_inlier_share of the visible model; the better best wins";
    i.params = {
        ParamSpec::component("first", "pose_detector", "tpsc.pose_detector.primitives",
                             "asked first (a type name or {type, params})"),
        ParamSpec::component("then", "pose_detector", "tpsc.pose_detector.features",
                             "asked when the first one is not convincing"),
        ParamSpec::real("accept_inlier_share", 0.6,
                        "the first detector's best is taken alone from this inlier share")
            .range(0.0, 1.0),
    };
    i.factory = []() -> std::unique_ptr<tpsc::sdk::Component> {
      return std::make_unique<Cascade>();
    };
    return i;
  }

 private:
  std::shared_ptr<tpsc::sdk::PoseDetector> first_, then_;
  tpsc::sdk::ObjectModel model_;
  bool then_has_model_ = false;
  double accept_ = 0.6;
  int calls_ = 0, second_calls_ = 0, second_wins_ = 0;
};

}  // namespace

TPSC_PLUGIN("tpsc_detection", "1.0.0", registry) {
  registry.add(Primitives::info());
  registry.add(Cascade::info());
}
