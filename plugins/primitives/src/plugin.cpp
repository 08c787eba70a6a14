// Plugin tpsc_primitives: node tpsc.primitive_detector.ransac (planes, cylinders, cached support).
#include "tpsc/sdk/plugin.h"

#include <algorithm>
#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include "tpsc/primitives/detector.h"
#include "tpsc/sdk/region.h"

namespace {

using tpsc::sdk::ComponentInfo;
using tpsc::sdk::ComponentKind;
using tpsc::sdk::FrameIO;
using tpsc::sdk::ParamSpec;
using tpsc::sdk::port;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

class DetectorNode final : public tpsc::sdk::Node {
 public:
  void configure(const tpsc::sdk::Config& c) override {
    const auto& p = c.params;
    tpsc::primitives::DetectorOptions o;
    o.planes = p.get_bool("planes");
    o.cylinders = p.get_bool("cylinders");
    o.method = p.get_string("method");
    if (p.has("radius")) radius_ = p.get_double("radius");
    o.region_radius = radius_.value_or(kDefaultRadius);
    margin_ = p.get_double("margin");
    o.distance_threshold = p.get_double("distance_threshold");
    o.normal_distance_weight = p.get_double("normal_distance_weight");
    o.max_normal_angle = p.get_double("max_normal_angle_deg") * kDeg;
    o.max_iterations = static_cast<int>(p.get_int("max_iterations"));
    o.probability = p.get_double("probability");
    o.early_stop = p.get_bool("early_stop");
    o.refine_iterations = static_cast<int>(p.get_int("refine_iterations"));
    use_model_ = p.get_bool("use_model");
    o.max_primitives = static_cast<int>(p.get_int("max_primitives"));
    o.min_inliers = static_cast<int>(p.get_int("min_inliers"));
    o.max_points = static_cast<int>(p.get_int("max_points"));
    o.sample_radius = p.get_double("sample_radius");
    o.radius_min = p.get_double("radius_min");
    o.radius_max = p.get_double("radius_max");
    o.cylinder_preference = p.get_double("cylinder_preference");
    o.support = p.get_bool("support");
    const auto& up = p.get_list("up");
    o.up = {up[0], up[1], up[2]};
    o.support_max_tilt = p.get_double("support_max_tilt_deg") * kDeg;
    o.support_distance_threshold = p.get_double("support_distance_threshold");
    o.support_min_inliers = static_cast<int>(p.get_int("support_min_inliers"));
    o.support_min_half_extent = p.get_double("support_min_half_extent");
    o.support_clearance = p.get_double("support_clearance");
    o.support_max_points = static_cast<int>(p.get_int("support_max_points"));
    o.support_iterations = static_cast<int>(p.get_int("support_iterations"));
    o.support_refresh = static_cast<int>(p.get_int("support_refresh"));
    o.support_retry = static_cast<int>(p.get_int("support_retry"));
    keep_indices_ = p.get_bool("inlier_indices");
    detector_ = std::make_unique<tpsc::primitives::PrimitiveDetector>(o);
    log_ = c.log;
  }

  bool process(FrameIO& io) override {
    auto cloud = io.input<tpsc::sdk::PointCloud>("cloud");
    auto est = io.input<tpsc::sdk::Estimate>("estimate");
    if (use_model_) detector_->set_model(io.input<tpsc::sdk::ObjectModel>("model").get());
    tpsc::sdk::PrimitiveSet out;
    out.stamp = io.stamp;
    if (cloud) {
      if (!cloud->has_normals() && !warned_normals_) {
        warned_normals_ = true;
        log_(tpsc::sdk::LogLevel::Warn,
             "frame " + std::to_string(io.index) +
                 ": input cloud has no normals; only planes are detected (add tpsc.preprocessor.normals)");
      }
      std::array<double, 3> c{};
      const std::array<double, 3>* centre = nullptr;
      if (est && est->state != tpsc::sdk::TrackState::Lost) {
        const tpsc::sdk::Sphere s = region(io, *est);
        c = s.centre;
        centre = &c;
        detector_->set_region_radius(s.radius);
      }
      out = detector_->detect(*cloud, centre, io.index);
      if (!keep_indices_)
        for (auto& p : out.items) p.inlier_indices.clear();
      const auto& s = detector_->stats();
      ++frames_;
      ms_sum_ += s.ms_total;
      cpu_sum_ += s.cpu_ms_total;
      ms_max_ = std::max(ms_max_, s.ms_total);
      if (!s.support_refreshed) {
        ++steady_frames_;
        steady_ms_sum_ += s.ms_total;
      }
      region_sum_ += s.region_points;
      iter_sum_ += s.iterations;
      prim_sum_ += static_cast<double>(out.items.size());
    }
    io.output<tpsc::sdk::PrimitiveSet>("primitives", std::move(out));
    return true;
  }

  void finish(tpsc::sdk::Report& r) override {
    if (frames_ == 0) return;
    const double n = static_cast<double>(frames_);
    r.set("frames", n);
    r.set("detect_ms_mean", ms_sum_ / n);
    r.set("detect_ms_max", ms_max_);
    r.set("detect_cpu_ms_mean", cpu_sum_ / n);
    if (steady_frames_ > 0)
      r.set("detect_ms_mean_cached_support", steady_ms_sum_ / static_cast<double>(steady_frames_));
    r.set("region_points_mean", region_sum_ / n);
    r.set("ransac_iterations_mean", iter_sum_ / n);
    r.set("primitives_mean", prim_sum_ / n);
    r.set("support", detector_->support() ? "found" : "none");
  }

  static ComponentInfo info() {
    ComponentInfo i;
    i.type = "tpsc.primitive_detector.ransac";
    i.kind = ComponentKind::PrimitiveDetector;
    i.description =
        "detects planes and cylinders (PCL sample consensus with normals, iterative extraction) "
        "with inliers, RMS fitting error and bounded extent, in a region around the predicted "
        "position (with `model`: its bounding sphere + margin); the support plane (largest "
        "near-horizontal plane, \"support\") is cached";
    i.params = {
        ParamSpec::string("method", "fast",
                          "fast (normal-aided RANSAC, own kernels) | pcl "
                          "(pcl::SACSegmentationFromNormals)")
            .one_of({"fast", "pcl"}),
        ParamSpec::boolean("planes", true, "detect planes"),
        ParamSpec::boolean("cylinders", true, "detect cylinders (needs normals)"),
        ParamSpec::real("radius", kDefaultRadius,
                        "region radius around the estimate's origin [m] (0 = all); set, it wins "
                        "over the model's sphere; unset and no model: 0.2")
            .range(0.0, 100.0)
            .no_default(),
        ParamSpec::real("margin", 0.02,
                        "with `model`: the region is the model's bounding sphere placed by the "
                        "estimate and moved on by its motion, radius = bounding radius + margin "
                        "+ the filter's search radius [m]")
            .range(0.0, 10.0),
        ParamSpec::real("distance_threshold", 0.005, "inlier distance [m]").range(1e-4, 0.1),
        ParamSpec::real("normal_distance_weight", 0.1,
                        "weight of the normals' angular distance in PCL's models")
            .range(0.0, 1.0),
        ParamSpec::real("max_normal_angle_deg", 20.0, "inlier normal tolerance [deg]")
            .range(0.1, 90.0),
        ParamSpec::integer("max_iterations", 60, "RANSAC iterations per model").range(1, 100000),
        ParamSpec::real("probability", 0.99, "RANSAC success probability").range(0.5, 0.99999),
        ParamSpec::boolean("early_stop", true,
                           "fast: stop RANSAC at the standard bound log(1-p)/log(1-w^s)"),
        ParamSpec::integer("refine_iterations", 1,
                           "least-squares plane refits (repeated while the inliers grow)")
            .range(1, 100),
        ParamSpec::boolean("use_model", true,
                           "with the model input: search only the primitive kinds it has, at "
                           "most as many as it has"),
        ParamSpec::integer("max_primitives", 6, "object primitives per frame").range(0, 64),
        ParamSpec::integer("min_inliers", 60, "minimum inliers of a primitive").range(3, 1000000),
        ParamSpec::integer("max_points", 500, "RANSAC subsample of the region").range(10, 10000000),
        ParamSpec::real("sample_radius", 0.04,
                        "minimal samples drawn within this radius [m] (0 = anywhere)")
            .range(0.0, 10.0),
        ParamSpec::real("radius_min", 0.01, "minimum cylinder radius [m]").range(1e-4, 10.0),
        ParamSpec::real("radius_max", 0.12, "maximum cylinder radius [m]").range(1e-4, 10.0),
        ParamSpec::real("cylinder_preference", 1.5,
                        "a cylinder must explain this many times the plane's inliers")
            .range(0.0, 100.0),
        ParamSpec::boolean("support", true, "detect and cache the support plane"),
        ParamSpec::list("up", {0.0, 0.0, 1.0},
                        "world up (the support's normal); [0,0,0]: the largest plane")
            .size(3),
        ParamSpec::real("support_max_tilt_deg", 20.0, "support normal within this of up [deg]")
            .range(0.1, 90.0),
        ParamSpec::real("support_distance_threshold", 0.008, "support inlier distance [m]")
            .range(1e-4, 0.2),
        ParamSpec::integer("support_min_inliers", 1500, "minimum inliers of the support")
            .range(3, 100000000),
        ParamSpec::real("support_clearance", 0.01,
                        "the predicted object centre lies at least this above the support [m]")
            .range(-100.0, 100.0),
        ParamSpec::real("support_min_half_extent", 0.1,
                        "minimum half size of the support [m] (smaller: an object face)")
            .range(0.0, 100.0),
        ParamSpec::integer("support_max_points", 1500, "RANSAC subsample for the support")
            .range(10, 100000000),
        ParamSpec::integer("support_refresh", 30,
                           "frames between support refreshes (0: detect once)")
            .range(0, 1000000),
        ParamSpec::integer("support_iterations", 50, "RANSAC iterations for the support")
            .range(1, 100000),
        ParamSpec::integer("support_retry", 5, "frames between searches while none is cached")
            .range(1, 1000000),
        ParamSpec::boolean("inlier_indices", false, "output the inlier indices of each primitive"),
    };
    i.inputs = {port<tpsc::sdk::PointCloud>("cloud", "world-frame cloud with normals"),
                port<tpsc::sdk::Estimate>(
                    "estimate", "previous frame's estimate (delay: 1): the region's centre", true),
                port<tpsc::sdk::ObjectModel>("model",
                                             "the tracked object: its bounding sphere is the "
                                             "region; limits the primitive kinds searched for",
                                             true)};
    i.outputs = {
        port<tpsc::sdk::PrimitiveSet>("primitives", "support first, then planes, cylinders")};
    i.factory = tpsc::sdk::make_component<DetectorNode>;
    i.check = [](const tpsc::sdk::Params& p) {
      if (p.get_double("radius_min") >= p.get_double("radius_max"))
        throw tpsc::sdk::ParamError({"radius_min", "radius_max"},
                                    "radius_min must be below radius_max");
    };
    return i;
  }

 private:
  static constexpr double kDefaultRadius = 0.2;

  // The region around the previous estimate: with a model its bounding sphere (predicted to this
  // frame, + margin + search radius); without one, or with an explicit radius, that radius
  // (default 0.2) around the estimate's origin.
  tpsc::sdk::Sphere region(const FrameIO& io, const tpsc::sdk::Estimate& est) {
    auto model = io.input<tpsc::sdk::ObjectModel>("model");
    tpsc::sdk::Sphere s{est.world_from_object.t, kDefaultRadius};
    if (model && !radius_) {
      if (model != sphere_model_) {
        sphere_model_ = model;
        model_sphere_ = tpsc::sdk::bounding_sphere(*model);
      }
      s = tpsc::sdk::predicted_region(model_sphere_, est, io.stamp, margin_);
    } else if (radius_) {
      s.radius = *radius_;
    }
    return s;
  }

  std::optional<double> radius_;
  double margin_ = 0.02;
  std::shared_ptr<const tpsc::sdk::ObjectModel> sphere_model_;  // model_sphere_ is its sphere
  tpsc::sdk::Sphere model_sphere_;
  std::unique_ptr<tpsc::primitives::PrimitiveDetector> detector_;
  bool keep_indices_ = false, warned_normals_ = false, use_model_ = true;
  std::function<void(tpsc::sdk::LogLevel, const std::string&)> log_ = [](tpsc::sdk::LogLevel,
                                                                         const std::string&) {};
  std::uint64_t frames_ = 0, steady_frames_ = 0;
  double ms_sum_ = 0, cpu_sum_ = 0, ms_max_ = 0, steady_ms_sum_ = 0, region_sum_ = 0, prim_sum_ = 0,
         iter_sum_ = 0;
};

}  // namespace

TPSC_PLUGIN("tpsc_primitives", "0.1.0", registry) { registry.add(DetectorNode::info()); }
