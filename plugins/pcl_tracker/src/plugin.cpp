// tpsc.filter.pcl_tracker: PCL's KLD-adaptive particle filter tracker as a drop-in for
// tpsc.filter.particle (same ports), for side-by-side comparisons on the same source.
#include "tpsc/sdk/plugin.h"

#include <algorithm>
#include <chrono>
#include <memory>
#include <optional>
#include <stdexcept>

#include "tpsc/filter/node_support.h"
#include "tpsc/pcl_tracker/pcl_tracker.h"
#include "tpsc/sdk/sdk.h"

namespace {
using namespace tpsc;
using P = sdk::ParamSpec;

std::array<double, 6> six(const std::vector<double>& v) {
  std::array<double, 6> a{};
  for (int i = 0; i < 6; ++i) a[static_cast<std::size_t>(i)] = v[static_cast<std::size_t>(i)];
  return a;
}

class PclTrackerNode : public sdk::Node {
 public:
  static sdk::ComponentInfo info() {
    const pcltrack::Options d;
    const double s2 = 0.015 * 0.015;
    sdk::ComponentInfo i;
    i.type = "tpsc.filter.pcl_tracker";
    i.kind = sdk::ComponentKind::Filter;
    i.description =
        "PCL's KLDAdaptiveParticleFilterOMPTracker (ParticleXYZRPY, tutorial coherences) with the "
        "ports of tpsc.filter.particle, as the comparison peer";
    i.params = {
        P::integer("particles", d.particles, "initial particle count (setParticleNum)").at_least(1),
        P::integer("max_particles", d.max_particles, "KLD maximum (setMaximumParticleNum)")
            .at_least(1),
        P::list("step_covariance", {s2, s2, s2, 40 * s2, 40 * s2, 40 * s2},
                "step noise variances x y z [m^2] roll pitch yaw [rad^2]")
            .size(6),
        P::list("initial_noise_covariance", {1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5},
                "initial noise variances around the initial pose")
            .size(6),
        P::list("initial_noise_mean", {0, 0, 0, 0, 0, 0}, "initial noise mean").size(6),
        P::list("bin_size", {0.1, 0.1, 0.1, 0.1, 0.1, 0.1}, "KLD bin size x y z roll pitch yaw")
            .size(6),
        P::real("epsilon", d.epsilon, "KLD error bound").range(1e-4, 1),
        P::real("delta", d.delta, "KLD confidence").range(0.5, 0.99999),
        P::real("coherence_distance", d.coherence_distance, "nearest-pair maximum distance [m]")
            .range(1e-4, 1),
        P::real("distance_weight", d.distance_weight, "DistanceCoherence weight").range(0, 100),
        P::real("hsv_weight", d.hsv_weight, "HSVColorCoherence weight (0: no colour)")
            .range(0, 100),
        P::boolean("use_normal", d.use_normal,
                   "PCL's normal-based occlusion handling and NormalCoherence"),
        P::string("search", d.search, "nearest-pair search structure").one_of({"octree", "kdtree"}),
        P::real("octree_resolution", d.octree_resolution, "octree leaf [m]").range(1e-4, 1),
        P::integer("threads", d.threads, "OpenMP threads").range(1, 256),
        P::integer("iterations", d.iterations, "filter iterations per frame").range(1, 100),
        P::real("resample_likelihood_thr", d.resample_likelihood_thr, "setResampleLikelihoodThr")
            .range(0, 1),
        P::real("reference_leaf", d.reference_leaf, "voxel the model surface first [m] (0: off)")
            .range(0, 0.1),
    };
    const std::vector<sdk::ParamSpec> start = filter::start_pose_params();
    i.params.insert(i.params.end(), start.begin(), start.end());
    i.inputs = {
        sdk::port<sdk::PointCloud>("cloud", "preprocessed scene cloud, world frame"),
        sdk::port<sdk::ObjectModel>("model", "tracked object model (its surface is the reference)"),
        sdk::port<sdk::ConstraintSet>("constraints", "ignored (PCL's tracker has no constraints)",
                                      true),
        sdk::port<sdk::GroundTruth>("groundtruth", "only for init: groundtruth", true),
    };
    i.outputs = {sdk::port<sdk::Estimate>("estimate", "pose estimate")};
    i.factory = sdk::make_component<PclTrackerNode>;
    i.check = [](const sdk::Params& p) {
      if (p.get_int("particles") > p.get_int("max_particles"))
        throw sdk::ParamError({"particles", "max_particles"},
                              "particles (" + std::to_string(p.get_int("particles")) +
                                  ") exceeds max_particles (" +
                                  std::to_string(p.get_int("max_particles")) + ")");
    };
    return i;
  }

  void configure(const sdk::Config& c) override {
    name_ = c.name;
    const auto& p = c.params;
    pcltrack::Options o;
    o.particles = static_cast<int>(p.get_int("particles"));
    o.max_particles = static_cast<int>(p.get_int("max_particles"));
    o.step_covariance = six(p.get_list("step_covariance"));
    o.initial_noise_covariance = six(p.get_list("initial_noise_covariance"));
    o.initial_noise_mean = six(p.get_list("initial_noise_mean"));
    o.bin_size = six(p.get_list("bin_size"));
    for (double v : o.step_covariance)
      if (v < 0) throw std::invalid_argument(c.name + ".step_covariance: variances must be >= 0");
    for (double v : o.bin_size)
      if (v <= 0) throw std::invalid_argument(c.name + ".bin_size: sizes must be > 0");
    o.epsilon = p.get_double("epsilon");
    o.delta = p.get_double("delta");
    o.coherence_distance = p.get_double("coherence_distance");
    o.distance_weight = p.get_double("distance_weight");
    o.hsv_weight = p.get_double("hsv_weight");
    o.use_normal = p.get_bool("use_normal");
    o.search = p.get_string("search");
    o.octree_resolution = p.get_double("octree_resolution");
    o.threads = static_cast<int>(p.get_int("threads"));
    o.iterations = static_cast<int>(p.get_int("iterations"));
    o.resample_likelihood_thr = p.get_double("resample_likelihood_thr");
    o.reference_leaf = p.get_double("reference_leaf");
    start_ = std::make_unique<filter::StartPose>(p, name_, c.log);
    tracker_ = std::make_unique<pcltrack::Tracker>(o);
  }

  bool process(sdk::FrameIO& io) override {
    auto model = io.input<sdk::ObjectModel>("model");
    if (model && model.get() != model_seen_) {
      tracker_->set_reference(model->surface);
      model_seen_ = model.get();
    }
    if (!model_seen_)
      throw std::runtime_error(name_ + ": no object model on input 'model' at frame " +
                               std::to_string(io.index));
    if (!tracker_->initialized()) {
      const std::optional<sdk::Pose> start = start_->at(io);
      if (!start) return true;
      tracker_->initialize(*start);
    }
    auto cloud = io.input<sdk::PointCloud>("cloud");
    sdk::PointCloud empty;
    const pcltrack::Result r = tracker_->track(cloud ? *cloud : empty);
    sdk::Estimate e;
    e.index = io.index;
    e.stamp = io.stamp;
    e.world_from_object = r.world_from_object;
    e.particles = r.particles;
    e.effective_sample_size = r.effective_sample_size;
    e.best_likelihood = r.best_weight;
    e.free_dof = 6;
    e.state = sdk::TrackState::Tracking;
    ++frames_;
    kmin_ = std::min(kmin_, e.particles);
    kmax_ = std::max(kmax_, e.particles);
    ksum_ += e.particles;
    io.output<sdk::Estimate>("estimate", std::move(e));
    return true;
  }

  void finish(sdk::Report& r) override {
    r.set("frames", frames_);
    r.set("reference_points", static_cast<double>(tracker_ ? tracker_->reference_size() : 0));
    if (frames_ == 0) return;
    r.set("particles.min", kmin_);
    r.set("particles.avg", ksum_ / frames_);
    r.set("particles.max", kmax_);
  }

 private:
  std::string name_;
  std::unique_ptr<filter::StartPose> start_;
  std::unique_ptr<pcltrack::Tracker> tracker_;
  const sdk::ObjectModel* model_seen_ = nullptr;
  double frames_ = 0, ksum_ = 0;
  int kmin_ = 1 << 30, kmax_ = 0;
};

}  // namespace

TPSC_PLUGIN("tpsc_pcl_tracker", "0.1.0", registry) { registry.add(PclTrackerNode::info()); }
