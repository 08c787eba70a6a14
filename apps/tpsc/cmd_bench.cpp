// tpsc bench: likelihood evaluations per second and ms per frame (issue 3, item 7).
//   tpsc bench [--likelihood TYPE]... [--particles 150,500,2000] [--structure dense,hash]
//              [--scene synthetic|sampled] [--scene-points N] [--model-points M]
//              [--pipeline P | --no-pipeline] [--frames F] [--threads T] [--json]
// Likelihood models are created from the real plugin .so files (PluginRegistry +
// create_component), CPU and GPU (both kind Likelihood; a GPU model evaluates through its host
// entry point here) alike, so one run compares them on the same scene, model and particles.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "common.h"
#include "run_util.h"
#include "tpsc/sdk/geometry.h"
#include "tpsc/sdk/random.h"

namespace {

namespace sdk = tpsc::sdk;
namespace fw = tpsc::fw;
using Clock = std::chrono::steady_clock;

// Process CPU time [ms]: on a shared machine evaluations per CPU-second say what the code does
// when it gets the cores, wall-clock rates say what it got.
double cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

struct BenchArgs {
  std::vector<std::string> likelihoods;
  std::vector<int> particles{150, 500, 2000};
  std::vector<std::string> structures;  // empty: the component's default
  std::string scene = "auto";
  int scene_points = 0;  // > 0: sampled scene of this size
  int model_points = 0;  // > 0: model resampled to this size
  std::string lparams;   // extra YAML params for every likelihood
  std::string pipeline;
  bool no_pipeline = false;
  int frames = 30;
  int threads = 0;
  double min_time = 0.5;  // seconds per measurement
  std::uint64_t seed = 1;
  bool json = false;
};

// ---------------------------------------------------------------- scene, model, particles
struct Workload {
  std::string description;
  sdk::PointCloud scene;
  sdk::ObjectModel model;
  sdk::Pose pose;  // the object's true pose; particles are spread around it
  std::vector<std::pair<std::string, double>> preprocess_ms;  // stage -> ms (synthetic scene)
  double render_ms = 0;
};

float uni(std::uint64_t seed, std::uint32_t stream, std::uint32_t i) {
  return sdk::rng::uniform(seed, stream, i);
}

// A box (0.2 x 0.1 x 0.07 m, faces coloured) standing on a 1 m x 1 m table, sampled at random:
// `n` scene points in world, `m` model points in the box frame; three viewpoints above.
Workload sampled_workload(int n, int m, std::uint64_t seed) {
  Workload w;
  const float hx = 0.1f, hy = 0.05f, hz = 0.035f;
  const float area[6] = {4 * hy * hz, 4 * hy * hz, 4 * hx * hz,
                         4 * hx * hz, 4 * hx * hy, 4 * hx * hy};
  const std::uint8_t col[6][3] = {{220, 40, 40},  {40, 200, 60},  {40, 80, 220},
                                  {230, 210, 40}, {200, 60, 200}, {40, 200, 200}};
  float total = 0;
  for (float a : area) total += a;
  auto box_point = [&](std::uint32_t stream, std::uint32_t i, float p[3], float nn[3], int& face) {
    float u = uni(seed, stream, 3 * i) * total;
    face = 0;
    while (face < 5 && u > area[face]) u -= area[face++];
    const int k = face / 2;
    const float s = face % 2 == 0 ? 1.f : -1.f;
    const float h[3] = {hx, hy, hz};
    for (int c = 0; c < 3; ++c) {
      p[c] = (2 * uni(seed, stream, 3 * i + 1 + (c == (k + 1) % 3 ? 0 : 1)) - 1) * h[c];
      nn[c] = 0;
    }
    p[k] = s * h[k];
    nn[k] = s;
  };
  // Model.
  w.model.name = "sampled_box";
  w.model.half_extent = {hx, hy, hz};
  w.model.surface.frame_id = "object";
  for (int i = 0; i < m; ++i) {
    float p[3], nn[3];
    int f;
    box_point(11, static_cast<std::uint32_t>(i), p, nn, f);
    for (int c = 0; c < 3; ++c) {
      w.model.surface.xyz.push_back(p[c]);
      w.model.surface.normal.push_back(nn[c]);
      w.model.surface.rgb.push_back(col[f][c]);
    }
  }
  // Scene: 25 % on the box (the bottom face excluded), the rest on the table.
  w.pose.t = {0.0, 0.0, hz};
  const int nbox = n / 4;
  auto& s = w.scene;
  s.reserve(static_cast<std::size_t>(n), true, true);
  for (int i = 0; i < n; ++i) {
    float p[3], nn[3];
    std::uint8_t c3[3] = {150, 120, 90};
    if (i < nbox) {
      int f;
      box_point(12, static_cast<std::uint32_t>(i), p, nn, f);
      if (f == 5) {  // bottom face: put it on top instead
        f = 4;
        p[2] = hz;
        nn[2] = 1;
      }
      p[2] += hz;
      for (int c = 0; c < 3; ++c) c3[c] = col[f][c];
    } else {
      p[0] = uni(seed, 13, 2 * i) - 0.5f;
      p[1] = uni(seed, 13, 2 * i + 1) - 0.5f;
      p[2] = 0;
      nn[0] = nn[1] = 0;
      nn[2] = 1;
    }
    for (int c = 0; c < 3; ++c) {
      s.xyz.push_back(p[c]);
      s.normal.push_back(nn[c]);
      s.rgb.push_back(c3[c]);
    }
    s.sensor.push_back(static_cast<std::uint8_t>(i % 3));
  }
  s.viewpoints = {{1.2f, 0.f, 0.9f}, {-0.6f, 1.0f, 0.9f}, {-0.6f, -1.0f, 0.9f}};
  std::ostringstream d;
  d << "sampled box on a table: " << n << " scene points, " << m << " model points";
  w.description = d.str();
  return w;
}

using tpsc::cli::make_node;
using tpsc::cli::run_node;

// The built-in synthetic scene (tpsc.source.synthetic, 3 cameras) through the default preprocessing
// chain (fuse, crop around the true pose, voxel grid, normals), timed per stage.
Workload synthetic_workload(const fw::PluginRegistry& reg, int model_points, int frames) {
  Workload w;
  auto source = make_node(reg, "tpsc.source.synthetic", "{object: juice, cameras: 3}");
  auto fuse = make_node(reg, "tpsc.preprocessor.fuse", "{}");
  auto crop = make_node(reg, "tpsc.preprocessor.crop", "{radius: 0.25}");
  auto voxel = make_node(reg, "tpsc.preprocessor.voxel_grid", "{leaf: 0.005}");
  auto normals = make_node(reg, "tpsc.preprocessor.normals", "{radius: 0.015}");
  const char* names[4] = {"fuse", "crop", "voxel_grid", "normals"};
  double sums[4] = {0, 0, 0, 0};
  std::size_t raw = 0;
  frames = std::max(1, frames);
  for (int f = 0; f < frames; ++f) {
    auto t0 = Clock::now();
    auto src = run_node(*source, f, {});
    w.render_ms += ms_since(t0);
    if (!src.count("frame") || !src.count("groundtruth"))
      throw fw::RuntimeError("tpsc.source.synthetic gave no frame");
    const auto gt = std::static_pointer_cast<const sdk::GroundTruth>(src["groundtruth"].data);
    const auto frame = std::static_pointer_cast<const sdk::RgbdFrame>(src["frame"].data);
    raw = 0;
    for (const auto& v : frame->views) raw += v.size();
    // The crop centre: the true pose (as the filter's previous estimate would give).
    sdk::Estimate est;
    est.world_from_object = gt->world_from_object;
    std::map<std::string, sdk::FrameIO::Packet> in{{"frame", src["frame"]}};
    t0 = Clock::now();
    auto o1 = run_node(*fuse, f, in);
    sums[0] += ms_since(t0);
    in = {{"cloud", o1["cloud"]},
          {"estimate", {"Estimate", std::make_shared<const sdk::Estimate>(est)}}};
    t0 = Clock::now();
    auto o2 = run_node(*crop, f, in);
    sums[1] += ms_since(t0);
    t0 = Clock::now();
    auto o3 = run_node(*voxel, f, {{"cloud", o2["cloud"]}});
    sums[2] += ms_since(t0);
    t0 = Clock::now();
    auto o4 = run_node(*normals, f, {{"cloud", o3["cloud"]}});
    sums[3] += ms_since(t0);
    if (f == frames - 1) {
      w.scene = *std::static_pointer_cast<const sdk::PointCloud>(o4["cloud"].data);
      w.model = *std::static_pointer_cast<const sdk::ObjectModel>(src["model"].data);
      w.pose = gt->world_from_object;
    }
  }
  w.render_ms /= frames;
  for (int k = 0; k < 4; ++k) w.preprocess_ms.emplace_back(names[k], sums[k] / frames);
  if (model_points > 0 && static_cast<std::size_t>(model_points) < w.model.surface.size()) {
    // Keep every k-th point (deterministic) to reach the requested model size.
    sdk::PointCloud s;
    const auto& m = w.model.surface;
    const double step = double(m.size()) / model_points;
    for (int i = 0; i < model_points; ++i) {
      const std::size_t j = static_cast<std::size_t>(i * step);
      s.xyz.insert(s.xyz.end(), &m.xyz[3 * j], &m.xyz[3 * j] + 3);
      if (m.has_normals()) s.normal.insert(s.normal.end(), &m.normal[3 * j], &m.normal[3 * j] + 3);
      if (m.has_colors()) s.rgb.insert(s.rgb.end(), &m.rgb[3 * j], &m.rgb[3 * j] + 3);
    }
    w.model.surface = std::move(s);
  }
  std::ostringstream d;
  d << "tpsc.source.synthetic juice, 3 cameras: " << raw << " raw points/frame -> " << w.scene.size()
    << " after preprocessing; model " << w.model.surface.size() << " points";
  w.description = d.str();
  return w;
}

// Particles around the true pose: 1 cm and 2 degrees standard deviation (Philox draws).
sdk::ParticleSet make_particles(const sdk::Pose& pose, int n, std::uint64_t seed) {
  sdk::ParticleSet ps;
  ps.resize(static_cast<std::size_t>(n));
  const float q0[4] = {float(pose.q[0]), float(pose.q[1]), float(pose.q[2]), float(pose.q[3])};
  for (int i = 0; i < n; ++i) {
    float a[4], b[4];
    sdk::rng::normal4(seed, 77, static_cast<std::uint32_t>(i), 0, a);
    sdk::rng::normal4(seed, 77, static_cast<std::uint32_t>(i), 1, b);
    for (int k = 0; k < 3; ++k) ps.t[3 * i + k] = float(pose.t[k]) + 0.01f * a[k];
    const float w[3] = {0.035f * b[0], 0.035f * b[1], 0.035f * b[2]};
    float dq[4], q[4];
    sdk::geom::quat_from_rotvec(w, dq);
    sdk::geom::quat_mul(dq, q0, q);
    sdk::geom::quat_normalize(q);
    for (int k = 0; k < 4; ++k) ps.q[4 * i + k] = q[k];
  }
  return ps;
}

// ---------------------------------------------------------------- likelihood measurement
struct Row {
  std::string type, structure;
  int particles = 0;
  double visible = 0;  // per particle
  double evals_per_s = 0, ms_per_eval = 0, prepare_ms = 0;
  double evals_per_cpu_s = 0;  // per CPU-second (all threads' CPU time)
  double mean_distance = 0;
  std::string error;
};

std::vector<Row> bench_likelihood(const fw::PluginRegistry& reg, const BenchArgs& a,
                                  const Workload& w) {
  std::vector<Row> rows;
  for (const auto& type : a.likelihoods) {
    const sdk::ComponentInfo* info = reg.find(type);
    bool has_structure = false, has_threads = false;
    if (info)
      for (const auto& p : info->params) {
        has_structure = has_structure || p.key == "structure";
        has_threads = has_threads || p.key == "threads";
      }
    std::vector<std::string> structures = a.structures;
    if (structures.empty() || !has_structure) structures = {""};
    for (const auto& st : structures) {
      std::string params = "{";
      auto add = [&](const std::string& kv) { params += (params.size() > 1 ? ", " : "") + kv; };
      if (!st.empty()) add("structure: " + st);
      if (has_threads && a.threads > 0) add("threads: " + std::to_string(a.threads));
      if (!a.lparams.empty()) {
        std::string extra = a.lparams;
        if (extra.front() == '{') extra = extra.substr(1, extra.size() - 2);
        add(extra);
      }
      params += "}";
      std::shared_ptr<sdk::LikelihoodModel> L;
      std::string error;
      try {
        L = std::dynamic_pointer_cast<sdk::LikelihoodModel>(
            fw::create_component(reg, type, params, a.seed));
        if (!L) throw fw::ConfigError(type + " is not a likelihood model");
        L->set_model(w.model);
        L->prepare(w.scene);
      } catch (const std::exception& e) {
        error = e.what();
      }
      for (int n : a.particles) {
        Row r;
        r.type = type;
        r.structure = st.empty() ? (has_structure ? "default" : "-") : st;
        r.particles = n;
        if (!error.empty()) {
          r.error = error;
          rows.push_back(r);
          continue;
        }
        try {
          // prepare() once more untimed (first-touch page faults of a fresh structure), then
          // the mean of 5 timed calls (the structure is rebuilt every frame).
          L->prepare(w.scene);
          auto t0 = Clock::now();
          for (int k = 0; k < 5; ++k) L->prepare(w.scene);
          r.prepare_ms = ms_since(t0) / 5;
          const sdk::ParticleSet ps = make_particles(w.pose, n, a.seed);
          sdk::LikelihoodModel::Result res;
          L->evaluate(ps, res);  // warm-up
          int reps = 0;
          std::uint64_t evals = 0;
          t0 = Clock::now();
          const double c0 = cpu_ms();
          double el = 0;
          do {
            L->evaluate(ps, res);
            evals += res.point_evaluations;
            ++reps;
            el = ms_since(t0);
          } while (el < a.min_time * 1e3 && reps < 10000);
          r.ms_per_eval = el / reps;
          r.visible = double(res.point_evaluations) / n;
          r.evals_per_s = double(evals) / (el / 1e3);
          const double cpu = cpu_ms() - c0;
          r.evals_per_cpu_s = cpu > 0 ? double(evals) / (cpu / 1e3) : 0.0;
          double s = 0;
          for (float d : res.distance) s += d;
          r.mean_distance = res.distance.empty() ? 0 : s / res.distance.size();
        } catch (const std::exception& e) {
          r.error = e.what();
        }
        rows.push_back(r);
      }
    }
  }
  return rows;
}

// ---------------------------------------------------------------- pipeline measurement
struct PipelineRow {
  int particles = 0;
  int frames = 0;
  std::vector<fw::StageTiming> stages;
  double source_ms = 0, preprocess_ms = 0, rest_ms = 0;  // mean ms per frame
  std::string error;
};

bool is_preprocess(const std::string& type) {
  return type == "tpsc.preprocessor.fuse" || type == "tpsc.preprocessor.crop" || type == "tpsc.preprocessor.voxel_grid" ||
         type == "tpsc.preprocessor.normals" || type == "tpsc.preprocessor.mls";
}

std::vector<PipelineRow> bench_pipeline(const fw::PluginRegistry& reg, const BenchArgs& a) {
  std::vector<PipelineRow> rows;
  for (int n : a.particles) {
    PipelineRow r;
    r.particles = n;
    try {
      fw::RunOptions o;
      o.overrides = {"filter.particles=" + std::to_string(n)};
      o.frames = a.frames;
      o.seed = a.seed;
      o.progress = false;
      o.quiet = true;
      auto p = fw::Pipeline::load(a.pipeline, reg, o);
      const fw::RunResult res = p.run();
      r.frames = res.frames;
      r.stages = res.stages;
      for (const auto& s : res.stages) {
        const sdk::ComponentInfo* info = reg.find(s.type);
        if (info && info->kind == sdk::ComponentKind::Source)
          r.source_ms += s.mean_ms;
        else if (is_preprocess(s.type))
          r.preprocess_ms += s.mean_ms;
        else
          r.rest_ms += s.mean_ms;
      }
    } catch (const std::exception& e) {
      r.error = e.what();
    }
    rows.push_back(r);
  }
  return rows;
}

std::string jstr(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    if (c == '\n') {
      o += "\\n";
      continue;
    }
    o += c;
  }
  return o + "\"";
}

std::string jnum(double v) {
  if (!std::isfinite(v)) return "null";
  char b[64];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

int run_bench(const BenchArgs& a_in) {
  BenchArgs a = a_in;
  auto& reg = tpsc::cli::registry();
  if (a.likelihoods.empty())
    a.likelihoods = {"tpsc.likelihood.point", "tpsc.likelihood.color", "tpsc.likelihood.fused"};
  for (int n : a.particles)
    if (n <= 0) throw std::invalid_argument("--particles: counts must be > 0");
  // Scene.
  Workload w;
  std::string scene = a.scene;
  if (a.scene_points > 0 && scene == "auto") scene = "sampled";
  if (scene == "auto") scene = reg.find("tpsc.source.synthetic") ? "synthetic" : "sampled";
  if (scene == "synthetic") {
    w = synthetic_workload(reg, a.model_points, 5);
  } else if (scene == "sampled") {
    w = sampled_workload(a.scene_points > 0 ? a.scene_points : 15000,
                         a.model_points > 0 ? a.model_points : 2000, a.seed);
  } else {
    throw std::invalid_argument("--scene: expected synthetic or sampled, got '" + scene + "'");
  }
  const auto rows = bench_likelihood(reg, a, w);
  // Pipeline.
  if (a.pipeline.empty() && !a.no_pipeline) {
    for (const std::string& cand : {std::string("pipelines/color3d.yaml"),
                                    std::string(TPSC_SOURCE_DIR) + "/pipelines/color3d.yaml"})
      if (std::filesystem::exists(cand)) {
        a.pipeline = cand;
        break;
      }
  }
  std::vector<PipelineRow> prow;
  if (!a.no_pipeline && !a.pipeline.empty()) prow = bench_pipeline(reg, a);

  if (a.json) {
    std::string j = "{\"scene\":" + jstr(w.description) +
                    ",\"scene_points\":" + std::to_string(w.scene.size()) +
                    ",\"model_points\":" + std::to_string(w.model.surface.size());
    if (!w.preprocess_ms.empty()) {
      j += ",\"render_ms\":" + jnum(w.render_ms) + ",\"preprocess_ms\":{";
      for (std::size_t i = 0; i < w.preprocess_ms.size(); ++i)
        j +=
            (i ? "," : "") + jstr(w.preprocess_ms[i].first) + ":" + jnum(w.preprocess_ms[i].second);
      j += "}";
    }
    j += ",\"likelihood\":[";
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const Row& r = rows[i];
      j += std::string(i ? "," : "") + "{\"type\":" + jstr(r.type) +
           ",\"structure\":" + jstr(r.structure) + ",\"particles\":" + std::to_string(r.particles);
      if (!r.error.empty()) {
        j += ",\"error\":" + jstr(r.error) + "}";
        continue;
      }
      j += ",\"visible_points\":" + jnum(r.visible) +
           ",\"evaluations_per_s\":" + jnum(r.evals_per_s) +
           ",\"evaluations_per_cpu_s\":" + jnum(r.evals_per_cpu_s) +
           ",\"ms_per_evaluate\":" + jnum(r.ms_per_eval) + ",\"prepare_ms\":" + jnum(r.prepare_ms) +
           ",\"mean_distance\":" + jnum(r.mean_distance) + "}";
    }
    j += "]";
    if (!prow.empty()) {
      j += ",\"pipeline\":{\"file\":" + jstr(a.pipeline) + ",\"runs\":[";
      for (std::size_t i = 0; i < prow.size(); ++i) {
        const auto& r = prow[i];
        j += std::string(i ? "," : "") + "{\"particles\":" + std::to_string(r.particles);
        if (!r.error.empty()) {
          j += ",\"error\":" + jstr(r.error) + "}";
          continue;
        }
        j += ",\"frames\":" + std::to_string(r.frames) + ",\"source_ms\":" + jnum(r.source_ms) +
             ",\"preprocess_ms\":" + jnum(r.preprocess_ms) + ",\"tracking_ms\":" + jnum(r.rest_ms) +
             ",\"ms_per_frame_without_source\":" + jnum(r.preprocess_ms + r.rest_ms) +
             ",\"stages\":[";
        for (std::size_t k = 0; k < r.stages.size(); ++k) {
          const auto& s = r.stages[k];
          j += std::string(k ? "," : "") + "{\"node\":" + jstr(s.node) +
               ",\"type\":" + jstr(s.type) + ",\"mean_ms\":" + jnum(s.mean_ms) +
               ",\"median_ms\":" + jnum(s.median_ms) + "}";
        }
        j += "]}";
      }
      j += "]}";
    }
    j += "}";
    std::printf("%s\n", j.c_str());
    return tpsc::cli::kOk;
  }

  std::printf("scene: %s\n", w.description.c_str());
  if (!w.preprocess_ms.empty()) {
    std::printf("preprocessing per frame (standalone, mean of 5 frames):");
    double tot = 0;
    for (const auto& s : w.preprocess_ms) {
      std::printf(" %s %.2f ms,", s.first.c_str(), s.second);
      tot += s.second;
    }
    std::printf(" total %.2f ms; synthetic sensor render %.2f ms (apart)\n", tot, w.render_ms);
  }
  std::printf("\n%-28s %-9s %9s %9s %12s %12s %12s %10s\n", "likelihood", "structure", "particles",
              "visible", "evals/s", "evals/cpu-s", "ms/evaluate", "prepare ms");
  for (const Row& r : rows) {
    if (!r.error.empty()) {
      std::printf("%-28s %-9s %9d  error: %s\n", r.type.c_str(), r.structure.c_str(), r.particles,
                  r.error.c_str());
      continue;
    }
    std::printf("%-28s %-9s %9d %9.0f %12.3g %12.3g %12.3f %10.3f\n", r.type.c_str(),
                r.structure.c_str(), r.particles, r.visible, r.evals_per_s, r.evals_per_cpu_s,
                r.ms_per_eval, r.prepare_ms);
  }
  if (!prow.empty()) {
    std::printf("\npipeline %s, %d frames per run (ms per frame, mean)\n", a.pipeline.c_str(),
                a.frames);
    for (const auto& r : prow) {
      if (!r.error.empty()) {
        std::printf("particles %d: error: %s\n", r.particles, r.error.c_str());
        continue;
      }
      const double e2e = r.preprocess_ms + r.rest_ms;
      std::printf(
          "particles %5d: end-to-end %.2f ms (%.1f frames/s) = preprocessing %.2f ms "
          "(%.0f %%) + tracking %.2f ms; source render %.2f ms apart\n",
          r.particles, e2e, e2e > 0 ? 1e3 / e2e : 0.0, r.preprocess_ms,
          e2e > 0 ? 100 * r.preprocess_ms / e2e : 0.0, r.rest_ms, r.source_ms);
      std::printf("   ");
      for (const auto& s : r.stages) std::printf(" %s %.2f", s.node.c_str(), s.mean_ms);
      std::printf("\n");
    }
  }
  return tpsc::cli::kOk;
}

tpsc::cli::CommandRegistrar reg("bench", [](CLI::App& app, int& rc) {
  auto a = std::make_shared<BenchArgs>();
  auto* sub = app.add_subcommand(
      "bench", "Benchmark likelihood models (evaluations/s) and pipelines (ms per frame)");
  sub->add_option("--likelihood", a->likelihoods,
                  "Likelihood component type (repeatable; CPU or CUDA). Default: the three CPU "
                  "models");
  sub->add_option("--particles", a->particles, "Particle counts (default 150,500,2000)")
      ->delimiter(',');
  sub->add_option("--structure", a->structures,
                  "Neighbour structures to compare for models that have the parameter "
                  "(e.g. dense,hash)")
      ->delimiter(',');
  sub->add_option("--scene", a->scene,
                  "synthetic (tpsc.source.synthetic + preprocessing) | sampled (box on a table, see "
                  "--scene-points). Default: synthetic when the plugin is there");
  sub->add_option("--scene-points", a->scene_points,
                  "Sampled scene with N points (e.g. 300000 for the GPU case)");
  sub->add_option("--model-points", a->model_points, "Model size (e.g. 1000)");
  sub->add_option("--params", a->lparams,
                  "Extra parameters for every likelihood, YAML flow map, e.g. '{radius: 0.015}'");
  sub->add_option("--pipeline", a->pipeline,
                  "Pipeline for the ms-per-frame table, run with --set filter.particles=N "
                  "(default pipelines/color3d.yaml)");
  sub->add_flag("--no-pipeline", a->no_pipeline, "Skip the pipeline table");
  sub->add_option("--frames", a->frames, "Frames per pipeline run (default 30)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--threads", a->threads, "threads parameter of the CPU models (0 = all)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--min-time", a->min_time, "Seconds per likelihood measurement (default 0.5)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--seed", a->seed, "Seed for scene sampling and particles");
  sub->add_flag("--json", a->json, "Machine-readable output");
  sub->callback([a, &rc] { tpsc::cli::guarded(rc, [&] { return run_bench(*a); }); });
});

}  // namespace
