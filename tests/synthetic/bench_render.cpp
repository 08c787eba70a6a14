// Render timing of the built-in scene (not a test): tpsc_synthetic_bench [object] [frames]
// [cameras] [clean|clutter] [noise] [shading] Prints the mean/median ms per frame and points per
// frame; threads from OMP_NUM_THREADS.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>
#include <vector>

#include "tpsc/model/model.h"
#include "tpsc/synthetic/synthetic.h"

int main(int argc, char** argv) {
  using namespace tpsc;
  const std::string object = argc > 1 ? argv[1] : "juice";
  const int frames = argc > 2 ? std::atoi(argv[2]) : 150;
  synthetic::SceneOptions so;
  so.cameras = argc > 3 ? std::atoi(argv[3]) : 3;
  so.frames = frames;
  so.distractors = argc > 4 && std::string(argv[4]) == "clutter";
  so.occluder = so.distractors;
  const synthetic::Scene scene(model::load_model(object), so);
  synthetic::RenderOptions opt;
  if (argc > 5) opt.noise.scale = std::atof(argv[5]);
  if (argc > 6) opt.shading = std::atof(argv[6]);
  std::vector<double> ms;
  double points = 0;
  sdk::RgbdFrame fr;
  const std::clock_t cpu0 = std::clock();
  for (int f = 0; f < frames; ++f) {
    const auto t0 = std::chrono::steady_clock::now();
    scene.render_frame(f, opt, 1, fr);  // buffers reused, as the tpsc.source.synthetic node does
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    for (const auto& v : fr.views) points += static_cast<double>(v.size());
  }
  const double cpu_ms = 1000.0 * (std::clock() - cpu0) / CLOCKS_PER_SEC / frames;
  double sum = 0;
  for (double v : ms) sum += v;
  std::sort(ms.begin(), ms.end());
  std::printf(
      "object %s, %d cameras, %d frames, %d threads: render mean %.2f ms, median %.2f ms, "
      "max %.2f ms per frame (wall), %.2f ms CPU per frame, %.0f points per frame\n",
      object.c_str(), so.cameras, frames, omp_get_max_threads(), sum / frames, ms[ms.size() / 2],
      ms.back(), cpu_ms, points / frames);
  return 0;
}
