// `tpsc report` and `tpsc run --report/--record-scene`: the self-contained HTML page of a run
// directory, and the pipeline that also records what its 3-D view needs (docs/report.md).
#pragma once

#include <string>
#include <vector>

#include "tpsc/framework/host.h"

namespace tpsc::cli {

struct ReportResult {
  std::string path;                // the page written
  std::size_t bytes = 0;           // its size
  bool three = false;              // the 3-D view is in it
  std::vector<std::string> notes;  // what the page leaves out, and why (also on the page)
};

// Writes the page of `run_dir` to `out` (default <run_dir>/report.html). `three_js` overrides
// where three.module.min.js is read from ("" = $TPSC_THREE_JS, else the build's / install's
// copy). Throws fw::ConfigError naming the path when run_dir is not a run directory (no
// metrics.json, or one that is not JSON) and fw::RuntimeError when the page cannot be written.
ReportResult write_report(const std::string& run_dir, const std::string& out = "",
                          const std::string& three_js = "");

// Loads `pipeline` (with opt's overrides) as `tpsc run` would, but with a tpsc.sink.scene_recorder
// node added (named "scene", or "scene_2"... if taken) whose inputs are the pipeline's scene cloud
// (the fused cloud, else the first cloud output), model, and the estimate and ground truth of its
// first evaluation sink (else the first of each). Errors of the pipeline itself are reported
// against the original file.
fw::Pipeline load_with_scene_recorder(const std::string& pipeline, const fw::RunOptions& opt,
                                      const fw::PluginRegistry& registry);

// After a run loaded with load_with_scene_recorder: metrics.json in `out_dir` names `pipeline`
// (the file the user gave), not the momentary copy with the recorder that ran.
void name_recorded_pipeline(const std::string& out_dir, const std::string& pipeline);

}  // namespace tpsc::cli
