// tpsc run PIPELINE [--set k=v]... [--frames N] [--seed S] [--out DIR] [--prefetch N] [--quiet]
//          [--record-scene] [--report]
#include <atomic>
#include <csignal>
#include <memory>

#include "common.h"
#include "report_page.h"

namespace {

std::atomic<bool> g_stop{false};
// The first SIGINT/SIGTERM asks the run to stop after the current frame (a live pipeline then
// finishes cleanly: metrics, trajectory); a second one, for a run that does not stop, kills.
extern "C" void on_stop_signal(int sig) {
  if (g_stop.exchange(true)) {
    std::signal(sig, SIG_DFL);
    std::raise(sig);
  }
}

struct RunArgs {
  std::string pipeline;
  std::vector<std::string> sets;
  int frames = -1;
  std::uint64_t seed = 0;
  bool seed_given = false;
  std::string out;
  bool quiet = false;
  int prefetch = -1;
  bool record_scene = false, report = false;
};

tpsc::cli::CommandRegistrar reg("run", [](CLI::App& app, int& rc) {
  auto a = std::make_shared<RunArgs>();
  auto* sub = app.add_subcommand("run", "Run a pipeline frame by frame");
  sub->add_option("pipeline", a->pipeline, "Pipeline YAML file")->required();
  sub->add_option("--set", a->sets, "Override a parameter: node.param=value (repeatable)")
      ->type_name("NODE.PARAM=VALUE")
      ->allow_extra_args(false)
      ->take_all();
  sub->add_option("--frames", a->frames, "Stop after N frames")->check(CLI::NonNegativeNumber);
  auto* seed = sub->add_option("--seed", a->seed, "Run seed (overrides the pipeline's seed:)");
  sub->add_option("--out", a->out, "Output directory: metrics.json and the sinks' files");
  sub->add_option("--prefetch", a->prefetch,
                  "Sources without inputs run up to N frames ahead in their own thread (0 = off; "
                  "default: the pipeline's prefetch:, else 2)")
      ->check(CLI::Range(0, 64));
  sub->add_flag("-q,--quiet", a->quiet, "No timing table, no progress line");
  sub->add_flag("--record-scene", a->record_scene,
                "Also record a small decimated scene cloud per frame, the model and the poses "
                "under <out>/scene/ (the 3-D view of `tpsc report`)");
  sub->add_flag("--report", a->report,
                "Write <out>/report.html at the end (`tpsc report`; implies --record-scene)");
  sub->callback([a, seed, &rc] {
    tpsc::cli::guarded(rc, [&] {
      auto& registry = tpsc::cli::registry();
      tpsc::fw::RunOptions opt;
      opt.overrides = a->sets;
      if (a->frames >= 0) opt.frames = a->frames;
      if (seed->count()) opt.seed = a->seed;
      opt.out_dir = a->out;
      opt.quiet = a->quiet;
      if (a->prefetch >= 0) opt.prefetch = a->prefetch;
      opt.progress = !a->quiet;
      opt.stop = &g_stop;
      if ((a->record_scene || a->report) && a->out.empty())
        throw tpsc::fw::ConfigError(std::string(a->report ? "--report" : "--record-scene") +
                                    " needs --out DIR");
      auto pipeline = a->record_scene || a->report
                          ? tpsc::cli::load_with_scene_recorder(a->pipeline, opt, registry)
                          : tpsc::fw::Pipeline::load(a->pipeline, registry, opt);
      std::signal(SIGINT, on_stop_signal);
      std::signal(SIGTERM, on_stop_signal);
      pipeline.run();
      std::signal(SIGINT, SIG_DFL);
      std::signal(SIGTERM, SIG_DFL);
      if (a->record_scene || a->report) tpsc::cli::name_recorded_pipeline(a->out, a->pipeline);
      if (a->report) {
        const auto r = tpsc::cli::write_report(a->out);
        for (const auto& n : r.notes) tpsc::cli::print_warning("report: " + n);
        if (!a->quiet) std::fprintf(stderr, "report: %s\n", r.path.c_str());
      }
      return tpsc::cli::kOk;
    });
  });
});

}  // namespace
