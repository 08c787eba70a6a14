// tpsc report RUN_DIR [--out report.html] [--three three.module.min.js]
// One self-contained HTML page of a run directory: metrics, errors, trajectories, per-stage
// timing and, when the run recorded its scene, a 3-D view (docs/report.md).
#include <cstdio>
#include <memory>

#include "common.h"
#include "report_page.h"

namespace {

struct ReportArgs {
  std::string run_dir, out, three;
};

tpsc::cli::CommandRegistrar reg("report", [](CLI::App& app, int& rc) {
  auto a = std::make_shared<ReportArgs>();
  auto* sub = app.add_subcommand("report", "Write a self-contained HTML page of a run directory");
  sub->add_option("run_dir", a->run_dir, "A `tpsc run --out` directory")->required();
  sub->add_option("--out", a->out, "The page (default RUN_DIR/report.html)");
  sub->add_option("--three", a->three,
                  "three.module.min.js to bundle (default $TPSC_THREE_JS, else the build's copy)");
  sub->callback([a, &rc] {
    tpsc::cli::guarded(rc, [&] {
      const auto r = tpsc::cli::write_report(a->run_dir, a->out, a->three);
      for (const auto& n : r.notes) tpsc::cli::print_warning("report: " + n);
      std::printf("report: %s (%.0f KB%s)\n", r.path.c_str(), r.bytes / 1024.0,
                  r.three ? ", with the 3-D view" : "");
      return tpsc::cli::kOk;
    });
  });
});

}  // namespace
