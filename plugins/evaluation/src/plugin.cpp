// Plugin `tpsc_evaluation`: sink `tpsc.sink.evaluation` (method.md §9). Writes the estimated and
// true trajectories (TUM), per-frame errors and plots under <out>/<node name>/, and reports the
// metrics.
#include <sys/stat.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tpsc/evaluation/plot.h"
#include "tpsc/evaluation/score.h"
#include "tpsc/sdk/sdk.h"
#include "tpsc/sdk/stream_stats.h"

namespace {

using namespace tpsc;
using Clock = std::chrono::steady_clock;

struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f) std::fclose(f);
  }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

bool make_dirs(const std::string& path) {
  std::string cur;
  for (std::size_t i = 0; i <= path.size(); ++i) {
    if (i == path.size() || path[i] == '/') {
      if (!cur.empty()) {
        struct stat st;
        if (stat(cur.c_str(), &st) != 0 && mkdir(cur.c_str(), 0755) != 0) return false;
      }
    }
    if (i < path.size()) cur += path[i];
  }
  return true;
}

// roll pitch yaw of R = Rz(yaw) Ry(pitch) Rx(roll), radians.
Eigen::Vector3d rpy(const sdk::Pose& p) {
  const Eigen::Matrix3d R =
      Eigen::Quaterniond(p.q[3], p.q[0], p.q[1], p.q[2]).normalized().toRotationMatrix();
  return Eigen::Vector3d(std::atan2(R(2, 1), R(2, 2)), std::asin(std::clamp(-R(2, 0), -1.0, 1.0)),
                         std::atan2(R(1, 0), R(0, 0)));
}

double unwrap(double prev, double v) {
  while (v - prev > M_PI) v -= 2 * M_PI;
  while (v - prev < -M_PI) v += 2 * M_PI;
  return v;
}

// `folder` is a relative path below --out: no absolute path, no "..", no empty or "." part, so
// a sink never writes outside the run's directory.
void check_folder(const sdk::Params& p) {
  const std::string& f = p.get_string("folder");
  if (f.empty()) return;
  auto bad = [&](const std::string& why) {
    throw sdk::ParamError({"folder"}, "folder '" + f + "': " + why);
  };
  if (f.front() == '/') bad("must be relative to --out");
  for (char c : f)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.' ||
          c == '/'))
      bad("letters, digits, _ - . and / only");
  std::size_t a = 0;
  while (a <= f.size()) {
    const std::size_t b = std::min(f.find('/', a), f.size());
    const std::string part = f.substr(a, b - a);
    if (part.empty() || part == "." || part == "..") bad("empty, '.' or '..' part");
    a = b + 1;
  }
}

class EvaluationNode : public sdk::Node {
 public:
  void configure(const sdk::Config& config) override {
    name_ = config.name;
    log_ = config.log;
    plots_ = config.params.get_bool("plots");
    if (config.out_dir.empty()) return;
    const std::string& folder = config.params.get_string("folder");
    folder_ = folder.empty() ? name_ : folder;
    dir_ = config.out_dir + "/" + folder_;
    if (!make_dirs(dir_)) throw std::runtime_error(name_ + ": cannot create directory " + dir_);
    traj_.reset(std::fopen((dir_ + "/trajectory.txt").c_str(), "w"));
    gtf_.reset(std::fopen((dir_ + "/groundtruth.txt").c_str(), "w"));
    csv_.reset(std::fopen((dir_ + "/errors.csv").c_str(), "w"));
    if (!traj_ || !gtf_ || !csv_) throw std::runtime_error(name_ + ": cannot write in " + dir_);
    if (plots_) {
      plot_file_.reset(std::fopen(plot_data_path().c_str(), "w"));
      if (plot_file_)
        std::fputs(
            "# t est_x est_y est_z gt_x gt_y gt_z est_roll est_pitch est_yaw gt_roll "
            "gt_pitch gt_yaw err_mm err_deg\n",
            plot_file_.get());
    }
    std::fputs("# t tx ty tz qx qy qz qw (estimate, world_from_object)\n", traj_.get());
    std::fputs("# t tx ty tz qx qy qz qw (ground truth, world_from_object)\n", gtf_.get());
    std::fputs(
        "frame,stamp,ex_mm,ey_mm,ez_mm,eroll_deg,epitch_deg,eyaw_deg,esym_deg,et_mm,er_deg,"
        "tracked,state,particles,ess,best_likelihood,color_weight,free_dof\n",
        csv_.get());
  }

  bool process(sdk::FrameIO& io) override {
    const auto now = Clock::now();
    if (have_last_) frame_ms_.add(std::chrono::duration<double, std::milli>(now - last_).count());
    last_ = now;
    have_last_ = true;

    auto model = io.input<sdk::ObjectModel>("model");
    if (model && model.get() != model_seen_) {
      model_seen_ = model.get();
      sym_.rotation_axes = model->symmetry_rotation_axes;
      sym_.translation_axes = model->symmetry_translation_axes;
    }
    auto est = io.input<sdk::Estimate>("estimate");
    // A pose with NaN/inf is no pose: never written to trajectory.txt nor scored (the host drops
    // such estimates already; this keeps the sink safe in any other host). Counted.
    if (est && !sdk::is_finite(est->world_from_object)) {
      ++nonfinite_;
      est.reset();
    }
    auto gt = io.input<sdk::GroundTruth>("groundtruth");
    const bool gt_ok = gt && gt->valid;
    if (est) {
      ++estimates_;
      kmin_ = std::min(kmin_, est->particles);
      kmax_ = std::max(kmax_, est->particles);
      ksum_ += est->particles;
      fmin_ = std::min(fmin_, est->free_dof);
      fmax_ = std::max(fmax_, est->free_dof);
      fsum_ += est->free_dof;
      ++states_[static_cast<int>(est->state)];
      cmin_ = std::min(cmin_, est->color_weight);
      cmax_ = std::max(cmax_, est->color_weight);
      if (!est->constraints.empty()) ++constrained_frames_;
      for (const auto& c : est->constraints) ++constraint_frames_[c];
      if (traj_) eval::write_tum_line(traj_.get(), est->stamp, est->world_from_object);
    }
    if (gt_ok && gtf_) eval::write_tum_line(gtf_.get(), gt->stamp, gt->world_from_object);
    if (est && gt_ok) {
      const eval::FrameError fe =
          eval::frame_error(gt->world_from_object, est->world_from_object, sym_, est->stamp);
      summary_.add(fe);
      PlotRow row;
      row.stamp = est->stamp;
      row.est_t = est->world_from_object.t;
      row.gt_t = gt->world_from_object.t;
      row.est_r = rpy(est->world_from_object);
      row.gt_r = rpy(gt->world_from_object);
      if (have_last_row_) {
        for (int k = 0; k < 3; ++k) {
          row.est_r[k] = unwrap(last_row_.est_r[k], row.est_r[k]);
          row.gt_r[k] = unwrap(last_row_.gt_r[k], row.gt_r[k]);
        }
      }
      row.et_mm = fe.t_norm * 1e3;
      row.er_deg = fe.r_angle * 180 / M_PI;
      write_plot_row(row);
      if (csv_) {
        const double d = 180 / M_PI;
        std::fprintf(csv_.get(),
                     "%d,%.6f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%d,%s,%d,%.3f,%.6g,%.4f,"
                     "%d\n",
                     io.index, est->stamp, fe.t[0] * 1e3, fe.t[1] * 1e3, fe.t[2] * 1e3, fe.r[0] * d,
                     fe.r[1] * d, fe.r[2] * d, fe.sym_r * d, fe.t_norm * 1e3, fe.r_angle * d,
                     fe.tracked ? 1 : 0, sdk::to_string(est->state), est->particles,
                     est->effective_sample_size, est->best_likelihood, est->color_weight,
                     est->free_dof);
      }
    } else if (est && !gt_ok) {
      ++no_gt_;
    }
    // Flushed every frame: the files are complete up to the last frame whatever happens later.
    for (std::FILE* f : {traj_.get(), gtf_.get(), csv_.get()})
      if (f) std::fflush(f);
    return true;
  }

  void finish(sdk::Report& r) override {
    traj_.reset();
    gtf_.reset();
    csv_.reset();
    plot_file_.reset();
    const eval::Summary s = summary_.summary();
    r.set("frames", s.frames);
    r.set("estimates", estimates_);
    r.set("rms_mm.x", s.rms_mm[0]);
    r.set("rms_mm.y", s.rms_mm[1]);
    r.set("rms_mm.z", s.rms_mm[2]);
    r.set("rms_deg.roll", s.rms_deg[0]);
    r.set("rms_deg.pitch", s.rms_deg[1]);
    r.set("rms_deg.yaw", s.rms_deg[2]);
    r.set("rms_deg_symmetry", s.rms_deg_symmetry);
    if (!sym_.translation_axes.empty()) r.set("rms_mm_symmetry", s.rms_mm_symmetry);
    r.set("mean_mm", s.mean_t_mm);
    r.set("max_mm", s.max_t_mm);
    r.set("mean_deg", s.mean_r_deg);
    r.set("max_deg", s.max_r_deg);
    r.set("tracked_fraction", s.tracked_fraction);
    if (estimates_ > 0) {
      r.set("particles.min", kmin_);
      r.set("particles.avg", ksum_ / estimates_);
      r.set("particles.max", kmax_);
      r.set("free_dof.min", fmin_);
      r.set("free_dof.avg", fsum_ / estimates_);
      r.set("free_dof.max", fmax_);
      r.set("color_weight.min", cmin_);
      r.set("color_weight.max", cmax_);
    }
    r.set("states.tracking", states_[0]);
    r.set("states.degraded", states_[1]);
    r.set("states.lost", states_[2]);
    r.set("ms_per_frame.median", frame_ms_.median());
    r.set("ms_per_frame.mean", frame_ms_.mean());
    nlohmann::ordered_json constraints;
    constraints["constrained_frames"] = constrained_frames_;
    constraints["frames_active"] = nlohmann::ordered_json::object();
    for (const auto& [name, n] : constraint_frames_) constraints["frames_active"][name] = n;
    // Invalid UTF-8 in a constraint label becomes U+FFFD rather than an exception at the run's end.
    r.set_json("constraints",
               constraints.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
    if (no_gt_ > 0) r.set("frames_without_groundtruth", no_gt_);
    if (nonfinite_ > 0) r.set("nonfinite_estimates", nonfinite_);
    if (plot_rows_ > 0) plot();
    if (s.frames > 0) {
      char line[200];
      std::snprintf(line, sizeof line,
                    "%d frames, RMS x/y/z %.2f/%.2f/%.2f mm, roll/pitch/yaw %.2f/%.2f/%.2f deg, "
                    "%.0f %% tracked",
                    s.frames, s.rms_mm[0], s.rms_mm[1], s.rms_mm[2], s.rms_deg[0], s.rms_deg[1],
                    s.rms_deg[2], 100.0 * s.tracked_fraction);
      r.set("summary", std::string(line) + (dir_.empty() ? "" : " -> " + dir_));
    }
    if (!dir_.empty()) {
      r.set("folder", folder_);  // where the files are, below --out (tpsc report reads them)
      write_metrics(r);
    }
  }

 private:
  struct PlotRow {
    double stamp;
    sdk::Vec3 est_t, gt_t;
    Eigen::Vector3d est_r, gt_r;
    double et_mm, er_deg;
  };

  // The plot's rows go to plot_data.txt as they come (a run of any length holds only the last
  // one, for unwrapping the angles); finish() draws them.
  void write_plot_row(const PlotRow& w) {
    last_row_ = w;
    have_last_row_ = true;
    if (!plot_file_) return;
    ++plot_rows_;
    const double d = 180 / M_PI;
    std::fprintf(plot_file_.get(),
                 "%.6f %.6f %.6f %.6f %.6f %.6f %.6f %.4f %.4f %.4f %.4f %.4f %.4f %.4f %.4f\n",
                 w.stamp, w.est_t[0], w.est_t[1], w.est_t[2], w.gt_t[0], w.gt_t[1], w.gt_t[2],
                 w.est_r[0] * d, w.est_r[1] * d, w.est_r[2] * d, w.gt_r[0] * d, w.gt_r[1] * d,
                 w.gt_r[2] * d, w.et_mm, w.er_deg);
  }
  std::string plot_data_path() const { return dir_ + "/plot_data.txt"; }

  // The sink's own entries as <dir>/metrics.json (dotted keys nested, as in the run's
  // metrics.json), so that each object of a multi-object run has its numbers beside its files.
  void write_metrics(const sdk::Report& r) const {
    nlohmann::ordered_json j = nlohmann::ordered_json::object();
    for (const auto& [key, raw] : r.entries()) {
      nlohmann::ordered_json* node = &j;
      std::size_t a = 0, dot;
      while ((dot = key.find('.', a)) != std::string::npos) {
        node = &(*node)[key.substr(a, dot - a)];
        a = dot + 1;
      }
      (*node)[key.substr(a)] = nlohmann::ordered_json::parse(raw, nullptr, false);
    }
    File f(std::fopen((dir_ + "/metrics.json").c_str(), "w"));
    if (!f) {
      log_(sdk::LogLevel::Warn, name_ + ": cannot write " + dir_ + "/metrics.json");
      return;
    }
    const std::string text = j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
    std::fputs(text.c_str(), f.get());
  }

  void plot() {
    const std::string data = plot_data_path();
    const std::string q = eval::gp_quote(data);
    std::string s = "set terminal pngcairo size 1500,800 font ',10'\nset output " +
                    eval::gp_quote(dir_ + "/trajectory.png") + "\nset multiplot layout 2,3 title " +
                    eval::gp_quote(name_ + ": estimated vs true") +
                    "\nset key top left\nset grid\nset xlabel 't [s]'\n";
    const char* axes[6] = {"x [m]", "y [m]", "z [m]", "roll [deg]", "pitch [deg]", "yaw [deg]"};
    const int est_col[6] = {2, 3, 4, 8, 9, 10}, gt_col[6] = {5, 6, 7, 11, 12, 13};
    for (int i = 0; i < 6; ++i)
      s += "set ylabel '" + std::string(axes[i]) + "'\nplot " + q +
           " u 1:" + std::to_string(gt_col[i]) + " w l lw 2 lc rgb '#303030' t 'true', " + q +
           " u 1:" + std::to_string(est_col[i]) + " w l lw 1.5 lc rgb '#d62728' t 'estimate'\n";
    s += "unset multiplot\nset terminal pngcairo size 1200,500 font ',10'\nset output " +
         eval::gp_quote(dir_ + "/error.png") + "\nset multiplot layout 1,2 title " +
         eval::gp_quote(name_ + ": error over time") +
         "\nset ylabel 'translation error [mm]'\nplot " + q +
         " u 1:14 w l lw 1.5 lc rgb '#1f77b4' t '|t_{est} - t_{gt}|'\n" +
         "set ylabel 'rotation error [deg]'\nplot " + q +
         " u 1:15 w l lw 1.5 lc rgb '#ff7f0e' t 'angle(R_{gt}^T R_{est})'\nunset multiplot\n";
    std::string err;
    if (!eval::run_gnuplot(s, &err)) {
      static bool warned = false;
      if (!warned) log_(sdk::LogLevel::Warn, name_ + ": " + err);
      warned = true;
    }
  }

  std::string name_, folder_, dir_;
  std::function<void(sdk::LogLevel, const std::string&)> log_;
  bool plots_ = true;
  File traj_, gtf_, csv_;
  const sdk::ObjectModel* model_seen_ = nullptr;
  eval::Symmetry sym_;
  eval::SummaryAccumulator summary_;
  PlotRow last_row_{};
  bool have_last_row_ = false;
  long plot_rows_ = 0;  // rows in plot_data.txt
  File plot_file_;
  sdk::StreamStats frame_ms_;
  Clock::time_point last_;
  bool have_last_ = false;
  int estimates_ = 0, no_gt_ = 0, nonfinite_ = 0;
  int kmin_ = std::numeric_limits<int>::max(), kmax_ = 0;
  double ksum_ = 0;
  int fmin_ = 6, fmax_ = 0;
  double fsum_ = 0;
  double cmin_ = 1, cmax_ = 0;
  int states_[3] = {0, 0, 0};
  int constrained_frames_ = 0;
  std::map<std::string, int> constraint_frames_;
};

}  // namespace

TPSC_PLUGIN("tpsc_evaluation", "0.1.0", registry) {
  sdk::ComponentInfo info;
  info.type = "tpsc.sink.evaluation";
  info.kind = sdk::ComponentKind::Sink;
  info.description =
      "Scores estimates against ground truth (RMS per axis, tracked fraction, symmetry-aware), "
      "writes TUM trajectories, errors.csv and gnuplot plots under <out>/<folder>/ (default: "
      "the node's name)";
  info.params = {
      sdk::ParamSpec::boolean("plots", true, "draw trajectory.png and error.png with gnuplot"),
      sdk::ParamSpec::string("folder", "",
                             "where the files go, relative to --out (e.g. evaluation/box for "
                             "one object of several); empty: the node's name"),
  };
  info.check = check_folder;
  info.inputs = {
      sdk::port<sdk::Estimate>("estimate", "filter output"),
      sdk::port<sdk::GroundTruth>("groundtruth", "true pose of the frame"),
      sdk::port<sdk::ObjectModel>("model", "for the symmetry axes", true),
  };
  info.outputs = {};
  info.factory = sdk::make_component<EvaluationNode>;
  registry.add(std::move(info));
}
