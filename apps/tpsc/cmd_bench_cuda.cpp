// tpsc bench-cuda: the GPU plugin against the CPU plugins in one run (issue 6, item 4).
//   tpsc bench-cuda [--particles 500,10000,100000] [--scene-points 300000] [--model-points 1000]
//                   [--frames 20] [--cpu-max-particles N] [--pipeline pipelines/tpsc_cuda.yaml]
// Per particle count: likelihood evaluations per second (host evaluate(), copies included, for
// the GPU and the CPU model on the same particles), and ms per filter step of
// tpsc.cuda.particle_filter vs tpsc.particle_filter on the same frame, with the GPU stages'
// device times (CUDA events) and the GPU memory the filter used. Everything goes through the
// plugin registry and the SDK interfaces, so this file needs no CUDA (it reports "no CUDA
// device" where there is none).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common.h"
#include "tpsc/sdk/cuda_likelihood.h"
#include "tpsc/sdk/geometry.h"
#include "tpsc/sdk/random.h"

namespace {

namespace sdk = tpsc::sdk;
namespace fw = tpsc::fw;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

struct Args {
  std::vector<int> particles{500, 10000, 100000};
  int scene_points = 300000;
  int model_points = 1000;
  int frames = 20;
  int cpu_max_particles = 100000;
  int cpu_frames = 3;
  double min_time = 0.5;
  std::string pipeline;
  int pipeline_frames = 100;
  std::uint64_t seed = 1;
};

float uni(std::uint64_t seed, std::uint32_t stream, std::uint32_t i) {
  return sdk::rng::uniform(seed, stream, i);
}

struct Work {
  sdk::PointCloud scene;
  sdk::ObjectModel model;
  sdk::Pose pose;
};

// A box (0.2 x 0.1 x 0.07 m, coloured faces) on a 1.2 m table in a 3 m room, as a raw fused
// 3-camera frame: 5 % of the points on the box (about 2 mm spacing), 45 % on the table, the rest
// on the floor and walls. Model: `m` points on the box surface.
Work make_work(int n, int m, std::uint64_t seed) {
  Work w;
  const float h[3] = {0.1f, 0.05f, 0.035f};
  const std::uint8_t col[6][3] = {{220, 40, 40},  {40, 200, 60},  {40, 80, 220},
                                  {230, 210, 40}, {200, 60, 200}, {40, 200, 200}};
  const float area[6] = {h[1] * h[2], h[1] * h[2], h[0] * h[2],
                         h[0] * h[2], h[0] * h[1], h[0] * h[1]};
  float total = 0;
  for (float a : area) total += a;
  auto box_point = [&](std::uint32_t stream, std::uint32_t i, float p[3], float nn[3]) {
    float u = uni(seed, stream, 3 * i) * total;
    int face = 0;
    while (face < 5 && u > area[face]) u -= area[face++];
    const int k = face / 2;
    const float s = face % 2 == 0 ? 1.f : -1.f;
    for (int c = 0; c < 3; ++c) {
      p[c] = (2 * uni(seed, stream, 3 * i + 1 + (c == (k + 1) % 3 ? 0 : 1)) - 1) * h[c];
      nn[c] = 0;
    }
    p[k] = s * h[k];
    nn[k] = s;
    return face;
  };
  w.model.name = "bench_box";
  w.model.half_extent = {h[0], h[1], h[2]};
  for (int i = 0; i < m; ++i) {
    float p[3], nn[3];
    const int f = box_point(21, static_cast<std::uint32_t>(i), p, nn);
    w.model.surface.xyz.insert(w.model.surface.xyz.end(), p, p + 3);
    w.model.surface.normal.insert(w.model.surface.normal.end(), nn, nn + 3);
    w.model.surface.rgb.insert(w.model.surface.rgb.end(), col[f], col[f] + 3);
  }
  w.pose.t = {0.0, 0.0, h[2]};
  auto& s = w.scene;
  s.reserve(static_cast<std::size_t>(n), true, true);
  const int nbox = n / 20, ntable = n * 9 / 20;
  for (int i = 0; i < n; ++i) {
    float p[3], nn[3] = {0, 0, 1};
    std::uint8_t c3[3] = {150, 120, 90};
    const auto ui = static_cast<std::uint32_t>(i);
    if (i < nbox) {
      int f = box_point(22, ui, p, nn);
      if (f == 5) {  // the bottom face is hidden: sample the top instead
        f = 4;
        p[2] = h[2];
        nn[2] = 1;
      }
      p[2] += h[2];
      for (int c = 0; c < 3; ++c) c3[c] = col[f][c];
    } else if (i < nbox + ntable) {
      p[0] = 1.2f * (uni(seed, 23, 2 * ui) - 0.5f);
      p[1] = 1.2f * (uni(seed, 23, 2 * ui + 1) - 0.5f);
      p[2] = 0;
    } else {  // floor at z = -0.75 and two walls
      const float a = uni(seed, 24, 3 * ui), b = uni(seed, 24, 3 * ui + 1);
      const int which = static_cast<int>(uni(seed, 24, 3 * ui + 2) * 3);
      c3[0] = c3[1] = c3[2] = 200;
      if (which == 0) {
        p[0] = 3 * a - 1.5f, p[1] = 3 * b - 1.5f, p[2] = -0.75f;
      } else if (which == 1) {
        p[0] = -1.5f, p[1] = 3 * a - 1.5f, p[2] = 2 * b - 0.75f;
        nn[0] = 1, nn[2] = 0;
      } else {
        p[0] = 3 * a - 1.5f, p[1] = 1.5f, p[2] = 2 * b - 0.75f;
        nn[1] = -1, nn[2] = 0;
      }
    }
    s.xyz.insert(s.xyz.end(), p, p + 3);
    s.normal.insert(s.normal.end(), nn, nn + 3);
    s.rgb.insert(s.rgb.end(), c3, c3 + 3);
    s.sensor.push_back(static_cast<std::uint8_t>(i % 3));
  }
  s.viewpoints = {{1.2f, 0.f, 0.9f}, {-0.6f, 1.0f, 0.9f}, {-0.6f, -1.0f, 0.9f}};
  return w;
}

sdk::ParticleSet particles(const sdk::Pose& pose, int n, std::uint64_t seed) {
  sdk::ParticleSet ps;
  ps.resize(static_cast<std::size_t>(n));
  const float q0[4] = {float(pose.q[0]), float(pose.q[1]), float(pose.q[2]), float(pose.q[3])};
  for (int i = 0; i < n; ++i) {
    float a[4], b[4];
    sdk::rng::normal4(seed, 91, static_cast<std::uint32_t>(i), 0, a);
    sdk::rng::normal4(seed, 91, static_cast<std::uint32_t>(i), 1, b);
    for (int k = 0; k < 3; ++k) ps.t[3 * i + k] = float(pose.t[k]) + 0.01f * a[k];
    const float r[3] = {0.035f * b[0], 0.035f * b[1], 0.035f * b[2]};
    float dq[4], q[4];
    sdk::geom::quat_from_rotvec(r, dq);
    sdk::geom::quat_mul(dq, q0, q);
    sdk::geom::quat_normalize(q);
    for (int k = 0; k < 4; ++k) ps.q[4 * i + k] = q[k];
  }
  return ps;
}

struct LikRow {
  double evals_per_s = 0, ms = 0, visible = 0, mean_d = 0;
  std::string error;
};

template <class L>
LikRow time_likelihood(L& lik, const sdk::ParticleSet& ps, double min_time) {
  LikRow r;
  sdk::LikelihoodModel::Result res;
  lik.evaluate(ps, res);  // warm-up
  int reps = 0;
  std::uint64_t evals = 0;
  const auto t0 = Clock::now();
  double el = 0;
  do {
    lik.evaluate(ps, res);
    evals += res.point_evaluations;
    ++reps;
    el = ms_since(t0);
  } while (el < min_time * 1e3 && reps < 10000);
  r.ms = el / reps;
  r.evals_per_s = double(evals) / (el / 1e3);
  r.visible = double(res.point_evaluations) / ps.size();
  double s = 0;
  for (float d : res.distance) s += d;
  r.mean_d = res.distance.empty() ? 0 : s / res.distance.size();
  return r;
}

struct FilterRow {
  double step_ms = 0;  // host wall clock per process()
  std::map<std::string, double> report;
  std::string error;
};

FilterRow time_filter(const fw::PluginRegistry& reg, const std::string& type,
                      const std::string& lik, const Work& w, int n, int frames, int warmup,
                      std::uint64_t seed) {
  FilterRow r;
  char params[512];
  std::snprintf(params, sizeof params,
                "{particles: %d, init: pose, initial_pose: [%g, %g, %g, 0, 0, 0], "
                "adapt_color: false, likelihood: %s}",
                n, w.pose.t[0], w.pose.t[1], w.pose.t[2], lik.c_str());
  auto node = std::dynamic_pointer_cast<sdk::Node>(fw::create_component(reg, type, params, seed));
  if (!node) throw fw::ConfigError(type + " is not a node");
  auto cloud = std::make_shared<const sdk::PointCloud>(w.scene);
  auto model = std::make_shared<const sdk::ObjectModel>(w.model);
  double total = 0;
  for (int f = 0; f < warmup + frames; ++f) {
    sdk::FrameIO io;
    io.index = f;
    io.stamp = 0.1 * f;
    io.inputs()["cloud"] = {sdk::PortType<sdk::PointCloud>::name, cloud};
    io.inputs()["model"] = {sdk::PortType<sdk::ObjectModel>::name, model};
    const auto t0 = Clock::now();
    node->process(io);
    if (f >= warmup) total += ms_since(t0);
  }
  r.step_ms = total / frames;
  sdk::Report rep;
  node->finish(rep);
  for (const auto& [k, v] : rep.entries()) {
    char* end = nullptr;
    const double x = std::strtod(v.c_str(), &end);
    if (end && *end == '\0') r.report[k] = x;
  }
  return r;
}

double get(const std::map<std::string, double>& m, const std::string& k) {
  auto it = m.find(k);
  return it == m.end() ? NAN : it->second;
}

int run(const Args& a) {
  auto& reg = tpsc::cli::registry();
  for (const char* t : {"tpsc.cuda.likelihood.point", "tpsc.cuda.particle_filter",
                        "tpsc.likelihood.point", "tpsc.particle_filter"})
    if (!reg.find(t))
      throw fw::ConfigError(std::string("bench-cuda needs component '") + t +
                            "' (is the tpsc_cuda plugin built? CUDA is optional at build time)");
  for (int n : a.particles)
    if (n <= 0) throw std::invalid_argument("--particles: counts must be > 0");
  const Work w = make_work(a.scene_points, a.model_points, a.seed);
  std::printf(
      "bench-cuda: %zu scene points (box on a table in a room, 3 viewpoints), %zu model "
      "points, r = 0.01 m\n",
      w.scene.size(), w.model.surface.size());

  auto gpu_c = fw::create_component(reg, "tpsc.cuda.likelihood.point", "{}", a.seed);
  auto gpu = std::dynamic_pointer_cast<sdk::CudaLikelihood>(gpu_c);
  auto cpu_c = fw::create_component(reg, "tpsc.likelihood.point", "{}", a.seed);
  auto cpu = std::dynamic_pointer_cast<sdk::LikelihoodModel>(cpu_c);
  if (!gpu || !cpu) throw fw::ConfigError("likelihood components have the wrong interface");
  std::string gpu_error;
  try {
    gpu->set_model(w.model);
    gpu->prepare(w.scene);  // first call allocates
    auto t0 = Clock::now();
    for (int i = 0; i < 10; ++i) gpu->prepare(w.scene);
    std::printf("GPU prepare (pack + one upload + grid build, host wall, mean of 10): %.3f ms\n",
                ms_since(t0) / 10);
  } catch (const std::exception& e) {
    gpu_error = e.what();
    std::printf("GPU: %s\n", gpu_error.c_str());
  }
  cpu->set_model(w.model);
  {
    auto t0 = Clock::now();
    cpu->prepare(w.scene);
    std::printf("CPU prepare (grid build): %.3f ms\n", ms_since(t0));
  }
  std::printf("\n%-4s %9s %9s %14s %12s %10s\n", "", "particles", "visible", "evals/s",
              "ms/evaluate", "mean D");
  for (int n : a.particles) {
    const sdk::ParticleSet ps = particles(w.pose, n, a.seed);
    LikRow g, c;
    if (gpu_error.empty()) {
      g = time_likelihood(*gpu, ps, a.min_time);
      std::printf(
          "%-4s %9d %9.0f %14.4g %12.4f %10.4f   (host evaluate(): copies in/out "
          "included)\n",
          "GPU", n, g.visible, g.evals_per_s, g.ms, g.mean_d);
    }
    if (n <= a.cpu_max_particles) {
      c = time_likelihood(*cpu, ps, a.min_time);
      std::printf("%-4s %9d %9.0f %14.4g %12.4f %10.4f\n", "CPU", n, c.visible, c.evals_per_s, c.ms,
                  c.mean_d);
      if (gpu_error.empty())
        std::printf("     GPU/CPU throughput: %.1fx, |mean D GPU - CPU| = %.2g\n",
                    g.evals_per_s / c.evals_per_s, std::fabs(g.mean_d - c.mean_d));
    }
  }

  std::printf(
      "\nfilter step (resample + predict + upload/grid + likelihood + estimate), same "
      "frame every step, %d frames after 3 warm-up\n",
      a.frames);
  for (int n : a.particles) {
    if (gpu_error.empty()) {
      try {
        const FilterRow r = time_filter(reg, "tpsc.cuda.particle_filter",
                                        "tpsc.cuda.likelihood.point", w, n, a.frames, 3, a.seed);
        const auto& m = r.report;
        const double lik_ms = get(m, "ms.weight") - get(m, "ms.upload_grid");
        const double frames = get(m, "frames");
        const double evals = get(m, "point_evaluations") / frames;
        std::printf(
            "GPU %7d particles: %.3f ms/step host wall; device: resample %.3f, predict "
            "%.3f, upload+grid %.3f, likelihood %.3f (%.4g evals/s), estimate+download "
            "%.3f ms; filter step without the frame upload %.3f ms; GPU memory %.1f MB\n",
            n, r.step_ms, get(m, "ms.resample"), get(m, "ms.predict"), get(m, "ms.upload_grid"),
            lik_ms, evals / (lik_ms / 1e3), get(m, "ms.estimate"),
            get(m, "ms.resample") + get(m, "ms.predict") + lik_ms + get(m, "ms.estimate"),
            get(m, "gpu_memory_mb"));
      } catch (const std::exception& e) {
        std::printf("GPU %7d particles: error: %s\n", n, e.what());
      }
    }
    if (n <= a.cpu_max_particles) {
      try {
        const FilterRow r = time_filter(reg, "tpsc.particle_filter", "tpsc.likelihood.point", w, n,
                                        a.cpu_frames, 1, a.seed);
        std::printf(
            "CPU %7d particles: %.3f ms/step host wall (predict %.3f, weight %.3f, "
            "resample %.3f ms)\n",
            n, r.step_ms, get(r.report, "ms.predict"), get(r.report, "ms.weight"),
            get(r.report, "ms.resample"));
      } catch (const std::exception& e) {
        std::printf("CPU %7d particles: error: %s\n", n, e.what());
      }
    }
  }

  if (!a.pipeline.empty()) {
    fw::RunOptions o;
    o.frames = a.pipeline_frames;
    o.seed = a.seed;
    o.progress = false;
    o.quiet = true;
    auto p = fw::Pipeline::load(a.pipeline, reg, o);
    const fw::RunResult res = p.run();
    double all = 0, no_source = 0;
    std::printf("\npipeline %s: %d frames in %.3f s wall = %.1f frames/s\n", a.pipeline.c_str(),
                res.frames, res.wall_s, res.wall_s > 0 ? res.frames / res.wall_s : 0.0);
    for (const auto& s : res.stages) {
      const sdk::ComponentInfo* info = reg.find(s.type);
      all += s.mean_ms;
      if (!(info && info->kind == sdk::ComponentKind::Source)) no_source += s.mean_ms;
      std::printf("  %-14s %-28s mean %.3f ms, median %.3f ms\n", s.node.c_str(), s.type.c_str(),
                  s.mean_ms, s.median_ms);
    }
    std::printf(
        "  sum of stage means: %.3f ms (%.1f frames/s); without the source %.3f ms "
        "(%.1f frames/s)\n",
        all, all > 0 ? 1e3 / all : 0.0, no_source, no_source > 0 ? 1e3 / no_source : 0.0);
  }
  return tpsc::cli::kOk;
}

tpsc::cli::CommandRegistrar reg("bench-cuda", [](CLI::App& app, int& rc) {
  auto a = std::make_shared<Args>();
  auto* sub = app.add_subcommand(
      "bench-cuda", "GPU vs CPU: likelihood evaluations/s, ms per filter step, GPU memory");
  sub->add_option("--particles", a->particles, "Particle counts (default 500,10000,100000)")
      ->delimiter(',');
  sub->add_option("--scene-points", a->scene_points, "Scene size (default 300000)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--model-points", a->model_points, "Model size (default 1000)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--frames", a->frames, "Timed GPU filter steps per count (default 20)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--cpu-frames", a->cpu_frames, "Timed CPU filter steps per count (default 3)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--cpu-max-particles", a->cpu_max_particles,
                  "Skip the CPU above this particle count (default 100000)");
  sub->add_option("--min-time", a->min_time, "Seconds per likelihood measurement (default 0.5)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--pipeline", a->pipeline,
                  "Also run this pipeline and report frames/s (e.g. pipelines/tpsc_cuda.yaml)");
  sub->add_option("--pipeline-frames", a->pipeline_frames, "Frames of that run (default 100)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--seed", a->seed, "Seed");
  sub->callback([a, &rc] { tpsc::cli::guarded(rc, [&] { return run(*a); }); });
});

}  // namespace
