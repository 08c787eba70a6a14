// `tpsc eval --corpus SPEC`: every entry of a robustness corpus (plugins/sequence corpus.h) built
// when needed and run by each tracker in-process; per-tracker Markdown tables, tune and holdout
// apart, and the targets of TPSC against PCL's tracker (docs/robustness.md).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace tpsc::cli {

struct CorpusEvalOptions {
  std::string spec;   // the corpus YAML
  std::string data;   // real data (scenes); empty: the spec's data_dir
  std::string work;   // built sequences; empty: /tmp/tpsc-corpus/<spec name>
  std::string only;   // ECMAScript regex on entry names (search)
  std::string split;  // "", "tune" or "holdout"
  std::string trackers = "tpsc,pcl,cuda";
  int frames = -1;                    // per run; -1: the whole sequence / the pipeline's
  std::optional<std::uint64_t> seed;  // default: the pipelines'
  std::vector<std::string> sets;      // node.param=value for every run
  // "groundtruth": the trackers start from the ground truth (the shipped init: auto); "detect":
  // TPSC starts from its detector and no stage sees the ground truth (PCL's tracker is skipped)
  std::string start = "groundtruth";
  bool keep_frames = false;  // keep a real entry's frames/ after its runs
  std::string json;          // write every number here
  std::string out;           // run outputs, corpus.md, corpus.json
};

// Runs the corpus and prints the tables on stdout, progress on stderr. Returns 0 when every run
// ran (targets may FAIL), 1 when a build or a run failed (each named on stderr). Bad usage or a
// bad spec throws std::invalid_argument / fw::ConfigError (exit 2 through cli::guarded).
int run_corpus_eval(const CorpusEvalOptions& options);

}  // namespace tpsc::cli
