// tpsc_cuda_bench: the measurements of `tpsc bench-cuda` (apps/tpsc/cmd_bench_cuda.cpp) with the
// cores linked directly instead of through the plugin registry, so that it runs where only the
// CUDA driver is installed (the device script cuda/device_check.sh). Same workload: a box on a
// table in a room, ~300k points, 1000 model points, r = 0.01 m.
//   tpsc_cuda_bench [particles,...] [scene_points] [frames]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <sstream>
#include <string>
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

// Identical to make_work() in apps/tpsc/cmd_bench_cuda.cpp.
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
      if (f == 5) {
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

template <class L>
void time_lik(const char* tag, L& lik, const sdk::ParticleSet& ps, double& evals_per_s,
              double& mean_d) {
  sdk::LikelihoodModel::Result res;
  lik.evaluate(ps, res);
  int reps = 0;
  std::uint64_t evals = 0;
  const auto t0 = Clock::now();
  double el = 0;
  do {
    lik.evaluate(ps, res);
    evals += res.point_evaluations;
    ++reps;
    el = ms_since(t0);
  } while (el < 500 && reps < 10000);
  evals_per_s = double(evals) / (el / 1e3);
  double s = 0;
  for (float d : res.distance) s += d;
  mean_d = s / res.distance.size();
  std::printf(
      "%s %7zu particles: %9.1f visible/particle, %.4g evals/s, %.4f ms/evaluate, mean D "
      "%.5f\n",
      tag, ps.size(), double(res.point_evaluations) / ps.size(), evals_per_s, el / reps, mean_d);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> counts{500, 10000, 100000};
  int scene_points = 300000, frames = 20;
  if (argc > 1) {
    counts.clear();
    std::stringstream ss(argv[1]);
    std::string tok;
    while (std::getline(ss, tok, ',')) counts.push_back(std::atoi(tok.c_str()));
  }
  if (argc > 2) scene_points = std::atoi(argv[2]);
  if (argc > 3) frames = std::atoi(argv[3]);
  std::string why;
  if (!cuda::device_available(&why)) {
    std::printf("no CUDA device: %s\n", why.c_str());
    return 0;
  }
  std::printf("device: %s\n", cuda::device_description().c_str());
  const cuda::MemInfo m0 = cuda::mem_info();
  const Work w = make_work(scene_points, 1000, 1);
  std::printf("workload: %zu scene points, %zu model points, r = 0.01 m\n", w.scene.size(),
              w.model.surface.size());
  auto gpu = std::make_shared<cuda_plugin::CudaLikelihoodModel>(cuda_plugin::Variant::Point);
  gpu->set_model(w.model);
  gpu->prepare(w.scene);
  auto t0 = Clock::now();
  for (int i = 0; i < 10; ++i) gpu->prepare(w.scene);
  cuda::sync(gpu->stream());
  std::printf("GPU prepare (pack + one upload + grid build, host wall, mean of 10): %.3f ms\n",
              ms_since(t0) / 10);
  lik::Likelihood cpu(lik::Variant::Point, gpu->cpu_settings());
  cpu.set_model(w.model);
  t0 = Clock::now();
  cpu.prepare(w.scene);
  std::printf("CPU prepare (dense grid): %.3f ms\n", ms_since(t0));
  for (int n : counts) {
    const sdk::ParticleSet ps = particles(w.pose, n, 1);
    double eg = 0, ec = 0, dg = 0, dc = 0;
    time_lik("GPU", *gpu, ps, eg, dg);
    time_lik("CPU", cpu, ps, ec, dc);
    std::printf("    GPU/CPU throughput %.1fx, |mean D GPU - CPU| = %.2g\n", eg / ec,
                std::fabs(dg - dc));
  }
  for (int n : counts) {
    filter::FilterOptions o;
    o.particles = n;
    o.adapt_color = false;
    auto lik = std::make_shared<cuda_plugin::CudaLikelihoodModel>(cuda_plugin::Variant::Point);
    cuda_plugin::CudaParticleFilter f(o, lik);
    f.set_model(w.model);
    f.initialize(w.pose);
    const unsigned long long e0 = f.point_evaluations();
    cuda_plugin::GpuTimings sum;
    for (int i = 0; i < 3 + frames; ++i) {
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
    const double evals = double(f.point_evaluations() - e0) / (3 + frames);
    const double lik_ms = (sum.weight_ms - sum.upload_grid_ms) / frames;
    const cuda::MemInfo m1 = cuda::mem_info();
    std::printf(
        "GPU filter %7d: host %.3f ms/step; device resample %.3f + predict %.3f + "
        "likelihood %.3f (%.4g evals/s) + estimate/download %.3f = %.3f ms; frame "
        "upload+grid %.3f ms; GPU memory in use %.1f MB (since start)\n",
        n, sum.step_ms / frames, sum.resample_ms / frames, sum.predict_ms / frames, lik_ms,
        evals / (lik_ms / 1e3), sum.estimate_ms / frames,
        (sum.resample_ms + sum.predict_ms + sum.estimate_ms) / frames + lik_ms,
        sum.upload_grid_ms / frames, (double(m0.free) - double(m1.free)) / 1048576.0);
    auto clik = std::make_shared<cuda_plugin::CpuLikelihoodAdapter>(lik::Variant::Point,
                                                                    gpu->cpu_settings());
    filter::ParticleFilter c(o, clik);
    c.set_model(w.model);
    c.initialize(w.pose);
    c.step(0, 0.0, &w.scene, nullptr);
    const int cf = n >= 100000 ? 2 : 5;
    t0 = Clock::now();
    for (int i = 1; i <= cf; ++i) c.step(i, 0.1 * i, &w.scene, nullptr);
    std::printf("CPU filter %7d: host %.3f ms/step (grid build included)\n", n, ms_since(t0) / cf);
  }
  return 0;
}
