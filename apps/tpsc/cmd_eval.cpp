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

tpsc::cli::CommandRegistrar reg("eval", [](CLI::App& app, int& rc) {
  auto a = std::make_shared<EvalArgs>();
  auto* sub = app.add_subcommand(
      "eval", "Run pipelines over objects and seeds; print the paper's Tables III/IV");
  sub->add_option("--pipelines", a->pipelines, "Comma-separated pipeline files")
      ->capture_default_str();
  sub->add_option("--objects", a->objects, "Comma-separated objects (set as source.object)")
      ->capture_default_str();
  sub->add_option("--seeds", a->seeds, "Comma-separated seeds")->capture_default_str();
  sub->add_option("--frames", a->frames, "Frames per run (default: the pipeline's)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--particles", a->particles,
                  "Comma-separated particle counts (filter*.particles): Table IV layout");
  sub->add_option("--set", a->sets, "Extra override node.param=value (repeatable)")
      ->allow_extra_args(false);
  sub->add_option("--out", a->out, "Write eval.md, eval.json (and per-run outputs) here");
  auto* json_opt = sub->add_option("--json", a->json_file,
                                   "Print eval.json instead of Markdown; with --corpus: write "
                                   "every number to FILE")
                       ->expected(0, 1);
  sub->add_flag("--convergence", a->convergence,
                "Start from an offset pose (filter*.init_offset); write convergence.csv/png");
  sub->add_option("--offset", a->offset,
                  "Convergence start offset dx,dy,dz[m],droll,dpitch,dyaw[rad]")
      ->capture_default_str();
  sub->add_option("--source", a->source, "Name of the source node")->capture_default_str();
  auto* corpus_opt = sub->add_option(
      "--corpus", a->corpus.spec,
      "Robustness corpus spec (YAML): build, run and score every entry (docs/robustness.md)");
  sub->add_option("--data", a->corpus.data,
                  "Corpus: the real data (scenes; default: the spec's data_dir)");
  sub->add_option("--work", a->corpus.work,
                  "Corpus: built sequences (default <tmp>/tpsc-corpus/<spec name>)");
  sub->add_option("--only", a->corpus.only, "Corpus: entries whose name matches this regex");
  sub->add_option("--split", a->corpus.split, "Corpus: only the tune or the holdout entries");
  sub->add_option("--start", a->corpus.start,
                  "Corpus: groundtruth (default) or detect (TPSC starts from its detector, no "
                  "stage sees the ground truth; PCL's tracker is skipped)");
  sub->add_option("--trackers", a->corpus.trackers, "Corpus: of tpsc, pcl, cuda")
      ->capture_default_str();
  auto* seed_opt = sub->add_option("--seed", a->corpus_seed, "Corpus: the runs' seed");
  sub->add_flag("--keep-frames", a->corpus.keep_frames,
                "Corpus: keep each built sequence's frames (~4.9 MB each)");
  // Two modes: the corpus, or the tables over pipelines x objects x seeds.
  for (const char* o : {"--pipelines", "--objects", "--seeds", "--particles", "--convergence",
                        "--offset", "--source"})
    corpus_opt->excludes(sub->get_option(o));
  for (const char* o : {"--data", "--work", "--only", "--split", "--start", "--trackers", "--seed",
                        "--keep-frames"})
    sub->get_option(o)->needs(corpus_opt);
  sub->callback([a, &rc, json_opt, corpus_opt, seed_opt] {
    if (corpus_opt->count()) {
      tpsc::cli::guarded(rc, [&]() -> int {
        if (json_opt->count() && a->json_file.empty())
          throw std::invalid_argument("eval: --json needs a FILE with --corpus");
        a->corpus.json = a->json_file;
        a->corpus.frames = a->frames;
        a->corpus.sets = a->sets;
        a->corpus.out = a->out;
        if (seed_opt->count()) a->corpus.seed = a->corpus_seed;
        return tpsc::cli::run_corpus_eval(a->corpus);
      });
      return;
    }
    a->json_out = json_opt->count() > 0;
    tpsc::cli::guarded(rc, [&]() -> int {
      namespace fw = tpsc::fw;
      auto& registry = tpsc::cli::registry();
      const auto pipelines = split_list(a->pipelines), objects = split_list(a->objects);
      std::vector<std::uint64_t> seeds;
      for (const auto& s : split_list(a->seeds)) seeds.push_back(std::stoull(s));
      std::vector<int> ks;
      for (const auto& s : split_list(a->particles)) ks.push_back(std::stoi(s));
      if (ks.empty()) ks.push_back(0);
      if (pipelines.empty() || objects.empty() || seeds.empty())
        throw std::invalid_argument("eval: --pipelines, --objects and --seeds must not be empty");
      std::vector<double> offset;
      for (const auto& s : split_list(a->offset)) offset.push_back(std::stod(s));
      if (a->convergence && offset.size() != 6)
        throw std::invalid_argument("eval: --offset needs 6 numbers");

      std::string base = a->out;
      if (base.empty() && a->convergence) {
        char tmpl[] = "/tmp/tpsc_eval_XXXXXX";
        if (!mkdtemp(tmpl)) throw std::runtime_error("eval: cannot create a temporary directory");
        base = tmpl;
      }
      if (!base.empty() && !make_dirs(base))
        throw std::runtime_error("eval: cannot create " + base);

      // Validate every pipeline once before the long loop: a typo fails in a second.
      std::map<std::string, std::vector<std::string>> filter_nodes;
      for (const auto& p : pipelines) {
        fw::RunOptions o;
        auto pl = fw::Pipeline::load(p, registry, o);
        for (const auto& n : pl.node_names())
          if (n.rfind("filter", 0) == 0) filter_nodes[p].push_back(n);
        const auto names = pl.node_names();
        if (std::find(names.begin(), names.end(), a->source) == names.end())
          throw fw::ConfigError(p + ": no node named '" + a->source + "' (set --source)");
        if (filter_nodes[p].empty() && (a->convergence || ks[0] != 0))
          throw fw::ConfigError(p +
                                ": no node whose name starts with 'filter' to set "
                                "particles/init_offset on");
      }

      std::vector<RunRow> rows;
      const std::size_t total = pipelines.size() * objects.size() * seeds.size() * ks.size();
      std::size_t done = 0;
      int failures = 0;
      for (const auto& obj : objects)
        for (int k : ks)
          for (const auto& p : pipelines)
            for (auto seed : seeds) {
              ++done;
              fw::RunOptions o;
              o.overrides = a->sets;
              o.overrides.push_back(a->source + ".object=" + obj);
              for (const auto& f : filter_nodes[p]) {
                if (k > 0) o.overrides.push_back(f + ".particles=" + std::to_string(k));
                if (a->convergence) {
                  std::string v = f + ".init_offset=[";
                  for (int i = 0; i < 6; ++i) v += (i ? "," : "") + fmt2(offset[i], 6);
                  o.overrides.push_back(v + "]");
                }
              }
              if (a->frames > 0) o.frames = a->frames;
              o.seed = seed;
              o.progress = false;
              o.quiet = true;
              std::string run_dir;
              if (!base.empty()) {
                run_dir = base + "/runs/" + stem(p) + "_" + obj + "_s" + std::to_string(seed) +
                          (k > 0 ? "_k" + std::to_string(k) : "");
                if (!make_dirs(run_dir)) throw std::runtime_error("eval: cannot create " + run_dir);
                o.out_dir = run_dir;
              }
              std::fprintf(stderr, "tpsc eval: [%zu/%zu] %s object=%s seed=%llu%s ... ", done,
                           total, stem(p).c_str(), obj.c_str(),
                           static_cast<unsigned long long>(seed),
                           k > 0 ? (" particles=" + std::to_string(k)).c_str() : "");
              std::fflush(stderr);
              json m;
              std::string error;
              try {
                auto pl = fw::Pipeline::load(p, registry, o);
                const fw::RunResult r = pl.run();
                m = json::parse(r.metrics_json);
              } catch (const fw::ConfigError&) {
                std::fprintf(stderr, "\n");
                throw;
              } catch (const std::exception& e) {
                error = e.what();
              }
              if (!error.empty()) {
                ++failures;
                std::fprintf(stderr, "FAILED: %s\n", error.c_str());
                RunRow row{obj, stem(p), p, "", run_dir, seed, k, json{{"error", error}}};
                rows.push_back(row);
                continue;
              }
              std::vector<std::string> evals;
              for (auto it = m["stages"].begin(); it != m["stages"].end(); ++it)
                if (it.value().value("type", "") == "tpsc.evaluation") evals.push_back(it.key());
              const std::string pname =
                  m.value("pipeline", "").empty() ? stem(p) : m.value("pipeline", "");
              std::string summary;
              for (const auto& e : evals) {
                RunRow row{obj,     evals.size() > 1 ? pname + "/" + e : pname,
                           p,       e,
                           run_dir, seed,
                           k,       m["nodes"][e]};
                summary += " " + row.tracker + ": " + fmt2(num(row.metrics, "rms_mm", "x")) + "/" +
                           fmt2(num(row.metrics, "rms_mm", "y")) + "/" +
                           fmt2(num(row.metrics, "rms_mm", "z")) + " mm " +
                           fmt2(num(row.metrics, "rms_deg", "roll")) + "/" +
                           fmt2(num(row.metrics, "rms_deg", "pitch")) + "/" +
                           fmt2(num(row.metrics, "rms_deg", "yaw")) + " deg tracked " +
                           fmt2(num(row.metrics, "tracked_fraction"), 3) + ";";
                rows.push_back(std::move(row));
              }
              if (evals.empty()) summary = " (no tpsc.evaluation node: nothing to score)";
              std::fprintf(stderr, "%.1f fps%s\n", num(m, "fps"), summary.c_str());
            }

      // Aggregate over seeds: mean of the RMS values, min/mean/max of the particle counts.
      std::vector<std::string> keys;  // object | tracker | k, in run order
      std::map<std::string, Agg> agg;
      std::map<std::string, std::array<std::string, 2>> label;
      std::map<std::string, int> key_k;
      for (const auto& r : rows) {
        const std::string key = r.object + "|" + r.tracker + "|" + std::to_string(r.particles_arg);
        if (!agg.count(key)) {
          keys.push_back(key);
          label[key] = {r.object, r.tracker};
          key_k[key] = r.particles_arg;
        }
        Agg& g = agg[key];
        if (r.metrics.contains("error")) {
          ++g.failed;
          continue;
        }
        ++g.runs;
        g.kmin = std::min(g.kmin, num(r.metrics, "particles", "min"));
        g.kavg += num(r.metrics, "particles", "avg");
        g.kmax = std::max(g.kmax, num(r.metrics, "particles", "max"));
        const char* ax[3] = {"x", "y", "z"};
        const char* rx[3] = {"roll", "pitch", "yaw"};
        for (int i = 0; i < 3; ++i) {
          g.rms[i] += num(r.metrics, "rms_mm", ax[i]);
          g.rms[3 + i] += num(r.metrics, "rms_deg", rx[i]);
        }
        g.tracked += num(r.metrics, "tracked_fraction");
        g.ms += num(r.metrics, "ms_per_frame", "median");
      }
      const bool table4 = ks.size() > 1 || ks[0] != 0;
      std::string md;
      md += table4 ? "Table IV layout: RMS error per particle count (mean over seeds " + a->seeds +
                         ")\n\n"
                   : "Table III layout: RMS error per axis (mean over seeds " + a->seeds + ")\n\n";
      md +=
          "| Object | Tracker | #Particles min–avg–max | X mm | Y mm | Z mm | Roll ° | Pitch ° | "
          "Yaw ° | tracked | ms/frame |\n";
      md += "|---|---|---|---|---|---|---|---|---|---|---|\n";
      json table = json::array();
      for (const auto& key : keys) {
        const Agg& g = agg[key];
        const auto& [obj, tracker] = label[key];
        json jr = {{"object", obj}, {"tracker", tracker}, {"runs", g.runs}, {"failed", g.failed}};
        if (key_k[key] > 0) jr["particles_arg"] = key_k[key];
        if (g.runs == 0) {
          md += "| " + obj + " | " + tracker + " | failed ||||||||\n";
          table.push_back(jr);
          continue;
        }
        const double n = g.runs;
        md += "| " + obj + " | " + tracker + " | " + fmt2(g.kmin, 0) + "–" + fmt2(g.kavg / n, 0) +
              "–" + fmt2(g.kmax, 0) + " |";
        for (int i = 0; i < 6; ++i) md += " " + fmt2(g.rms[i] / n, i < 3 ? 1 : 2) + " |";
        md += " " + fmt2(100 * g.tracked / n, 1) + "% | " + fmt2(g.ms / n, 1) + " |\n";
        jr["particles"] = {{"min", g.kmin}, {"avg", g.kavg / n}, {"max", g.kmax}};
        jr["rms_mm"] = {{"x", g.rms[0] / n}, {"y", g.rms[1] / n}, {"z", g.rms[2] / n}};
        jr["rms_deg"] = {{"roll", g.rms[3] / n}, {"pitch", g.rms[4] / n}, {"yaw", g.rms[5] / n}};
        jr["tracked_fraction"] = g.tracked / n;
        jr["ms_per_frame_median"] = g.ms / n;
        table.push_back(jr);
      }
      json runs = json::array();
      for (const auto& r : rows)
        runs.push_back({{"object", r.object},
                        {"tracker", r.tracker},
                        {"pipeline", r.pipeline},
                        {"seed", r.seed},
                        {"particles_arg", r.particles_arg},
                        {"out", r.run_dir},
                        {"metrics", r.metrics}});
      json doc = {{"table", table}, {"runs", runs}};

      // Convergence: error over time per tracker from errors.csv of each run.
      if (a->convergence) {
        const std::string csv = base + "/convergence.csv";
        std::ofstream c(csv);
        if (!c) throw std::runtime_error("eval: cannot write " + csv);
        c << "frame,object,tracker,seed,translation_error_mm,rotation_error_deg\n";
        std::vector<std::string> series;  // one data block per tracker/object (first seed)
        std::string data = base + "/convergence_plot.txt";
        std::ofstream d(data);
        for (const auto& r : rows) {
          if (r.eval_node.empty()) continue;
          std::ifstream e(r.run_dir + "/" + r.eval_node + "/errors.csv");
          if (!e) continue;
          std::string line;
          std::getline(e, line);  // header
          const bool plot = r.seed == seeds.front();
          if (plot) {
            d << "# " << r.tracker << " " << r.object << "\n";
            series.push_back(r.tracker + (objects.size() > 1 ? " / " + r.object : ""));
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
        d.close();
        c.close();
        std::string s = "set terminal pngcairo size 1400,550 font ',10'\nset output " +
                        tpsc::eval::gp_quote(base + "/convergence.png") +
                        "\nset multiplot layout 1,2 title 'Convergence from an offset start (" +
                        a->offset + ")'\nset grid\nset xlabel 'frame'\nset key top right\n";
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
        s += "unset multiplot\n";
        std::string err;
        if (series.empty())
          tpsc::cli::print_warning("eval: no errors.csv found; convergence.png not drawn");
        else if (!tpsc::eval::run_gnuplot(s, &err))
          tpsc::cli::print_warning("eval: " + err);
        doc["convergence_csv"] = csv;
        md += "\nConvergence: " + csv + (series.empty() ? "" : ", " + base + "/convergence.png") +
              "\n";
      }

      if (a->json_out)
        std::printf("%s\n", doc.dump(2).c_str());
      else
        std::fputs(md.c_str(), stdout);
      if (!a->out.empty()) {
        // Whole or not at all (temp file + rename): a killed eval leaves no half report.
        tpsc::fw::write_file_atomic(a->out + "/eval.md", md);
        tpsc::fw::write_file_atomic(a->out + "/eval.json", doc.dump(2) + "\n");
      }
      return failures ? static_cast<int>(tpsc::cli::kRuntimeError)
                      : static_cast<int>(tpsc::cli::kOk);
    });
  });
});

}  // namespace
