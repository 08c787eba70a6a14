// tpsc compare --sequence DIR [--model M.yaml] [--particles N] [--frames N] [--out DIR]
// Runs TPSC (pipelines/pcd_sequence.yaml) and PCL's tracker (pipelines/pcl_baseline.yaml) on the
// same recorded sequence and prints ms/frame and RMS errors of both, and their ratios.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>

#include "common.h"
#include "run_util.h"

namespace {
namespace fs = std::filesystem;

struct CompareArgs {
  std::string sequence, path, cameras, groundtruth, model, out;
  std::string tpsc_pipeline, pcl_pipeline;
  int particles = 300;
  int frames = -1;
  int repeat = 1;
  std::vector<std::string> sets_tpsc, sets_pcl;
  bool json = false;
};

using Outcome = tpsc::cli::RunOutcome;
using tpsc::cli::find_pipeline;
using tpsc::cli::run_one;

// Per-field median over repeated runs (timings are noisy on a shared machine; TPSC's RMS is the
// same in every run, the seed being fixed; PCL's is not).
Outcome median_of(std::vector<Outcome> v) {
  auto med = [&](auto get) {
    std::vector<double> x;
    for (auto& o : v) x.push_back(get(o));
    std::sort(x.begin(), x.end());
    return x.size() % 2 ? x[x.size() / 2] : 0.5 * (x[x.size() / 2 - 1] + x[x.size() / 2]);
  };
  Outcome m = v.front();
  m.filter_ms = med([](const Outcome& o) { return o.filter_ms; });
  m.chain_ms = med([](const Outcome& o) { return o.chain_ms; });
  m.source_ms = med([](const Outcome& o) { return o.source_ms; });
  m.wall_ms = med([](const Outcome& o) { return o.wall_ms; });
  m.stages_ms = med([](const Outcome& o) { return o.stages_ms; });
  // PCL's tracker draws its own random numbers (and OpenMP reorders them): its RMS varies.
  for (int k = 0; k < 3; ++k) {
    m.rms_mm[k] = med([k](const Outcome& o) { return o.rms_mm[k]; });
    m.rms_deg[k] = med([k](const Outcome& o) { return o.rms_deg[k]; });
  }
  m.sym_deg = med([](const Outcome& o) { return o.sym_deg; });
  m.tracked = med([](const Outcome& o) { return o.tracked; });
  return m;
}

tpsc::cli::CommandRegistrar reg("compare", [](CLI::App& app, int& rc) {
  auto a = std::make_shared<CompareArgs>();
  auto* sub = app.add_subcommand(
      "compare",
      "Run TPSC and PCL's tracker on the same recorded sequence; print ms/frame, RMS and ratios");
  sub->add_option("--sequence", a->sequence,
                  "A `tpsc make-sequence` directory (cameras.yaml, groundtruth.txt, model.yaml)");
  sub->add_option("--path", a->path, "Frames directory or list file (instead of --sequence)");
  sub->add_option("--cameras", a->cameras, "Cameras file (default: <sequence>/cameras.yaml)");
  sub->add_option("--groundtruth", a->groundtruth,
                  "Ground truth (default: <sequence>/groundtruth.txt)");
  sub->add_option("--model", a->model, "Model file (default: <sequence>/model.yaml)");
  sub->add_option("--particles", a->particles,
                  "Maximum particle count of both trackers (default 300)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--frames", a->frames, "Stop after N frames");
  sub->add_option("--repeat", a->repeat,
                  "Run both N times, alternating, and report the median timings (default 1)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--out", a->out, "Output directory (tpsc/ and pcl/ run folders)");
  sub->add_option("--tpsc-pipeline", a->tpsc_pipeline,
                  "TPSC pipeline (default pipelines/pcd_sequence.yaml)");
  sub->add_option("--pcl-pipeline", a->pcl_pipeline,
                  "PCL pipeline (default pipelines/pcl_baseline.yaml)");
  sub->add_option("--set-tpsc", a->sets_tpsc, "Extra override for the TPSC run (repeatable)")
      ->take_all();
  sub->add_option("--set-pcl", a->sets_pcl, "Extra override for the PCL run (repeatable)")
      ->take_all();
  sub->add_flag("--json", a->json, "Print the comparison as JSON");
  sub->callback([a, &rc] {
    tpsc::cli::guarded(rc, [&] {
      const fs::path dir = a->sequence;
      auto pick = [&](const std::string& given, const char* file) {
        if (!given.empty() || a->sequence.empty()) return given;
        return fs::exists(dir / file) ? (dir / file).string() : std::string();
      };
      const std::string cameras = pick(a->cameras, "cameras.yaml");
      const std::string gt = pick(a->groundtruth, "groundtruth.txt");
      const std::string model = pick(a->model, "model.yaml");
      if (a->path.empty() && cameras.empty())
        throw std::invalid_argument(
            "compare: give --sequence DIR (with cameras.yaml) or --path FRAMES");
      if (gt.empty())
        throw std::invalid_argument(
            "compare: no ground truth (--groundtruth or <sequence>/groundtruth.txt)");
      if (model.empty())
        throw std::invalid_argument("compare: no model (--model or <sequence>/model.yaml)");
      std::vector<std::string> common{"source.groundtruth=" + gt,
                                      "model.file=" + fs::absolute(model).string()};
      if (!a->path.empty()) common.push_back("source.path=" + a->path);
      if (!cameras.empty()) common.push_back("source.cameras=" + cameras);
      std::vector<std::string> st = common, sp = common;
      const std::string k = std::to_string(a->particles);
      st.push_back("filter.max_particles=" + k);
      if (a->particles < 150) st.push_back("filter.min_particles=" + k);
      sp.push_back("filter.max_particles=" + k);
      sp.push_back("filter.particles=" + k);
      st.insert(st.end(), a->sets_tpsc.begin(), a->sets_tpsc.end());
      sp.insert(sp.end(), a->sets_pcl.begin(), a->sets_pcl.end());
      const std::string out_t = a->out.empty() ? "" : (fs::path(a->out) / "tpsc").string();
      const std::string out_p = a->out.empty() ? "" : (fs::path(a->out) / "pcl").string();
      const std::string tp =
          a->tpsc_pipeline.empty() ? find_pipeline("pcd_sequence.yaml") : a->tpsc_pipeline;
      const std::string pp =
          a->pcl_pipeline.empty() ? find_pipeline("pcl_baseline.yaml") : a->pcl_pipeline;
      std::vector<Outcome> ts, ps;
      for (int r = 0; r < a->repeat; ++r) {  // alternating: both see the same machine load
        ts.push_back(run_one(tp, st, a->frames, out_t));
        ps.push_back(run_one(pp, sp, a->frames, out_p));
      }
      const Outcome t = median_of(ts), p = median_of(ps);
      auto ratio = [](double x, double y) { return x > 0 ? y / x : 0.0; };
      if (a->json) {
        auto obj = [](const Outcome& o) {
          return nlohmann::json{{"frames", o.frames},
                                {"filter_ms", o.filter_ms},
                                {"chain_ms", o.chain_ms},
                                {"source_ms", o.source_ms},
                                {"end_to_end_ms", o.wall_ms},
                                {"stages_ms", o.stages_ms},
                                {"rms_mm", {o.rms_mm[0], o.rms_mm[1], o.rms_mm[2]}},
                                {"rms_deg", {o.rms_deg[0], o.rms_deg[1], o.rms_deg[2]}},
                                {"tracked_fraction", o.tracked},
                                {"rms_deg_symmetry", std::isfinite(o.sym_deg) ? o.sym_deg : 0.0},
                                {"particles_max", o.kmax}};
        };
        nlohmann::json j{{"tpsc", obj(t)},
                         {"pcl", obj(p)},
                         {"repeat", a->repeat},
                         {"speedup_filter", ratio(t.filter_ms, p.filter_ms)},
                         {"speedup_chain", ratio(t.chain_ms, p.chain_ms)},
                         {"speedup_end_to_end", ratio(t.wall_ms, p.wall_ms)}};
        std::printf("%s\n", j.dump(2).c_str());
        return static_cast<int>(tpsc::cli::kOk);
      }
      std::printf(
          "sequence: %s (%d frames), max particles %d%s\n",
          a->sequence.empty() ? a->path.c_str() : a->sequence.c_str(), t.frames, a->particles,
          a->repeat > 1 ? (", median of " + std::to_string(a->repeat) + " runs").c_str() : "");
      std::printf("%-22s %12s %12s %10s\n", "", "tpsc", "pcl", "pcl/tpsc");
      auto row = [](const char* name, double x, double y, const char* fmt_unit) {
        std::printf("%-22s %12.3f %12.3f %10.2f  %s\n", name, x, y, x > 0 ? y / x : 0.0, fmt_unit);
      };
      row("tracker ms/frame", t.filter_ms, p.filter_ms, "(tracker only: the filter node)");
      row("source ms/frame", t.source_ms, p.source_ms, "(reading the frame files)");
      row("chain ms/frame", t.chain_ms, p.chain_ms, "(preprocessing + tracker: all but source)");
      row("end-to-end ms/frame", t.wall_ms, p.wall_ms,
          "(wall time per frame: source + preprocessing + tracker + scoring)");
      const char* ax[3] = {"x", "y", "z"};
      const char* rx[3] = {"roll", "pitch", "yaw"};
      char name[32];
      for (int i = 0; i < 3; ++i) {
        std::snprintf(name, sizeof name, "RMS %s [mm]", ax[i]);
        row(name, t.rms_mm[i], p.rms_mm[i], "");
      }
      for (int i = 0; i < 3; ++i) {
        std::snprintf(name, sizeof name, "RMS %s [deg]", rx[i]);
        row(name, t.rms_deg[i], p.rms_deg[i], "");
      }
      if (std::isfinite(t.sym_deg) && (t.sym_deg > 0 || p.sym_deg > 0))
        row("about symmetry [deg]", t.sym_deg, p.sym_deg,
            "(rotation about the model's symmetry axis: reported, not counted)");
      row("tracked fraction", t.tracked, p.tracked, "");
      row("particles max", t.kmax, p.kmax, "");
      return static_cast<int>(tpsc::cli::kOk);
    });
  });
});

}  // namespace
