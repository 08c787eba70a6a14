// tpsc eval [--pipelines a.yaml,b.yaml] [--objects box,juice] [--seeds 1,2] [--frames N]
//           [--particles 50,100,200] [--set k=v]... [--out DIR] [--json]
//           [--convergence [--offset dx,dy,dz,droll,dpitch,dyaw]]
// tpsc eval --corpus SPEC [--work DIR] [--only REGEX] [--split tune|holdout]
//           [--trackers tpsc,pcl,cuda] [--frames N] [--seed S] [--set k=v]... [--keep-frames]
//           [--json FILE] [--out DIR]        (corpus_eval.h)
// Runs every pipeline on every object and seed through fw::Pipeline and prints the paper's
// Table III (or, with --particles, Table IV) as Markdown; --convergence starts each tracker from
// an offset pose and writes the error over time (paper Fig. 7).
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "common.h"
#include "corpus_eval.h"
#include "run_util.h"
#include "tpsc/evaluation/plot.h"

namespace {

using nlohmann::json;

struct EvalArgs {
  std::string pipelines = "pipelines/only3d.yaml,pipelines/color3d.yaml";
  std::string objects = "box,juice,milk,kinectbox";
  std::string seeds = "1";
  std::string particles;
  int frames = -1;
  std::vector<std::string> sets;
  std::string out;
  bool json_out = false;
  bool convergence = false;
  std::string offset = "0.03,-0.02,0.01,0,0,0.35";
  std::string source = "source";
  std::string json_file;  // --json FILE (corpus)
  tpsc::cli::CorpusEvalOptions corpus;
  std::uint64_t corpus_seed = 0;
};

using tpsc::cli::split_list;

std::string stem(const std::string& path) {
  std::string s = path.substr(path.find_last_of('/') + 1);
  const auto dot = s.rfind('.');
  return dot == std::string::npos ? s : s.substr(0, dot);
}

// mkdir -p: false when the folder does not exist afterwards.
bool make_dirs(const std::string& path) {
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  return std::filesystem::is_directory(path, ec);
}

double num(const json& j, const char* a, const char* b = nullptr) {
  const json* p = &j;
  if (!p->contains(a)) return std::numeric_limits<double>::quiet_NaN();
  p = &(*p)[a];
  if (b) {
    if (!p->is_object() || !p->contains(b)) return std::numeric_limits<double>::quiet_NaN();
    p = &(*p)[b];
  }
  return p->is_number() ? p->get<double>() : std::numeric_limits<double>::quiet_NaN();
}

// One tracker's metrics on one run (object, seed, K).
struct RunRow {
  std::string object, tracker, pipeline, eval_node, run_dir;
  std::uint64_t seed = 0;
  int particles_arg = 0;  // 0: the pipeline's own
  json metrics;
};

struct Agg {
  int runs = 0;
  double kmin = 1e18, kavg = 0, kmax = 0;
  double rms[6] = {0, 0, 0, 0, 0, 0};
  double tracked = 0, ms = 0;
  int failed = 0;
};

std::string fmt2(double v, int prec = 1) {
  if (!std::isfinite(v)) return "n/a";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

namespace fw = tpsc::fw;

// What the table mode runs: the lists of --pipelines, --objects, --seeds, --particles, --offset
// and the output folder.
struct EvalPlan {
  std::vector<std::string> pipelines, objects;
  std::vector<std::uint64_t> seeds;
  std::vector<int> ks;  // particle counts; {0}: the pipelines' own
  std::vector<double> offset;
  std::string base;                                              // output folder ("" = none)
  std::map<std::string, std::vector<std::string>> filter_nodes;  // by pipeline
};

EvalPlan make_plan(const EvalArgs& a) {
  EvalPlan plan;
  plan.pipelines = split_list(a.pipelines);
  plan.objects = split_list(a.objects);
  for (const auto& s : split_list(a.seeds)) plan.seeds.push_back(std::stoull(s));
  for (const auto& s : split_list(a.particles)) plan.ks.push_back(std::stoi(s));
  if (plan.ks.empty()) plan.ks.push_back(0);
  if (plan.pipelines.empty() || plan.objects.empty() || plan.seeds.empty())
    throw std::invalid_argument("eval: --pipelines, --objects and --seeds must not be empty");
  for (const auto& s : split_list(a.offset)) plan.offset.push_back(std::stod(s));
  if (a.convergence && plan.offset.size() != 6)
    throw std::invalid_argument("eval: --offset needs 6 numbers");
  plan.base = a.out;
  if (plan.base.empty() && a.convergence) {
    char tmpl[] = "/tmp/tpsc_eval_XXXXXX";
    if (!mkdtemp(tmpl)) throw std::runtime_error("eval: cannot create a temporary directory");
    plan.base = tmpl;
  }
  if (!plan.base.empty() && !make_dirs(plan.base))
    throw std::runtime_error("eval: cannot create " + plan.base);
  return plan;
}

// Validates every pipeline once before the long loop (a typo fails in a second) and finds its
// filter nodes (those --particles and --convergence set).
void validate_pipelines(const EvalArgs& a, EvalPlan& plan) {
  for (const auto& p : plan.pipelines) {
    auto pl = fw::Pipeline::load(p, tpsc::cli::registry(), fw::RunOptions{});
    const auto names = pl.node_names();
    for (const auto& n : names)
      if (n.rfind("filter", 0) == 0) plan.filter_nodes[p].push_back(n);
    if (std::find(names.begin(), names.end(), a.source) == names.end())
      throw fw::ConfigError(p + ": no node named '" + a.source + "' (set --source)");
    if (plan.filter_nodes[p].empty() && (a.convergence || plan.ks[0] != 0))
      throw fw::ConfigError(p +
                            ": no node whose name starts with 'filter' to set "
                            "particles/init_offset on");
  }
}

// One run's options: the object, particle count, start offset, seed and output folder.
fw::RunOptions run_options(const EvalArgs& a, const EvalPlan& plan, const std::string& p,
                           const std::string& obj, int k, std::uint64_t seed,
                           std::string& run_dir) {
  fw::RunOptions o;
  o.overrides = a.sets;
  o.overrides.push_back(a.source + ".object=" + obj);
  for (const auto& f : plan.filter_nodes.at(p)) {
    if (k > 0) o.overrides.push_back(f + ".particles=" + std::to_string(k));
    if (a.convergence) {
      std::string v = f + ".init_offset=[";
      for (int i = 0; i < 6; ++i) v += (i ? "," : "") + fmt2(plan.offset[i], 6);
      o.overrides.push_back(v + "]");
    }
  }
  if (a.frames > 0) o.frames = a.frames;
  o.seed = seed;
  o.progress = false;
  o.quiet = true;
  if (!plan.base.empty()) {
    run_dir = plan.base + "/runs/" + stem(p) + "_" + obj + "_s" + std::to_string(seed) +
              (k > 0 ? "_k" + std::to_string(k) : "");
    if (!make_dirs(run_dir)) throw std::runtime_error("eval: cannot create " + run_dir);
    o.out_dir = run_dir;
  }
  return o;
}

std::string rms_summary(const RunRow& row) {
  const json& m = row.metrics;
  return " " + row.tracker + ": " + fmt2(num(m, "rms_mm", "x")) + "/" +
         fmt2(num(m, "rms_mm", "y")) + "/" + fmt2(num(m, "rms_mm", "z")) + " mm " +
         fmt2(num(m, "rms_deg", "roll")) + "/" + fmt2(num(m, "rms_deg", "pitch")) + "/" +
         fmt2(num(m, "rms_deg", "yaw")) + " deg tracked " + fmt2(num(m, "tracked_fraction"), 3) +
         ";";
}

// Runs one pipeline on one object, seed and K; appends a row per tpsc.sink.evaluation node (or one
// with the error). False when the run failed.
bool run_one(const EvalArgs& a, const EvalPlan& plan, const std::string& p, const std::string& obj,
             int k, std::uint64_t seed, std::vector<RunRow>& rows) {
  std::string run_dir;
  const fw::RunOptions o = run_options(a, plan, p, obj, k, seed, run_dir);
  json m;
  std::string error;
  try {
    auto pl = fw::Pipeline::load(p, tpsc::cli::registry(), o);
    m = json::parse(pl.run().metrics_json);
  } catch (const fw::ConfigError&) {
    std::fprintf(stderr, "\n");
    throw;
  } catch (const std::exception& e) {
    error = e.what();
  }
  if (!error.empty()) {
    std::fprintf(stderr, "FAILED: %s\n", error.c_str());
    rows.push_back(RunRow{obj, stem(p), p, "", run_dir, seed, k, json{{"error", error}}});
    return false;
  }
  std::vector<std::string> evals;
  for (auto it = m["stages"].begin(); it != m["stages"].end(); ++it)
    if (it.value().value("type", "") == "tpsc.sink.evaluation") evals.push_back(it.key());
  const std::string pname = m.value("pipeline", "").empty() ? stem(p) : m.value("pipeline", "");
  std::string summary;
  for (const auto& e : evals) {
    RunRow row{obj,          evals.size() > 1 ? pname + "/" + e : pname, p, e, run_dir, seed, k,
               m["nodes"][e]};
    summary += rms_summary(row);
    rows.push_back(std::move(row));
  }
  if (evals.empty()) summary = " (no tpsc.sink.evaluation node: nothing to score)";
  std::fprintf(stderr, "%.1f fps%s\n", num(m, "fps"), summary.c_str());
  return true;
}

// Every object x K x pipeline x seed, in that order; the number of failed runs.
int run_all(const EvalArgs& a, const EvalPlan& plan, std::vector<RunRow>& rows) {
  const std::size_t total =
      plan.pipelines.size() * plan.objects.size() * plan.seeds.size() * plan.ks.size();
  std::size_t done = 0;
  int failures = 0;
  for (const auto& obj : plan.objects)
    for (int k : plan.ks)
      for (const auto& p : plan.pipelines)
        for (auto seed : plan.seeds) {
          ++done;
          std::fprintf(stderr, "tpsc eval: [%zu/%zu] %s object=%s seed=%llu%s ... ", done, total,
                       stem(p).c_str(), obj.c_str(), static_cast<unsigned long long>(seed),
                       k > 0 ? (" particles=" + std::to_string(k)).c_str() : "");
          std::fflush(stderr);
          if (!run_one(a, plan, p, obj, k, seed, rows)) ++failures;
        }
  return failures;
}

// The rows aggregated over seeds (mean of the RMS values, min/mean/max of the particle counts),
// by object | tracker | K in run order.
struct Table {
  std::vector<std::string> keys;
  std::map<std::string, Agg> agg;
  std::map<std::string, std::array<std::string, 2>> label;  // object, tracker
  std::map<std::string, int> key_k;
};

void add_to(Agg& g, const json& metrics) {
  ++g.runs;
  g.kmin = std::min(g.kmin, num(metrics, "particles", "min"));
  g.kavg += num(metrics, "particles", "avg");
  g.kmax = std::max(g.kmax, num(metrics, "particles", "max"));
  const char* ax[3] = {"x", "y", "z"};
  const char* rx[3] = {"roll", "pitch", "yaw"};
  for (int i = 0; i < 3; ++i) {
    g.rms[i] += num(metrics, "rms_mm", ax[i]);
    g.rms[3 + i] += num(metrics, "rms_deg", rx[i]);
  }
  g.tracked += num(metrics, "tracked_fraction");
  g.ms += num(metrics, "ms_per_frame", "median");
}

Table aggregate(const std::vector<RunRow>& rows) {
  Table t;
  for (const auto& r : rows) {
    const std::string key = r.object + "|" + r.tracker + "|" + std::to_string(r.particles_arg);
    if (!t.agg.count(key)) {
      t.keys.push_back(key);
      t.label[key] = {r.object, r.tracker};
      t.key_k[key] = r.particles_arg;
    }
    Agg& g = t.agg[key];
    if (r.metrics.contains("error"))
      ++g.failed;
    else
      add_to(g, r.metrics);
  }
  return t;
}

// The Markdown table (Table III, or with particle counts Table IV) and its JSON rows.
std::string table_markdown(const EvalArgs& a, const EvalPlan& plan, Table& t, json& table) {
  const bool table4 = plan.ks.size() > 1 || plan.ks[0] != 0;
  std::string md =
      table4 ? "Table IV layout: RMS error per particle count (mean over seeds " + a.seeds + ")\n\n"
             : "Table III layout: RMS error per axis (mean over seeds " + a.seeds + ")\n\n";
  md +=
      "| Object | Tracker | #Particles min–avg–max | X mm | Y mm | Z mm | Roll ° | Pitch ° | "
      "Yaw ° | tracked | ms/frame |\n";
  md += "|---|---|---|---|---|---|---|---|---|---|---|\n";
  table = json::array();
  for (const auto& key : t.keys) {
    const Agg& g = t.agg[key];
    const auto& [obj, tracker] = t.label[key];
    json jr = {{"object", obj}, {"tracker", tracker}, {"runs", g.runs}, {"failed", g.failed}};
    if (t.key_k[key] > 0) jr["particles_arg"] = t.key_k[key];
    if (g.runs == 0) {
      md += "| " + obj + " | " + tracker + " | failed ||||||||\n";
      table.push_back(jr);
      continue;
    }
    const double n = g.runs;
    md += "| " + obj + " | " + tracker + " | " + fmt2(g.kmin, 0) + "–" + fmt2(g.kavg / n, 0) + "–" +
          fmt2(g.kmax, 0) + " |";
    for (int i = 0; i < 6; ++i) md += " " + fmt2(g.rms[i] / n, i < 3 ? 1 : 2) + " |";
    md += " " + fmt2(100 * g.tracked / n, 1) + "% | " + fmt2(g.ms / n, 1) + " |\n";
    jr["particles"] = {{"min", g.kmin}, {"avg", g.kavg / n}, {"max", g.kmax}};
    jr["rms_mm"] = {{"x", g.rms[0] / n}, {"y", g.rms[1] / n}, {"z", g.rms[2] / n}};
    jr["rms_deg"] = {{"roll", g.rms[3] / n}, {"pitch", g.rms[4] / n}, {"yaw", g.rms[5] / n}};
    jr["tracked_fraction"] = g.tracked / n;
    jr["ms_per_frame_median"] = g.ms / n;
    table.push_back(jr);
  }
  return md;
}

json runs_json(const std::vector<RunRow>& rows) {
  json runs = json::array();
  for (const auto& r : rows)
    runs.push_back({{"object", r.object},
                    {"tracker", r.tracker},
                    {"pipeline", r.pipeline},
                    {"seed", r.seed},
                    {"particles_arg", r.particles_arg},
                    {"out", r.run_dir},
                    {"metrics", r.metrics}});
  return runs;
}

// convergence.csv (every run) and the plot's data blocks (the first seed's), from each run's
// errors.csv; the plotted series' names.
std::vector<std::string> write_convergence_data(const EvalPlan& plan,
                                                const std::vector<RunRow>& rows,
                                                const std::string& csv, const std::string& data) {
  std::ofstream c(csv);
  if (!c) throw std::runtime_error("eval: cannot write " + csv);
  c << "frame,object,tracker,seed,translation_error_mm,rotation_error_deg\n";
  std::vector<std::string> series;  // one data block per tracker/object (first seed)
  std::ofstream d(data);
  for (const auto& r : rows) {
    if (r.eval_node.empty()) continue;
    std::ifstream e(r.run_dir + "/" + r.eval_node + "/errors.csv");
    if (!e) continue;
    std::string line;
    std::getline(e, line);  // header
    const bool plot = r.seed == plan.seeds.front();
    if (plot) {
      d << "# " << r.tracker << " " << r.object << "\n";
      series.push_back(r.tracker + (plan.objects.size() > 1 ? " / " + r.object : ""));
    }
    while (std::getline(e, line)) {
      std::vector<std::string> f;
      std::stringstream ss(line);
      std::string item;
      while (std::getline(ss, item, ',')) f.push_back(item);
      if (f.size() < 11) continue;
      c << f[0] << "," << r.object << "," << r.tracker << "," << r.seed << "," << f[9] << ","
        << f[10] << "\n";
      if (plot) d << f[0] << " " << f[9] << " " << f[10] << "\n";
    }
    if (plot) d << "\n\n";
  }
  return series;
}

std::string convergence_script(const EvalArgs& a, const std::string& base, const std::string& data,
                               const std::vector<std::string>& series) {
  std::string s = "set terminal pngcairo size 1400,550 font ',10'\nset output " +
                  tpsc::eval::gp_quote(base + "/convergence.png") +
                  "\nset multiplot layout 1,2 title 'Convergence from an offset start (" +
                  a.offset + ")'\nset grid\nset xlabel 'frame'\nset key top right\n";
  const std::string q = tpsc::eval::gp_quote(data);
  for (int panel = 0; panel < 2; ++panel) {
    s += panel == 0 ? "set ylabel 'translation error [mm]'\nset logscale y\nplot "
                    : "set ylabel 'rotation error [deg]'\nplot ";
    for (std::size_t i = 0; i < series.size(); ++i)
      s += (i ? ", " : "") + q + " index " + std::to_string(i) +
           " u 1:" + std::to_string(panel == 0 ? 2 : 3) + " w l lw 1.5 t " +
           tpsc::eval::gp_quote(series[i]);
    s += "\n";
  }
  return s + "unset multiplot\n";
}

// Convergence: the error over time per tracker (convergence.csv, convergence.png).
void write_convergence(const EvalArgs& a, const EvalPlan& plan, const std::vector<RunRow>& rows,
                       json& doc, std::string& md) {
  const std::string csv = plan.base + "/convergence.csv";
  const std::string data = plan.base + "/convergence_plot.txt";
  const auto series = write_convergence_data(plan, rows, csv, data);
  std::string err;
  if (series.empty())
    tpsc::cli::print_warning("eval: no errors.csv found; convergence.png not drawn");
  else if (!tpsc::eval::run_gnuplot(convergence_script(a, plan.base, data, series), &err))
    tpsc::cli::print_warning("eval: " + err);
  doc["convergence_csv"] = csv;
  md += "\nConvergence: " + csv + (series.empty() ? "" : ", " + plan.base + "/convergence.png") +
        "\n";
}

// The tables over pipelines x objects x seeds (x particle counts).
int run_table_eval(const EvalArgs& a) {
  EvalPlan plan = make_plan(a);
  validate_pipelines(a, plan);
  std::vector<RunRow> rows;
  const int failures = run_all(a, plan, rows);
  Table t = aggregate(rows);
  json table;
  std::string md = table_markdown(a, plan, t, table);
  json doc = {{"table", table}, {"runs", runs_json(rows)}};
  if (a.convergence) write_convergence(a, plan, rows, doc, md);
  if (a.json_out)
    std::printf("%s\n", doc.dump(2).c_str());
  else
    std::fputs(md.c_str(), stdout);
  if (!a.out.empty()) {
    // Whole or not at all (temp file + rename): a killed eval leaves no half report.
    fw::write_file_atomic(a.out + "/eval.md", md);
    fw::write_file_atomic(a.out + "/eval.json", doc.dump(2) + "\n");
  }
  return failures ? static_cast<int>(tpsc::cli::kRuntimeError) : static_cast<int>(tpsc::cli::kOk);
}

// The options that only one of the two modes takes.
struct ModeOptions {
  CLI::Option* json = nullptr;
  CLI::Option* corpus = nullptr;
  CLI::Option* seed = nullptr;
};

// The table mode's options (and --json, which both modes take); returns --json.
CLI::Option* add_table_options(CLI::App* sub, EvalArgs& a) {
  sub->add_option("--pipelines", a.pipelines, "Comma-separated pipeline files")
      ->capture_default_str();
  sub->add_option("--objects", a.objects, "Comma-separated objects (set as source.object)")
      ->capture_default_str();
  sub->add_option("--seeds", a.seeds, "Comma-separated seeds")->capture_default_str();
  sub->add_option("--frames", a.frames, "Frames per run (default: the pipeline's)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--particles", a.particles,
                  "Comma-separated particle counts (filter*.particles): Table IV layout");
  sub->add_option("--set", a.sets, "Extra override node.param=value (repeatable)")
      ->allow_extra_args(false);
  sub->add_option("--out", a.out, "Write eval.md, eval.json (and per-run outputs) here");
  auto* json_opt = sub->add_option("--json", a.json_file,
                                   "Print eval.json instead of Markdown; with --corpus: write "
                                   "every number to FILE")
                       ->expected(0, 1);
  sub->add_flag("--convergence", a.convergence,
                "Start from an offset pose (filter*.init_offset); write convergence.csv/png");
  sub->add_option("--offset", a.offset,
                  "Convergence start offset dx,dy,dz[m],droll,dpitch,dyaw[rad]")
      ->capture_default_str();
  sub->add_option("--source", a.source, "Name of the source node")->capture_default_str();
  return json_opt;
}

ModeOptions add_corpus_options(CLI::App* sub, EvalArgs& a) {
  ModeOptions m;
  m.corpus = sub->add_option(
      "--corpus", a.corpus.spec,
      "Robustness corpus spec (YAML): build, run and score every entry (docs/robustness.md)");
  sub->add_option("--data", a.corpus.data,
                  "Corpus: the real data (scenes; default: the spec's data_dir)");
  sub->add_option("--work", a.corpus.work,
                  "Corpus: built sequences (default <tmp>/tpsc-corpus/<spec name>)");
  sub->add_option("--only", a.corpus.only, "Corpus: entries whose name matches this regex");
  sub->add_option("--split", a.corpus.split, "Corpus: only the tune or the holdout entries");
  sub->add_option("--start", a.corpus.start,
                  "Corpus: groundtruth (default) or detect (TPSC starts from its detector, no "
                  "stage sees the ground truth; PCL's tracker is skipped)");
  sub->add_option("--trackers", a.corpus.trackers, "Corpus: of tpsc, pcl, cuda")
      ->capture_default_str();
  m.seed = sub->add_option("--seed", a.corpus_seed, "Corpus: the runs' seed");
  sub->add_flag("--keep-frames", a.corpus.keep_frames,
                "Corpus: keep each built sequence's frames (~4.9 MB each)");
  return m;
}

int run_corpus_mode(EvalArgs& a, const ModeOptions& m) {
  if (m.json->count() && a.json_file.empty())
    throw std::invalid_argument("eval: --json needs a FILE with --corpus");
  a.corpus.json = a.json_file;
  a.corpus.frames = a.frames;
  a.corpus.sets = a.sets;
  a.corpus.out = a.out;
  if (m.seed->count()) a.corpus.seed = a.corpus_seed;
  return tpsc::cli::run_corpus_eval(a.corpus);
}

tpsc::cli::CommandRegistrar reg("eval", [](CLI::App& app, int& rc) {
  auto a = std::make_shared<EvalArgs>();
  auto* sub = app.add_subcommand(
      "eval", "Run pipelines over objects and seeds; print the paper's Tables III/IV");
  CLI::Option* json_opt = add_table_options(sub, *a);
  ModeOptions m = add_corpus_options(sub, *a);
  m.json = json_opt;
  // Two modes: the corpus, or the tables over pipelines x objects x seeds.
  for (const char* o : {"--pipelines", "--objects", "--seeds", "--particles", "--convergence",
                        "--offset", "--source"})
    m.corpus->excludes(sub->get_option(o));
  for (const char* o : {"--data", "--work", "--only", "--split", "--start", "--trackers", "--seed",
                        "--keep-frames"})
    sub->get_option(o)->needs(m.corpus);
  sub->callback([a, &rc, m] {
    if (m.corpus->count()) {
      tpsc::cli::guarded(rc, [&] { return run_corpus_mode(*a, m); });
      return;
    }
    a->json_out = m.json->count() > 0;
    tpsc::cli::guarded(rc, [&] { return run_table_eval(*a); });
  });
});

}  // namespace
