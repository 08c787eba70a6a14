// FeatureDetector (detector.h): parameters, candidates, verification.
#include "tpsc/features/detector.h"

#include <chrono>
#include <stdexcept>
#include <string>

namespace tpsc::features {

using sdk::ParamSpec;

std::vector<ParamSpec> detector_params() {
  const Options d;
  return {
      ParamSpec::real("leaf", d.leaf, "voxel size of scene and model [m]").range(1e-4, 0.2),
      ParamSpec::real("normal_radius", 0.0,
                      "PCA radius where the scene has no normals [m] (0: 2 leaf)")
          .range(0, 1),
      ParamSpec::real("feature_radius", 0.0, "FPFH radius [m] (0: 5 leaf)").range(0, 1),
      ParamSpec::integer("max_iterations", d.max_iterations,
                         "SampleConsensusPrerejective iterations per run")
          .at_least(1),
      ParamSpec::integer("correspondences", d.correspondences,
                         "nearest model features a correspondence is drawn from")
          .range(1, 50),
      ParamSpec::real("similarity", d.similarity,
                      "edge-length similarity threshold of the sampled triangles")
          .range(0, 0.999),
      ParamSpec::real("inlier_fraction", d.inlier_fraction,
                      "share of a cluster's points within max_correspondence for a candidate")
          .range(0.001, 1),
      ParamSpec::real("max_correspondence", 0.0, "RANSAC inlier distance [m] (0: 1.5 leaf)")
          .range(0, 1),
      ParamSpec::integer("restarts", d.restarts,
                         "RANSAC runs per cluster (seeds from the run's seed)")
          .range(1, 100),
      ParamSpec::boolean(
          "remove_support", d.remove_support,
          "drop the support plane (the 'support' primitive, else the dominant plane) "
          "and what lies behind it"),
      ParamSpec::real("support_distance", 0.0, "plane band removed [m] (0: 1.5 leaf)")
          .range(0, 0.2),
      ParamSpec::real("cluster_tolerance", 0.0, "Euclidean cluster gap [m] (0: 2 leaf)")
          .range(0, 0.5),
      ParamSpec::real("max_cluster_extent", d.max_cluster_extent,
                      "clusters wider than this many model diameters are skipped")
          .at_least(1),
      ParamSpec::integer("max_clusters", d.max_clusters, "the largest clusters searched")
          .at_least(1),
      ParamSpec::real("min_score", 0.6, "hypotheses with a lower verifier score are dropped")
          .range(0, 1),
      ParamSpec::real("inlier_radius", 0.01,
                      "verifier: a model point matches a scene point this close [m]")
          .range(1e-4, 0.2),
      ParamSpec::integer("refine_iterations", 10, "verifier: point-to-plane ICP iterations")
          .range(0, 200),
      ParamSpec::integer("threads", 0, "OpenMP threads for normals and FPFH (0: all)").at_least(0),
  };
}

namespace {
double real(const sdk::Params& p, const char* k, double def) {
  return p.has(k) ? p.get_double(k) : def;
}
int integer(const sdk::Params& p, const char* k, int def) {
  if (!p.has(k)) return def;
  const std::int64_t v = p.get_int(k);
  if (v < -1000000000 || v > 1000000000)
    throw std::invalid_argument(std::string("tpsc.pose_detector.features: ") + k + " out of range");
  return static_cast<int>(v);
}
}  // namespace

void FeatureDetector::configure(const sdk::Config& config) {
  const auto& p = config.params;
  Options o;
  o.leaf = real(p, "leaf", o.leaf);
  o.normal_radius = real(p, "normal_radius", o.normal_radius);
  o.feature_radius = real(p, "feature_radius", o.feature_radius);
  o.max_iterations = integer(p, "max_iterations", o.max_iterations);
  o.correspondences = integer(p, "correspondences", o.correspondences);
  o.similarity = real(p, "similarity", o.similarity);
  o.inlier_fraction = real(p, "inlier_fraction", o.inlier_fraction);
  o.max_correspondence = real(p, "max_correspondence", o.max_correspondence);
  o.restarts = integer(p, "restarts", o.restarts);
  if (p.has("remove_support")) o.remove_support = p.get_bool("remove_support");
  o.support_distance = real(p, "support_distance", o.support_distance);
  o.cluster_tolerance = real(p, "cluster_tolerance", o.cluster_tolerance);
  o.max_cluster_extent = real(p, "max_cluster_extent", o.max_cluster_extent);
  o.max_clusters = integer(p, "max_clusters", o.max_clusters);
  o.threads = integer(p, "threads", o.threads);
  o.seed = config.seed;
  validate(o);
  const double min_score = real(p, "min_score", 0.6);
  if (!(min_score >= 0.0 && min_score <= 1.0))
    throw std::invalid_argument("tpsc.pose_detector.features: min_score must lie in [0, 1]");
  detection::VerifyOptions v;
  v.inlier_radius = real(p, "inlier_radius", v.inlier_radius);
  v.refine_iterations = integer(p, "refine_iterations", v.refine_iterations);
  if (!(v.inlier_radius > 0.0 && v.inlier_radius <= 0.2))
    throw std::invalid_argument(
        "tpsc.pose_detector.features: inlier_radius must lie in (0, 0.2] m");
  if (v.refine_iterations < 0)
    throw std::invalid_argument("tpsc.pose_detector.features: refine_iterations must be >= 0");
  options_ = o;
  min_score_ = min_score;
  verify_options_ = v;
  matcher_ = std::make_unique<Matcher>(options_);
  verifier_ = std::make_unique<detection::Verifier>(verify_options_);
  model_set_ = false;
}

void FeatureDetector::ensure() {
  if (!matcher_) matcher_ = std::make_unique<Matcher>(options_);
  if (!verifier_) verifier_ = std::make_unique<detection::Verifier>(verify_options_);
}

void FeatureDetector::set_model(const sdk::ObjectModel& model) {
  ensure();
  model_set_ = false;
  matcher_->set_model(model);
  verifier_->set_model(model);
  model_set_ = true;
}

const Timing& FeatureDetector::last_timing() const {
  static const Timing none;
  return matcher_ ? matcher_->last_timing() : none;
}

std::vector<sdk::PoseHypothesis> FeatureDetector::detect(const sdk::PointCloud& scene,
                                                         const sdk::PrimitiveSet* primitives,
                                                         int top_k) {
  if (!model_set_)
    throw std::runtime_error("tpsc.pose_detector.features: detect() before set_model()");
  verify_ms_ = 0;
  candidates_ = 0;
  if (scene.empty() || top_k <= 0) return {};
  const auto t0 = std::chrono::steady_clock::now();
  sdk::PointCloud prepared;
  const std::vector<Candidate> cands = matcher_->candidates(scene, primitives, &prepared);
  candidates_ = cands.size();
  std::vector<sdk::PoseHypothesis> out;
  if (!cands.empty()) {
    const auto t1 = std::chrono::steady_clock::now();
    verifier_->set_scene(prepared);
    std::vector<sdk::PoseHypothesis> hyps;
    hyps.reserve(cands.size());
    for (const auto& c : cands) {
      sdk::PoseHypothesis h;
      h.world_from_object = c.world_from_object;
      h.cue = c.cue;
      hyps.push_back(h);
    }
    for (auto& h : verifier_->rank(std::move(hyps), top_k))
      if (h.score >= min_score_) out.push_back(std::move(h));
    verify_ms_ =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
  }
  ++calls_;
  if (!out.empty()) ++found_;
  total_ms_ +=
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

void FeatureDetector::finish(sdk::Report& report) {
  report.set("calls", static_cast<double>(calls_));
  report.set("found", static_cast<double>(found_));
  report.set("mean_ms", calls_ ? total_ms_ / calls_ : 0.0);
}

}  // namespace tpsc::features
