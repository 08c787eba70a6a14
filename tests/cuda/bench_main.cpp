// tpsc_cuda_bench: THE GPU-vs-CPU benchmark of issue 6 (the former `tpsc bench-cuda` CLI command
// was a copy of it and is gone). Links the cores directly (no framework, no plugin registry), so it
// runs where only the CUDA driver is installed (cuda/device_check.sh, cuda/device_final.sh).
//   tpsc_cuda_bench [--particles 500,10000,100000] [--scene roi|room] [--scene-points 300000]
//                   [--model-points 1000] [--structure field,exact] [--frames 20]
//                   [--cpu-max-particles N] [--min-time 0.5] [--no-filter]
// Per structure: the frame's prepare (pack + one upload + build, host wall; and the filter's
// device-timed upload + build), likelihood evaluations/s for the GPU (kernel alone, CUDA events;
// and the host evaluate() with its copies) and the CPU model (lik::Likelihood with the same
// settings, OpenMP: run under `taskset -c 0,1` with OMP_NUM_THREADS=2 for 2 pinned cores), and
// ms per filter step (GPU stages by CUDA events; CPU filter host wall).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "tpsc/cuda_plugin/cuda_plugin.h"
#include "tpsc/sdk/geometry.h"
#include "tpsc/sdk/random.h"

namespace {

using namespace tpsc;
using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}
float uni(std::uint64_t seed, std::uint32_t stream, std::uint32_t i) {
  return sdk::rng::uniform(seed, stream, i);
}

struct Work {
  sdk::PointCloud scene;
  sdk::ObjectModel model;
  sdk::Pose pose;
};

// A box (0.2 x 0.1 x 0.07 m, coloured faces) on a table, as a raw fused 3-camera frame of n
// points, 5 % of them on the box (about 2 mm spacing). room: a 1.2 m table (45 %) in a 3 m room
// (floor and two walls, 50 %): the field's bounding box would exceed its 64 MB cap, so both the
// CPU and the GPU use the exact grid. roi: the frame cropped to the region of interest, a 0.6 m
// table patch holding the other 95 % (what tpsc.preprocessor.crop passes on; ~1.5 mm spacing). Model: m
// points on the box surface.
Work make_work(int n, int m, std::uint64_t seed, bool roi) {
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
  const int nbox = n / 20, ntable = roi ? n - nbox : n * 9 / 20;
  const float table = roi ? 0.6f : 1.2f;
  for (int i = 0; i < n; ++i) {
    float p[3], nn[3] = {0, 0, 1};
    std::uint8_t c3[3] = {150, 120, 90};
    const auto ui = static_cast<std::uint32_t>(i);
    if (i < nbox) {
      int f = box_point(22, ui, p, nn);
      if (f == 5) {
        f = 4;
        p[2] = h[2];
        nn[2] = 1;
      }
      p[2] += h[2];
      for (int c = 0; c < 3; ++c) c3[c] = col[f][c];
    } else if (i < nbox + ntable) {
      p[0] = table * (uni(seed, 23, 2 * ui) - 0.5f);
      p[1] = table * (uni(seed, 23, 2 * ui + 1) - 0.5f);
      p[2] = 0;
    } else {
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
};

template <class L>
LikRow time_host(L& lik, const sdk::ParticleSet& ps, double min_time) {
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
  r.mean_d = s / res.distance.size();
  return r;
}

// The likelihood kernel alone: particles already on the device, CUDA events around reps
// launches (median of 5 groups).
LikRow time_device(cuda_plugin::CudaLikelihoodModel& gpu, const sdk::ParticleSet& ps,
                   double visible) {
  const std::size_t n = ps.size();
  cuda::DeviceBuffer t, q, ll, d;
  t.reserve(3 * n * sizeof(float));
  q.reserve(4 * n * sizeof(float));
  ll.reserve(n * sizeof(float));
  d.reserve(n * sizeof(float));
  void* s = gpu.stream();
  cuda::copy_to_device(t.data(), ps.t.data(), 3 * n * sizeof(float), s);
  cuda::copy_to_device(q.data(), ps.q.data(), 4 * n * sizeof(float), s);
  const int reps = n >= 50000 ? 5 : 50;
  cuda::EventTimer ev(2);
  std::vector<double> ms;
  for (int g = 0; g < 6; ++g) {
    ev.record(0, s);
    for (int i = 0; i < reps; ++i)
      gpu.evaluate_device(t.as<float>(), q.as<float>(), n, ll.as<float>(), d.as<float>(), nullptr);
    ev.record(1, s);
    const double e = ev.elapsed_ms(0, 1) / reps;
    if (g > 0) ms.push_back(e);  // group 0: warm-up
  }
  std::sort(ms.begin(), ms.end());
  LikRow r;
  r.ms = ms[ms.size() / 2];
  r.visible = visible;
  r.evals_per_s = visible * double(n) / (r.ms / 1e3);
  return r;
}

struct Args {
  std::vector<int> particles{500, 10000, 100000};
  int scene_points = 300000, model_points = 1000, frames = 20;
  int cpu_max_particles = 100000;
  double min_time = 0.5;
  bool roi = true, filter = true;
  std::vector<std::string> structures{"field", "exact"};
};

void run_structure(const Args& a, const Work& w, bool field) {
  const char* sname = field ? "field" : "exact";
  cuda::LikelihoodParams lp;
  lp.field = field;
  auto gpu = std::make_shared<cuda_plugin::CudaLikelihoodModel>(cuda_plugin::Variant::Point, lp);
  gpu->set_model(w.model);
  gpu->prepare(w.scene);
  cuda::sync(gpu->stream());
  auto t0 = Clock::now();
  for (int i = 0; i < 10; ++i) gpu->prepare(w.scene);
  cuda::sync(gpu->stream());
  const double gprep = ms_since(t0) / 10;
  lik::Likelihood cpu(lik::Variant::Point, gpu->cpu_settings());
  cpu.set_model(w.model);
  cpu.prepare(w.scene);
  t0 = Clock::now();
  for (int i = 0; i < 3; ++i) cpu.prepare(w.scene);
  const double cprep = ms_since(t0) / 3;
  std::printf("\n[%s] GPU structure in use: %s; CPU: %s\n", sname,
              gpu->field_active() ? "field" : "exact hashed grid",
              lik::to_string(cpu.active_structure()));
  std::printf(
      "[%s] prepare (host wall, mean): GPU %.3f ms (pack + 1 upload + build + sync), CPU %.3f ms\n",
      sname, gprep, cprep);
  for (int n : a.particles) {
    const sdk::ParticleSet ps = particles(w.pose, n, 1);
    const LikRow gh = time_host(*gpu, ps, a.min_time);
    const LikRow gd = time_device(*gpu, ps, gh.visible);
    std::printf(
        "[%s] GPU %7d particles: %6.1f visible/particle, kernel %.4g evals/s (%.4f ms); "
        "host evaluate() %.4g evals/s (%.4f ms, copies incl.), mean D %.5f\n",
        sname, n, gh.visible, gd.evals_per_s, gd.ms, gh.evals_per_s, gh.ms, gh.mean_d);
    if (n > a.cpu_max_particles) continue;
    const LikRow c = time_host(cpu, ps, a.min_time);
    std::printf(
        "[%s] CPU %7d particles: %6.1f visible/particle, %.4g evals/s (%.4f ms), mean D "
        "%.5f\n",
        sname, n, c.visible, c.evals_per_s, c.ms, c.mean_d);
    std::printf(
        "[%s]     GPU/CPU: kernel %.1fx, host evaluate() %.1fx; |mean D GPU - CPU| = %.2g\n", sname,
        gd.evals_per_s / c.evals_per_s, gh.evals_per_s / c.evals_per_s,
        std::fabs(gh.mean_d - c.mean_d));
  }
  if (!a.filter) return;
  for (int n : a.particles) {
    filter::FilterOptions o;
    o.particles = n;
    o.adapt_color = false;
    auto lik = std::make_shared<cuda_plugin::CudaLikelihoodModel>(cuda_plugin::Variant::Point, lp);
    cuda_plugin::CudaParticleFilter f(o, lik);
    f.set_model(w.model);
    f.initialize(w.pose);
    const unsigned long long e0 = f.point_evaluations();
    cuda_plugin::GpuTimings sum;
    const cuda::MemInfo m0 = cuda::mem_info();
    for (int i = 0; i < 3 + a.frames; ++i) {
      f.step(i, 0.1 * i, &w.scene, nullptr);
      if (i < 3) continue;
      const auto& t = f.last_timings();
      sum.resample_ms += t.resample_ms;
      sum.predict_ms += t.predict_ms;
      sum.upload_grid_ms += t.upload_grid_ms;
      sum.weight_ms += t.weight_ms;
      sum.estimate_ms += t.estimate_ms;
      sum.step_ms += t.step_ms;
    }
    const int fr = a.frames;
    const double evals = double(f.point_evaluations() - e0) / (3 + fr);
    const double lik_ms = (sum.weight_ms - sum.upload_grid_ms) / fr;
    std::printf(
        "[%s] GPU filter %7d: device resample %.3f + predict %.3f + likelihood %.3f (%.4g "
        "evals/s) + estimate/download %.3f = %.3f ms/step; frame upload+build %.3f ms (device); "
        "host wall %.3f ms/step (all of it); likelihood GPU memory %.1f MB\n",
        sname, n, sum.resample_ms / fr, sum.predict_ms / fr, lik_ms, evals / (lik_ms / 1e3),
        sum.estimate_ms / fr, (sum.resample_ms + sum.predict_ms + sum.estimate_ms) / fr + lik_ms,
        sum.upload_grid_ms / fr, sum.step_ms / fr, double(lik->device_bytes()) / 1048576.0);
    (void)m0;
    if (n > a.cpu_max_particles) continue;
    auto clik = std::make_shared<cuda_plugin::CpuLikelihoodAdapter>(lik::Variant::Point,
                                                                    gpu->cpu_settings());
    filter::ParticleFilter c(o, clik);
    c.set_model(w.model);
    c.initialize(w.pose);
    c.step(0, 0.0, &w.scene, nullptr);
    const int cf = n >= 100000 ? 2 : 5;
    t0 = Clock::now();
    for (int i = 1; i <= cf; ++i) c.step(i, 0.1 * i, &w.scene, nullptr);
    std::printf("[%s] CPU filter %7d: host %.3f ms/step (structure build included)\n", sname, n,
                ms_since(t0) / cf);
  }
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  std::string scene = "roi";
  CLI::App app{"GPU-vs-CPU benchmark of the CUDA likelihood and filter step (issue 6)",
               "tpsc_cuda_bench"};
  app.add_option("--particles", a.particles, "particle counts")
      ->delimiter(',')
      ->check(CLI::Range(1, 1 << 30))
      ->capture_default_str();
  app.add_option("--scene", scene, "roi: cropped object region; room: the whole frame")
      ->check(CLI::IsMember({"roi", "room"}))
      ->capture_default_str();
  app.add_option("--scene-points", a.scene_points, "scene points")
      ->check(CLI::Range(1, 1 << 30))
      ->capture_default_str();
  app.add_option("--model-points", a.model_points, "model points")
      ->check(CLI::Range(1, 1 << 30))
      ->capture_default_str();
  app.add_option("--structure", a.structures, "neighbour structures")
      ->delimiter(',')
      ->check(CLI::IsMember({"field", "exact"}))
      ->capture_default_str();
  app.add_option("--frames", a.frames, "frames per measurement")
      ->check(CLI::Range(1, 1 << 30))
      ->capture_default_str();
  app.add_option("--cpu-max-particles", a.cpu_max_particles,
                 "largest particle count also run on the CPU")
      ->capture_default_str();
  app.add_option("--min-time", a.min_time, "seconds per likelihood measurement")
      ->capture_default_str();
  bool no_filter = false;
  app.add_flag("--no-filter", no_filter, "skip the filter-step measurement");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  a.roi = scene == "roi";
  a.filter = !no_filter;
  std::string why;
  if (!cuda::device_available(&why)) {
    std::printf("no CUDA device: %s\n", why.c_str());
    return 0;
  }
  const char* omp = std::getenv("OMP_NUM_THREADS");
  std::printf("device: %s\n", cuda::device_description().c_str());
  std::printf("CPU: %u hardware threads visible, OMP_NUM_THREADS=%s\n",
              std::thread::hardware_concurrency(), omp ? omp : "(unset: all)");
  const Work w = make_work(a.scene_points, a.model_points, 1, a.roi);
  std::printf(
      "workload: %s frame, %zu scene points, %zu model points, r = 0.01 m, field cell "
      "5 mm\n",
      a.roi ? "roi (cropped: box + 0.6 m table)" : "room (3 m, uncropped)", w.scene.size(),
      w.model.surface.size());
  for (const auto& s : a.structures) run_structure(a, w, s == "field");
  return 0;
}
