#include "corpus_eval.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>

#include "common.h"
#include "corpus_metrics.h"
#include "run_util.h"
#include "tpsc/sequence/corpus.h"

namespace tpsc::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using seq::CorpusEntry;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const char* const kSplits[] = {"tune", "holdout"};
const char* const kAxes[6] = {"x", "y", "z", "roll", "pitch", "yaw"};

// Targets of TPSC against PCL's tracker (docs/robustness.md, "Evaluating on the corpus").
constexpr double kTargetTrackedShare = 0.98;
constexpr double kTargetRmsShareOfPcl = 0.5;
constexpr double kTargetJumpCm = 5.0, kTargetJumpDeg = 15.0;
constexpr int kTargetRecoveryFrames = 10;
constexpr double kTargetWrongTracking = 0.01;
constexpr double kTargetFalseAlarms = 0.05;
constexpr double kTargetSpeedup = 30.0;
constexpr double kTargetStartShare = 0.95;
constexpr double kKidnapCm = 10.0;

// ---------------------------------------------------------------- one tracker on one entry

struct Recovery {
  seq::SequenceEvents::Jump jump;
  int frames = corpus::kJumpNotScored;  // or kNeverRecovered
};

struct TrackerRun {
  std::string status = "skipped";  // ok | failed | skipped
  std::string note;                // the error, or why it was skipped
  std::string out_dir, pipeline;
  RunOutcome outcome;
  corpus::StateCounts counts;
  std::vector<Recovery> recoveries;
  double ms = kNaN;      // end to end per frame (see end_to_end_ms)
  bool started = false;  // corpus::started_within (the start's figure with --start detect)
  double rms[6] = {kNaN, kNaN, kNaN, kNaN, kNaN, kNaN};
};

struct EntryRun {
  CorpusEntry entry;
  std::string dir;  // built sequence (real entries)
  seq::SequenceEvents events;
  bool has_events = false;
  double build_s = 0;  // 0: it was built already
  std::map<std::string, TrackerRun> runs;
};

// All stages but the scoring, mean per frame (tpsc compare's stages). The synthetic scene's
// renderer is left out: it stands in for the camera, it is not part of any tracker.
double end_to_end_ms(const CorpusEntry& e, const RunOutcome& o) {
  return e.kind == "synthetic" ? o.stages_ms - o.source_ms : o.stages_ms;
}

std::string pipeline_for(const CorpusEntry& e, const std::string& tracker) {
  if (e.kind == "synthetic") {
    if (tracker == "tpsc") return find_pipeline("tpsc.yaml");
    if (tracker == "pcl") return find_pipeline("pcl_synthetic.yaml");
    return "";  // no GPU pipeline of the synthetic scene with tpsc.yaml's settings
  }
  if (tracker == "tpsc") return find_pipeline("pcd_sequence.yaml");
  if (tracker == "pcl") return find_pipeline("pcl_baseline.yaml");
  return find_pipeline("pcd_sequence_cuda.yaml");
}

// The data of the entry, the start (--start detect: TPSC from its detector, the ground truth for
// the scoring only), then the user's overrides (which win).
std::vector<std::string> sets_for(const EntryRun& r, const CorpusEvalOptions& o) {
  std::vector<std::string> s{"evaluation.plots=false"};
  if (o.start == "detect") {
    s.push_back("filter.init=detect");
    s.push_back("crop.roi_initial=whole");
    if (r.entry.kind != "synthetic") s.push_back("source.roi_initial=whole");
  }
  if (r.entry.kind == "synthetic") {
    s.push_back("source.object=" + r.entry.object);
    // Only when it differs from the source's default (1: the frames of the plain scene).
    if (r.entry.synthetic_speed != 1.0)
      s.push_back(fmt::format("source.speed={}", r.entry.synthetic_speed));
  } else {
    const fs::path d = fs::absolute(r.dir);
    s.push_back("source.cameras=" + (d / "cameras.yaml").string());
    s.push_back("source.groundtruth=" + (d / "groundtruth.txt").string());
    s.push_back("model.file=" + (d / "model.yaml").string());
    // Frames named by index are stamped index / rate_hz (the source's default: 30 Hz); the
    // recovery count maps stamps back to recorded frames, so the 20 Hz sequences need their rate.
    if (r.has_events) s.push_back(fmt::format("source.rate_hz={}", r.events.rate_hz));
  }
  s.insert(s.end(), o.sets.begin(), o.sets.end());
  return s;
}

std::vector<Recovery> recoveries_of(const EntryRun& r,
                                    const std::vector<corpus::ScoredFrame>& frames) {
  std::vector<Recovery> out;
  for (const auto& j : r.events.jumps) {
    const int n = corpus::recovery_frames(frames, r.events.rate_hz, j.frame);
    if (n != corpus::kJumpNotScored) out.push_back({j, n});
  }
  return out;
}

// Scores a finished run from its outputs; false with `error` when errors.csv is unreadable.
bool score_run(const EntryRun& r, TrackerRun& t, std::string& error) {
  std::vector<corpus::ScoredFrame> frames;
  if (!corpus::read_errors_csv(t.out_dir + "/evaluation/errors.csv", frames, error)) return false;
  if (frames.empty()) {
    error = "no frame was scored (no estimate with a ground truth)";
    return false;
  }
  t.counts = corpus::count_states(frames);
  t.recoveries = recoveries_of(r, frames);
  t.started = corpus::started_within(frames);
  t.ms = end_to_end_ms(r.entry, t.outcome);
  for (int k = 0; k < 3; ++k) {
    t.rms[k] = t.outcome.rms_mm[k];
    t.rms[3 + k] = t.outcome.rms_deg[k];
  }
  return true;
}

TrackerRun run_tracker(const EntryRun& r, const std::string& tracker, const CorpusEvalOptions& o,
                       const std::string& runs_dir) {
  TrackerRun t;
  t.pipeline = pipeline_for(r.entry, tracker);
  if (t.pipeline.empty()) {
    t.note = "no " + tracker + " pipeline for " + r.entry.kind + " entries";
    return t;
  }
  if (o.start == "detect" && tracker == "pcl") {
    t.note = "PCL's tracker has no detector (--start detect)";
    return t;
  }
  t.out_dir = (fs::path(runs_dir) / r.entry.name / tracker).string();
  std::error_code ec;
  fs::create_directories(t.out_dir, ec);
  std::string error;
  try {
    t.outcome = run_one(t.pipeline, sets_for(r, o), o.frames, t.out_dir, o.seed);
    if (score_run(r, t, error)) t.status = "ok";
  } catch (const std::exception& e) {
    // A configuration error here is the entry's (its files): validate_pipelines caught the
    // user's before the first run, so every entry gets its turn.
    error = e.what();
  }
  if (t.status != "ok") {
    t.status = "failed";
    t.note = error;
  }
  return t;
}

// ---------------------------------------------------------------- entries

TrackerRun unbuilt_run() {
  TrackerRun t;
  t.status = "failed";
  t.note = "not built";
  return t;
}

// A complete build of exactly this entry (its entry.txt) whose frames are still there (they are
// deleted after the runs; the rest is kept).
bool is_built(const CorpusEntry& e, const fs::path& dir) {
  std::error_code ec;
  return seq::corpus_entry_built(e, dir.string()) && fs::is_directory(dir / "frames") &&
         !fs::is_empty(dir / "frames", ec);
}

// Builds a real entry when needed and reads its events; false with `error` when that fails.
bool prepare_entry(EntryRun& r, const std::string& work, std::string& error) {
  if (r.entry.kind != "real") return true;
  r.dir = (fs::path(work) / r.entry.name).string();
  if (!is_built(r.entry, r.dir)) {
    const auto t0 = std::chrono::steady_clock::now();
    std::error_code ec;
    fs::remove_all(r.dir, ec);  // a stale build's extra frames would be read as the sequence's
    fs::create_directories(r.dir, ec);
    if (!seq::build_corpus_entry(r.entry, r.dir, error)) return false;
    r.build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  if (!seq::read_events(r.dir, r.events, error)) return false;
  r.has_events = true;
  return true;
}

void drop_frames(const EntryRun& r) {
  if (r.dir.empty()) return;
  std::error_code ec;
  fs::remove_all(fs::path(r.dir) / "frames", ec);
  if (ec) print_warning("eval: cannot delete " + r.dir + "/frames: " + ec.message());
}

// ---------------------------------------------------------------- options

std::vector<std::string> parse_trackers(const std::string& list) {
  std::vector<std::string> out;
  for (const auto& t : split_list(list)) {
    if (t != "tpsc" && t != "pcl" && t != "cuda")
      throw std::invalid_argument("eval: --trackers: unknown tracker '" + t +
                                  "' (choose from tpsc, pcl, cuda)");
    if (std::find(out.begin(), out.end(), t) == out.end()) out.push_back(t);
  }
  if (out.empty()) throw std::invalid_argument("eval: --trackers is empty");
  return out;
}

std::vector<CorpusEntry> select_entries(const seq::CorpusSpec& spec, const CorpusEvalOptions& o) {
  if (!o.split.empty() && o.split != "tune" && o.split != "holdout")
    throw std::invalid_argument("eval: --split must be tune or holdout, got '" + o.split + "'");
  std::regex only;
  try {
    only = std::regex(o.only.empty() ? std::string(".") : o.only);
  } catch (const std::regex_error& e) {
    throw std::invalid_argument("eval: --only: bad regular expression '" + o.only +
                                "': " + e.what());
  }
  std::vector<CorpusEntry> out;
  for (const auto& e : spec.entries)
    if ((o.split.empty() || e.split == o.split) &&
        (o.only.empty() || std::regex_search(e.name, only)))
      out.push_back(e);
  if (out.empty())
    throw std::invalid_argument("eval: no entry of " + o.spec + " matches --only/--split");
  return out;
}

// Why the cuda tracker cannot run here ("" when it can): no plugin, or the plugin finds no
// device when its filter is configured.
std::string cuda_unavailable_reason() {
  if (!registry().find("tpsc.cuda.filter.particle"))
    return "no plugin provides tpsc.cuda.filter.particle (built without CUDA)";
  try {
    fw::create_component(registry(), "tpsc.cuda.filter.particle",
                         "{likelihood: {type: tpsc.cuda.likelihood.fused}}");
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

// Loads each pipeline the runs will use with the user's overrides, so that a typo fails before
// the first sequence is built.
void validate_pipelines(const std::vector<CorpusEntry>& entries,
                        const std::vector<std::string>& trackers, const CorpusEvalOptions& o) {
  std::set<std::string> seen;  // pipeline + whether the entry sets source.speed
  for (const auto& e : entries)
    for (const auto& t : trackers) {
      EntryRun r;
      r.entry = e;
      r.dir = "/nonexistent";
      const std::string p = pipeline_for(e, t);
      if (p.empty() || !seen.insert(p + (e.synthetic_speed != 1.0 ? " speed" : "")).second)
        continue;
      fw::RunOptions ro;
      ro.overrides = sets_for(r, o);
      fw::Pipeline::load(p, registry(), ro);
    }
}

// ---------------------------------------------------------------- formatting

std::string num(double v, int prec = 1) {
  return std::isfinite(v) ? fmt::format("{:.{}f}", v, prec) : "n/a";
}
std::string pct(double share, int prec = 1) {
  return std::isfinite(share) ? fmt::format("{:.{}f} %", 100 * share, prec) : "n/a";
}
std::string recovery_text(int frames) {
  return frames == corpus::kNeverRecovered ? "never" : std::to_string(frames);
}
std::string recoveries_cell(const std::vector<Recovery>& rs) {
  if (rs.empty()) return "–";
  std::string s;
  for (const auto& r : rs) s += (s.empty() ? "" : ", ") + recovery_text(r.frames);
  return s;
}

std::string progress_text(const std::string& tracker, const TrackerRun& t) {
  if (t.status == "skipped") return tracker + " skipped (" + t.note + ")";
  if (t.status == "failed") return tracker + " FAILED";
  std::string s = fmt::format("{} {} ms/frame, {} tracked", tracker, num(t.ms, 1),
                              pct(t.counts.tracked_share()));
  if (!t.recoveries.empty()) s += ", recovery " + recoveries_cell(t.recoveries);
  return s;
}

// ---------------------------------------------------------------- summaries

struct Summary {
  int sequences = 0, failed = 0;
  corpus::StateCounts counts;
  double rms_median[6] = {kNaN, kNaN, kNaN, kNaN, kNaN, kNaN};
  int jumps = 0;
  int worst_recovery = 0;  // kNeverRecovered when one never recovered
  double ms_median = kNaN;
};

int worse_recovery(int a, int b) {
  if (a == corpus::kNeverRecovered || b == corpus::kNeverRecovered) return corpus::kNeverRecovered;
  return std::max(a, b);
}

Summary summarize(const std::vector<EntryRun>& runs, const std::string& split,
                  const std::string& tracker) {
  Summary s;
  std::vector<double> rms[6], ms;
  for (const auto& r : runs) {
    if (r.entry.split != split || !r.runs.count(tracker)) continue;
    const TrackerRun& t = r.runs.at(tracker);
    if (t.status == "skipped") continue;
    ++s.sequences;
    if (t.status != "ok") {
      ++s.failed;
      continue;
    }
    s.counts += t.counts;
    for (int k = 0; k < 6; ++k) rms[k].push_back(t.rms[k]);
    ms.push_back(t.ms);
    for (const auto& rec : t.recoveries) {
      ++s.jumps;
      s.worst_recovery = worse_recovery(s.worst_recovery, rec.frames);
    }
  }
  for (int k = 0; k < 6; ++k) s.rms_median[k] = corpus::median(rms[k]);
  s.ms_median = corpus::median(ms);
  return s;
}

std::string table_header() {
  return "| sequence | scene | speed | variant | frames | tracked | X mm | Y mm | Z mm | roll ° | "
         "pitch ° | yaw ° | recovery [frames] | wrong `tracking` | false alarms | ms/frame |\n"
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
}

std::string table_row(const EntryRun& r, const TrackerRun& t) {
  const CorpusEntry& e = r.entry;
  std::string row = fmt::format("| {} | {} | {} | {} |", e.name,
                                e.kind == "real" ? e.scene : e.object, e.speed, e.variant);
  if (t.status != "ok") return row + " " + t.status + ": " + t.note + " |||||||||||\n";
  row += fmt::format(" {} | {} |", t.counts.frames, pct(t.counts.tracked_share()));
  for (int k = 0; k < 6; ++k) row += " " + num(t.rms[k], k < 3 ? 1 : 2) + " |";
  row += fmt::format(" {} | {} | {} | {} |\n", recoveries_cell(t.recoveries),
                     pct(t.counts.wrong_tracking_share()), pct(t.counts.false_alarm_share()),
                     num(t.ms, 2));
  return row;
}

std::string summary_row(const Summary& s) {
  std::string row = fmt::format("| **all {} ({} failed)** | | | | {} | **{}** |", s.sequences,
                                s.failed, s.counts.frames, pct(s.counts.tracked_share()));
  for (int k = 0; k < 6; ++k) row += " " + num(s.rms_median[k], k < 3 ? 1 : 2) + " |";
  row += fmt::format(
      " {} | {} | {} | {} |\n", s.jumps ? "worst " + recovery_text(s.worst_recovery) : "–",
      pct(s.counts.wrong_tracking_share()), pct(s.counts.false_alarm_share()), num(s.ms_median, 2));
  return row;
}

std::string tracker_tables(const std::vector<EntryRun>& runs, const std::string& tracker) {
  std::string md = "## " + tracker + "\n";
  for (const char* split : kSplits) {
    const Summary s = summarize(runs, split, tracker);
    if (s.sequences == 0) continue;
    md += fmt::format("\n### {}: {} ({} sequences)\n\n", tracker, split, s.sequences);
    md += table_header();
    for (const auto& r : runs)
      if (r.entry.split == split && r.runs.count(tracker) && r.runs.at(tracker).status != "skipped")
        md += table_row(r, r.runs.at(tracker));
    md += summary_row(s);
  }
  return md;
}

// ---------------------------------------------------------------- targets

struct Target {
  std::string name;
  std::string verdict;  // PASS | FAIL | n/a
  std::string detail;
};

std::string verdict(bool pass) { return pass ? "PASS" : "FAIL"; }

// The entries of `split` where both trackers ran.
std::vector<const EntryRun*> paired(const std::vector<EntryRun>& runs, const std::string& split) {
  std::vector<const EntryRun*> out;
  for (const auto& r : runs)
    if (r.entry.split == split && r.runs.count("tpsc") && r.runs.count("pcl") &&
        r.runs.at("tpsc").status == "ok" && r.runs.at("pcl").status == "ok")
      out.push_back(&r);
  return out;
}

Target tracked_vs_pcl(const std::vector<const EntryRun*>& both) {
  Target t{"tracked share ≥ PCL's on every sequence", "n/a", "no sequence with both trackers"};
  if (both.empty()) return t;
  int below = 0;
  std::string worst;
  double worst_margin = 1e9;
  for (const EntryRun* r : both) {
    const double a = r->runs.at("tpsc").counts.tracked_share();
    const double b = r->runs.at("pcl").counts.tracked_share();
    below += a < b ? 1 : 0;
    if (a - b < worst_margin) {
      worst_margin = a - b;
      worst = fmt::format("{}: {} vs {}", r->entry.name, pct(a), pct(b));
    }
  }
  t.verdict = verdict(below == 0);
  t.detail = fmt::format("{} of {} below; worst {}", below, both.size(), worst);
  return t;
}

Target tracked_overall(const Summary& s) {
  const double v = s.counts.tracked_share();
  return {"tracked share ≥ 98 % overall",
          s.counts.frames ? verdict(v >= kTargetTrackedShare) : "n/a",
          fmt::format("{} of {} frames{}", pct(v, 2), s.counts.frames,
                      s.failed ? fmt::format(" ({} failed runs not counted)", s.failed) : "")};
}

Target rms_vs_pcl(const std::vector<const EntryRun*>& both) {
  Target t{"per-axis RMS ≤ ½ PCL's (median over sequences)", "n/a",
           "no sequence with both trackers"};
  if (both.empty()) return t;
  bool pass = true;
  std::string detail;
  for (int k = 0; k < 6; ++k) {
    std::vector<double> a, b;
    for (const EntryRun* r : both) {
      a.push_back(r->runs.at("tpsc").rms[k]);
      b.push_back(r->runs.at("pcl").rms[k]);
    }
    const double ma = corpus::median(a), mb = corpus::median(b);
    const bool ok = ma <= kTargetRmsShareOfPcl * mb;
    pass = pass && ok;
    detail += fmt::format("{}{} {}/{}{}", detail.empty() ? "" : ", ", kAxes[k], num(ma, 2),
                          num(mb, 2), ok ? "" : " ✗");
  }
  t.verdict = verdict(pass);
  t.detail = detail + " (tpsc/pcl, mm and °)";
  return t;
}

// The worst recovery of TPSC over the jumps that `counts` picks.
Target recovery_over(const std::vector<EntryRun>& runs, const std::string& split, std::string name,
                     const std::function<bool(const seq::SequenceEvents::Jump&)>& counts) {
  Target t{std::move(name), "n/a", "no such jump"};
  int jumps = 0, worst = 0;
  std::string where;
  for (const auto& r : runs) {
    if (r.entry.split != split || !r.runs.count("tpsc") || r.runs.at("tpsc").status != "ok")
      continue;
    for (const auto& rec : r.runs.at("tpsc").recoveries) {
      if (!counts(rec.jump)) continue;
      ++jumps;
      const int w = worse_recovery(worst, rec.frames);
      if (w != worst || where.empty())
        where = fmt::format("{} frame {}", r.entry.name, rec.jump.frame);
      worst = w;
    }
  }
  if (jumps == 0) return t;
  const bool pass = worst != corpus::kNeverRecovered && worst <= kTargetRecoveryFrames;
  t.verdict = verdict(pass);
  t.detail = fmt::format("worst {} ({}) over {} jumps", recovery_text(worst), where, jumps);
  return t;
}

Target recovery_target(const std::vector<EntryRun>& runs, const std::string& split) {
  return recovery_over(runs, split, "≤ 10 frames to recover from a jump of ≤ 5 cm / 15°",
                       [](const seq::SequenceEvents::Jump& j) {
                         return j.cm <= kTargetJumpCm + 1e-9 && j.deg <= kTargetJumpDeg + 1e-9;
                       });
}

// Issue "start without ground truth": a kidnap (a jump of 10-20 cm, after a gap or not) is found
// again within 10 frames.
Target kidnap_target(const std::vector<EntryRun>& runs, const std::string& split) {
  return recovery_over(runs, split, "kidnap: ≤ 10 frames to find the object after a 10–20 cm jump",
                       [](const seq::SequenceEvents::Jump& j) { return j.cm >= kKidnapCm - 1e-9; });
}

Target wrong_tracking(const Summary& s) {
  const double v = s.counts.wrong_tracking_share();
  return {"≤ 1 % wrong `tracking`", s.counts.frames ? verdict(v <= kTargetWrongTracking) : "n/a",
          fmt::format("{} ({} of {} frames labelled tracking)", pct(v, 2), s.counts.tracking_wrong,
                      s.counts.tracking)};
}

Target false_alarms(const Summary& s) {
  const double v = s.counts.false_alarm_share();
  return {"≤ 5 % false alarms", s.counts.frames ? verdict(v <= kTargetFalseAlarms) : "n/a",
          fmt::format("{} ({} of {} frames)", pct(v, 2), s.counts.false_alarms, s.counts.frames)};
}

Target speed_vs_pcl(const std::vector<const EntryRun*>& both) {
  Target t{"end-to-end speed ≥ 30× PCL's (median of per-sequence ratios)", "n/a",
           "no sequence with both trackers"};
  if (both.empty()) return t;
  std::vector<double> ratios;
  for (const EntryRun* r : both) ratios.push_back(r->runs.at("pcl").ms / r->runs.at("tpsc").ms);
  const double m = corpus::median(ratios);
  const auto [lo, hi] = std::minmax_element(ratios.begin(), ratios.end());
  t.verdict = verdict(m >= kTargetSpeedup);
  t.detail = fmt::format("median {}× (range {}–{}×)", num(m, 1), num(*lo, 1), num(*hi, 1));
  return t;
}

Target start_target(const std::vector<EntryRun>& runs, const std::string& split) {
  Target t{fmt::format("start without ground truth: within {} mm / {}° by frame {} on ≥ 95 % of "
                       "the sequences",
                       corpus::kStartMm, corpus::kStartDeg, corpus::kStartFrame),
           "n/a", "no sequence"};
  int n = 0, ok = 0;
  std::vector<std::string> off;
  for (const auto& r : runs) {
    if (r.entry.split != split || !r.runs.count("tpsc")) continue;
    const TrackerRun& tr = r.runs.at("tpsc");
    if (tr.status == "skipped") continue;
    ++n;
    if (tr.status == "ok" && tr.started)
      ++ok;
    else
      off.push_back(r.entry.name);
  }
  if (n == 0) return t;
  t.verdict = verdict(ok >= kTargetStartShare * n);
  t.detail = fmt::format("{} of {} ({})", ok, n, pct(static_cast<double>(ok) / n));
  if (!off.empty()) {
    const std::size_t shown = std::min<std::size_t>(off.size(), 8);
    t.detail += "; off: " + fmt::format("{}", fmt::join(off.begin(), off.begin() + shown, ", "));
    if (off.size() > shown) t.detail += fmt::format(" and {} more", off.size() - shown);
  }
  return t;
}

std::vector<Target> targets_of(const std::vector<EntryRun>& runs, const std::string& split,
                               const CorpusEvalOptions& o) {
  const auto both = paired(runs, split);
  const Summary s = summarize(runs, split, "tpsc");
  std::vector<Target> t = {tracked_vs_pcl(both),
                           tracked_overall(s),
                           rms_vs_pcl(both),
                           recovery_target(runs, split),
                           kidnap_target(runs, split),
                           wrong_tracking(s),
                           false_alarms(s),
                           speed_vs_pcl(both)};
  if (o.start == "detect") t.push_back(start_target(runs, split));
  return t;
}

bool has_split(const std::vector<EntryRun>& runs, const std::string& split) {
  return std::any_of(runs.begin(), runs.end(), [&](const EntryRun& r) {
    return r.entry.split == split && r.runs.count("tpsc");
  });
}

std::string targets_block(const std::vector<EntryRun>& runs, const CorpusEvalOptions& o) {
  std::string md = "## Targets: tpsc against PCL's tracker\n";
  for (const char* split : kSplits) {
    if (!has_split(runs, split)) continue;
    md += fmt::format("\n### {}\n\n| target | verdict | numbers |\n|---|---|---|\n", split);
    for (const auto& t : targets_of(runs, split, o))
      md += "| " + t.name + " | **" + t.verdict + "** | " + t.detail + " |\n";
  }
  return md;
}

// ---------------------------------------------------------------- JSON

json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json counts_json(const corpus::StateCounts& c) {
  return {{"frames", c.frames},
          {"tracked", c.tracked},
          {"tracking", c.tracking},
          {"tracking_wrong", c.tracking_wrong},
          {"flagged", c.flagged},
          {"false_alarms", c.false_alarms},
          {"tracked_share", finite_or_null(c.tracked_share())},
          {"wrong_tracking_share", finite_or_null(c.wrong_tracking_share())},
          {"false_alarm_share", finite_or_null(c.false_alarm_share())}};
}

json rms_json(const double* v) {
  json j;
  for (int k = 0; k < 6; ++k) j[kAxes[k]] = finite_or_null(v[k]);
  return j;
}

json recovery_json(const Recovery& r) {
  return {{"frame", r.jump.frame},
          {"cm", r.jump.cm},
          {"deg", r.jump.deg},
          {"recovered", r.frames != corpus::kNeverRecovered},
          {"frames", r.frames == corpus::kNeverRecovered ? json(nullptr) : json(r.frames)}};
}

json tracker_json(const TrackerRun& t) {
  json j{{"status", t.status}, {"pipeline", t.pipeline}, {"out", t.out_dir}};
  if (!t.note.empty()) j["note"] = t.note;
  if (t.status != "ok") return j;
  j["frames_run"] = t.outcome.frames;
  j["counts"] = counts_json(t.counts);
  j["tracked_share"] = finite_or_null(t.counts.tracked_share());
  j["rms"] = rms_json(t.rms);
  j["rms_deg_symmetry"] = finite_or_null(t.outcome.sym_deg);
  j["started_within"] = t.started;
  j["recoveries"] = json::array();
  for (const auto& r : t.recoveries) j["recoveries"].push_back(recovery_json(r));
  j["ms_per_frame"] = {{"end_to_end", finite_or_null(t.ms)},
                       {"filter", finite_or_null(t.outcome.filter_ms)},
                       {"source", finite_or_null(t.outcome.source_ms)},
                       {"chain", finite_or_null(t.outcome.chain_ms)},
                       {"wall", finite_or_null(t.outcome.wall_ms)}};
  j["particles"] = {{"avg", finite_or_null(t.outcome.kavg)},
                    {"max", finite_or_null(t.outcome.kmax)}};
  return j;
}

json events_json(const EntryRun& r) {
  if (!r.has_events) return nullptr;
  const auto& e = r.events;
  json jumps = json::array(), holds = json::array();
  for (const auto& j : e.jumps) jumps.push_back({{"frame", j.frame}, {"cm", j.cm}, {"deg", j.deg}});
  for (const auto& h : e.holds) holds.push_back({h.first, h.last});
  return {{"rate_hz", e.rate_hz},
          {"frames", e.frames},
          {"jumps", jumps},
          {"drops", e.drops},
          {"lift", {e.lift_first, e.lift_last}},
          {"lift_height", e.lift_height},
          {"holds", holds},
          {"occlusion", {e.occlusion_first, e.occlusion_last}},
          {"mean_mm", e.mean_mm},
          {"max_mm", e.max_mm},
          {"mean_deg", e.mean_deg},
          {"max_deg", e.max_deg}};
}

json entry_json(const EntryRun& r) {
  const CorpusEntry& e = r.entry;
  json j{{"name", e.name},          {"kind", e.kind},   {"split", e.split},
         {"scene", e.scene},        {"label", e.label}, {"speed", e.speed},
         {"variant", e.variant},    {"dir", r.dir},     {"build_s", r.build_s},
         {"events", events_json(r)}};
  if (e.kind == "synthetic") {
    j["object"] = e.object;
    j["synthetic_speed"] = e.synthetic_speed;
  }
  for (const auto& [tracker, t] : r.runs) j["trackers"][tracker] = tracker_json(t);
  return j;
}

json summary_json(const Summary& s) {
  return {
      {"sequences", s.sequences},
      {"failed", s.failed},
      {"counts", s.counts.frames ? counts_json(s.counts) : json(nullptr)},
      {"rms_median", rms_json(s.rms_median)},
      {"jumps", s.jumps},
      {"worst_recovery", s.jumps == 0                                  ? json(nullptr)
                         : s.worst_recovery == corpus::kNeverRecovered ? json("never")
                                                                       : json(s.worst_recovery)},
      {"ms_median", finite_or_null(s.ms_median)}};
}

json report_json(const CorpusEvalOptions& o, const seq::CorpusSpec& spec,
                 const std::vector<EntryRun>& runs, const std::vector<std::string>& trackers,
                 const std::map<std::string, std::string>& skipped) {
  json j{{"spec", o.spec}, {"name", spec.name}, {"trackers", trackers}, {"skipped", skipped}};
  j["frames_arg"] = o.frames;
  j["seed"] = o.seed ? json(*o.seed) : json(nullptr);
  j["sets"] = o.sets;
  j["start"] = o.start;
  j["sequences"] = json::array();
  for (const auto& r : runs) j["sequences"].push_back(entry_json(r));
  for (const char* split : kSplits) {
    for (const auto& t : trackers) {
      const Summary s = summarize(runs, split, t);
      if (s.sequences) j["summary"][split][t] = summary_json(s);
    }
    if (!has_split(runs, split)) continue;
    for (const auto& t : targets_of(runs, split, o))
      j["targets"][split].push_back(
          {{"target", t.name}, {"verdict", t.verdict}, {"detail", t.detail}});
  }
  return j;
}

// Whole or not at all (temp file + rename, fw::write_file_atomic): a reader, or a run killed
// by a timeout, never finds half a report.
void write_file(const std::string& path, const std::string& text) {
  try {
    fw::write_file_atomic(path, text);
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("eval: ") + e.what());
  }
}

// ---------------------------------------------------------------- the loop

void print_progress(std::size_t i, std::size_t n, const EntryRun& r,
                    const std::vector<std::string>& trackers) {
  std::string line = fmt::format("[{}/{}] {}:", i, n, r.entry.name);
  if (r.build_s > 0) line += fmt::format(" built in {:.1f} s;", r.build_s);
  for (std::size_t k = 0; k < trackers.size(); ++k)
    if (r.runs.count(trackers[k]))
      line += (k ? "; " : " ") + progress_text(trackers[k], r.runs.at(trackers[k]));
  std::fprintf(stderr, "%s\n", line.c_str());
}

void report_failures(const EntryRun& r, int& failures) {
  for (const auto& [tracker, t] : r.runs)
    if (t.status == "failed" && t.note != "not built") {
      ++failures;
      print_error("eval: " + r.entry.name + ": " + tracker + ": " + t.note);
    }
}

}  // namespace

int run_corpus_eval(const CorpusEvalOptions& o) {
  // The options first: a usage error is reported without touching the spec's data.
  std::vector<std::string> trackers = parse_trackers(o.trackers);
  if (o.start != "groundtruth" && o.start != "detect")
    throw std::invalid_argument("eval: --start must be groundtruth or detect, got '" + o.start +
                                "'");
  seq::CorpusSpec spec;
  std::string error;
  if (!seq::load_corpus_spec(o.spec, o.data, spec, error)) throw std::invalid_argument(error);
  const std::vector<CorpusEntry> entries = select_entries(spec, o);
  std::map<std::string, std::string> skipped;
  if (std::find(trackers.begin(), trackers.end(), "cuda") != trackers.end()) {
    const std::string why = cuda_unavailable_reason();
    if (!why.empty()) {
      std::fprintf(stderr, "tpsc eval: cuda column skipped: %s\n", why.c_str());
      skipped["cuda"] = why;
      trackers.erase(std::find(trackers.begin(), trackers.end(), "cuda"));
    }
  }
  validate_pipelines(entries, trackers, o);
  const std::string work =
      o.work.empty() ? (fs::temp_directory_path() / "tpsc-corpus" / spec.name).string() : o.work;
  const std::string runs_dir = (fs::path(o.out.empty() ? work : o.out) / "runs").string();
  std::error_code ec;
  if (!o.out.empty() && !fs::create_directories(o.out, ec) && ec)
    throw std::runtime_error("eval: cannot create " + o.out + ": " + ec.message());

  std::vector<EntryRun> runs;
  int failures = 0;
  for (std::size_t i = 0; i < entries.size(); ++i) {
    EntryRun r;
    r.entry = entries[i];
    const bool built = prepare_entry(r, work, error);
    for (const auto& t : trackers)
      r.runs[t] = built ? run_tracker(r, t, o, runs_dir) : unbuilt_run();
    if (!o.keep_frames) drop_frames(r);
    print_progress(i + 1, entries.size(), r, trackers);
    if (!built) {
      ++failures;
      print_error("eval: " + r.entry.name + ": build: " + error);
    }
    report_failures(r, failures);
    runs.push_back(std::move(r));
    // The report so far after every entry, marked incomplete: a corpus run killed midway (a CI
    // timeout) keeps the numbers of every sequence it finished.
    if (i + 1 < entries.size() && (!o.json.empty() || !o.out.empty())) {
      json partial = report_json(o, spec, runs, trackers, skipped);
      partial["complete"] = false;
      partial["sequences_done"] = runs.size();
      partial["sequences_total"] = entries.size();
      if (!o.json.empty()) write_file(o.json, partial.dump(2) + "\n");
      if (!o.out.empty())
        write_file((fs::path(o.out) / "corpus.json").string(), partial.dump(2) + "\n");
    }
  }

  std::string md = "# Corpus " + spec.name + " (" + o.spec + ")\n\n";
  for (const auto& t : trackers) md += tracker_tables(runs, t) + "\n";
  md += targets_block(runs, o);
  std::fputs(md.c_str(), stdout);
  json report = report_json(o, spec, runs, trackers, skipped);
  report["complete"] = true;
  report["sequences_done"] = runs.size();
  report["sequences_total"] = entries.size();
  if (!o.json.empty()) write_file(o.json, report.dump(2) + "\n");
  if (!o.out.empty()) {
    write_file((fs::path(o.out) / "corpus.md").string(), md);
    write_file((fs::path(o.out) / "corpus.json").string(), report.dump(2) + "\n");
  }
  return failures ? static_cast<int>(kRuntimeError) : static_cast<int>(kOk);
}

}  // namespace tpsc::cli
