// Plugin tpsc_constraints: node tpsc.constraint_solver.psc (association + exact solver).
#include "tpsc/sdk/plugin.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "tpsc/constraints/association.h"
#include "tpsc/constraints/solver.h"

namespace {

using tpsc::sdk::ComponentInfo;
using tpsc::sdk::ComponentKind;
using tpsc::sdk::ConstraintSet;
using tpsc::sdk::FrameIO;
using tpsc::sdk::ParamSpec;
using tpsc::sdk::port;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

class ConstraintSolverNode final : public tpsc::sdk::Node {
 public:
  void configure(const tpsc::sdk::Config& c) override {
    const auto& p = c.params;
    assoc_.max_angle = p.get_double("max_angle_deg") * kDeg;
    assoc_.max_distance = p.get_double("max_distance");
    assoc_.extent_margin = p.get_double("extent_margin");
    assoc_.radius_tolerance = p.get_double("radius_tolerance");
    assoc_.match_planes = p.get_bool("match_planes");
    assoc_.match_cylinders = p.get_bool("match_cylinders");
    assoc_.match_spheres = p.get_bool("match_spheres");
    assoc_.environment = p.get_bool("environment");
    solver_.parallel_angle = p.get_double("parallel_angle_deg") * kDeg;
    solver_.max_pair_residual = p.get_double("max_pair_residual_deg") * kDeg;
    solver_.rank_tolerance = p.get_double("rank_tolerance");
    solver_.sigma_t_min = p.get_double("sigma_t_min");
    solver_.sigma_r_min = p.get_double("sigma_r_min_deg") * kDeg;
    solver_.sigma_scale = p.get_double("sigma_scale");
    use_symmetry_ = p.get_bool("symmetry");
    log_ = c.log;
  }

  bool process(FrameIO& io) override {
    const auto t0 = std::chrono::steady_clock::now();
    auto prims = io.input<tpsc::sdk::PrimitiveSet>("primitives");
    auto model = io.input<tpsc::sdk::ObjectModel>("model");
    auto est = io.input<tpsc::sdk::Estimate>("estimate");
    ConstraintSet out;
    out.index = io.index;
    out.stamp = io.stamp;
    ++frames_;
    if (model && est && est->state != tpsc::sdk::TrackState::Lost) {
      static const tpsc::sdk::PrimitiveSet kEmpty;
      const auto cs = tpsc::constraints::associate(*model, prims ? *prims : kEmpty,
                                                   est->world_from_object, assoc_);
      tpsc::constraints::SolveInfo info;
      static const std::vector<tpsc::sdk::Vec3> kNone;
      out.subspace = tpsc::constraints::solve(
          cs, &est->world_from_object, use_symmetry_ ? model->symmetry_rotation_axes : kNone,
          use_symmetry_ ? model->symmetry_translation_axes : kNone, solver_, &info);
      out.active = info.active;
      if (info.invalid > 0 && !warned_invalid_) {
        warned_invalid_ = true;
        log_(tpsc::sdk::LogLevel::Warn,
             "frame " + std::to_string(io.index) + ": " + std::to_string(info.invalid) +
                 " invalid constraint(s) dropped (NaN or zero direction)");
      }
      for (const auto& a : out.active) ++active_counts_[a];
      if (!out.active.empty()) ++constrained_;
    }
    free_dof_sum_ += out.subspace.free_dof();
    min_free_ = std::min(min_free_, out.subspace.free_dof());
    const double us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    us_sum_ += us;
    us_max_ = std::max(us_max_, us);
    io.output<ConstraintSet>("constraints", std::move(out));
    return true;
  }

  void finish(tpsc::sdk::Report& r) override {
    if (frames_ == 0) return;
    r.set("frames", static_cast<double>(frames_));
    r.set("constrained_frames", static_cast<double>(constrained_));
    r.set("free_dof_mean", free_dof_sum_ / static_cast<double>(frames_));
    r.set("free_dof_min", static_cast<double>(min_free_));
    r.set("solve_us_mean", us_sum_ / static_cast<double>(frames_));
    r.set("solve_us_max", us_max_);
    nlohmann::ordered_json active = nlohmann::ordered_json::object();
    for (const auto& [label, frames] : active_counts_) active[label] = frames;
    // Invalid UTF-8 in a constraint label becomes U+FFFD rather than an exception at the run's end.
    r.set_json("active_frames",
               active.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
  }

  static ComponentInfo info() {
    ComponentInfo i;
    i.type = "tpsc.constraint_solver.psc";
    i.kind = ComponentKind::ConstraintSolver;
    i.description =
        "associates the model's primitives (moved by the previous estimate) with the scene's and "
        "the model's environment constraints, and solves their exact combination into the "
        "projection subspace and noise bases the filter uses (method.md §4)";
    i.params = {
        ParamSpec::real("max_angle_deg", 15.0, "association: max angle between directions [deg]")
            .range(0.1, 90.0),
        ParamSpec::real("max_distance", 0.015,
                        "association: max offset along the constrained direction [m]")
            .range(1e-4, 1.0),
        ParamSpec::real("extent_margin", 0.01, "association: slack of the extent overlap [m]")
            .range(0.0, 1.0),
        ParamSpec::real("radius_tolerance", 0.01,
                        "association: cylinder / sphere radius tolerance [m]")
            .range(0.0, 1.0),
        ParamSpec::boolean("match_planes", true, "match the object's faces to scene planes"),
        ParamSpec::boolean("match_cylinders", true, "match the object's cylinders to scene ones"),
        ParamSpec::boolean("match_spheres", true,
                           "match the object's spheres to scene spheres (e.g. from a third-party "
                           "detector): centre on centre"),
        ParamSpec::boolean("environment", true, "apply the model's environment constraints"),
        ParamSpec::boolean("symmetry", true,
                           "move free directions along the model's symmetry axes to the "
                           "controlled block (no particles spent there)"),
        ParamSpec::real("parallel_angle_deg", 5.0,
                        "rows / direction pairs closer than this are duplicates [deg]")
            .range(0.01, 45.0),
        ParamSpec::real("max_pair_residual_deg", 10.0,
                        "a direction pair the fixed rotation cannot meet within this is dropped")
            .range(0.1, 90.0),
        ParamSpec::real("rank_tolerance", 1e-3, "singular values of A below this are zero")
            .range(1e-12, 0.5),
        ParamSpec::real("sigma_t_min", 0.0005, "floor of the controlled translation noise [m]")
            .range(0.0, 1.0),
        ParamSpec::real("sigma_r_min_deg", 0.2, "floor of the controlled rotation noise [deg]")
            .range(0.0, 90.0),
        ParamSpec::real("sigma_scale", 1.0, "multiplies σ_t and σ_R").range(0.0, 100.0),
    };
    i.inputs = {
        port<tpsc::sdk::PrimitiveSet>("primitives", "scene primitives (world frame)"),
        port<tpsc::sdk::ObjectModel>("model", "the tracked object's model"),
        port<tpsc::sdk::Estimate>(
            "estimate", "previous frame's estimate (delay: 1); none → unconstrained", true)};
    i.outputs = {port<ConstraintSet>("constraints", "active constraints and their subspace")};
    i.factory = tpsc::sdk::make_component<ConstraintSolverNode>;
    return i;
  }

 private:
  tpsc::constraints::AssociationOptions assoc_;
  tpsc::constraints::SolverOptions solver_;
  bool use_symmetry_ = true;
  bool warned_invalid_ = false;
  std::function<void(tpsc::sdk::LogLevel, const std::string&)> log_ = [](tpsc::sdk::LogLevel,
                                                                         const std::string&) {};
  std::uint64_t frames_ = 0, constrained_ = 0;
  double free_dof_sum_ = 0, us_sum_ = 0, us_max_ = 0;
  int min_free_ = 6;
  std::map<std::string, std::uint64_t> active_counts_;
};

}  // namespace

TPSC_PLUGIN("tpsc_constraints", "0.1.0", registry) { registry.add(ConstraintSolverNode::info()); }
