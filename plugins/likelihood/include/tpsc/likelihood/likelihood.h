// The CPU likelihood models D_p, D_c and D_f (method.md §6, docs/likelihood.md). The plugin
// tpsc_likelihood wraps this; tests and `tpsc bench` may use it directly.
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "tpsc/likelihood/neighbours.h"
#include "tpsc/sdk/component.h"
#include "tpsc/sdk/types.h"

namespace tpsc::lik {

enum class Variant { Point, Color, Fused };

struct Settings {
  float radius = 0.01f;  // r, metres
  float beta = 0.5f;     // weight of the normal term
  float sigma = 0.01f;   // log-likelihood = -D^2 / sigma
  int hue_bins = 8;
  int sat_bins = 8;
  double alpha_c = 0.3;  // fused only
  int threads = 0;       // 0: all OpenMP threads
  // Library default stays the exact grid (the CUDA parity code builds lik::Settings); the
  // plugin's default is `field` (docs/likelihood.md).
  Structure structure = Structure::Dense;
  float field_cell = 0.0f;  // field cell size h [m]; 0: r / 2
  std::size_t field_max_bytes = std::size_t{64} << 20;
  // The field's kernel 8 lanes wide (AVX2) where the CPU has it; false: 4 lanes (SSE2). The
  // same bits either way.
  bool avx2 = true;
  // A pose that shows fewer than this fraction of the model's points counts the shortfall as
  // unmatched points, and its colour histogram as that much weaker evidence (docs/likelihood.md
  // "Minimum visibility"): without it, a pose that turns the model's seen side away wins on the
  // handful of points it still shows. 0: the paper's D exactly.
  float min_visible = 0.0f;
};

// The visible-point count below which `min_visible` applies, for a model of n points: one
// definition for the CPU and the CUDA likelihood.
inline int min_visible_count(float min_visible, std::size_t n) {
  return static_cast<int>(std::ceil(static_cast<double>(min_visible) * static_cast<double>(n)));
}

// The field structure's scene point: one 32-byte record (one cache line per lookup).
struct alignas(32) FieldRecord {
  float x, y, z, nx, ny, nz;
  std::uint32_t bin, pad;
};

// What one particle gives (tests, debugging).
struct ParticleDetail {
  double dp = 1.0, dc = 1.0, df = 1.0;
  int visible = 0, matched = 0;
};

class Likelihood {
 public:
  Likelihood(Variant variant, const Settings& settings);
  ~Likelihood();
  Likelihood(const Likelihood&) = delete;
  Likelihood& operator=(const Likelihood&) = delete;

  void set_model(const sdk::ObjectModel& model);
  void prepare(const sdk::PointCloud& scene);
  void evaluate(const sdk::ParticleSet& particles, sdk::LikelihoodModel::Result& out);
  ParticleDetail evaluate_one(const float t[3], const float q[4]) const;

  Variant variant() const { return variant_; }
  const Settings& settings() const { return s_; }
  void set_alpha_c(double a) { s_.alpha_c = a; }
  std::size_t model_points() const { return mx_.size(); }
  std::size_t scene_points() const { return scene_n_; }
  double prepare_ms() const { return prepare_ms_; }
  const FieldGrid& field() const { return field_; }
  // The structure the last prepare() used: structure `field` falls back to `dense` for a frame
  // whose field would exceed field_max_bytes (e.g. an uncropped room-sized scene).
  Structure active_structure() const { return active_; }
  std::uint64_t field_fallbacks() const { return fallbacks_; }

 private:
  template <class Grid, bool kColor>
  ParticleDetail particle(const Grid& grid, const float t[3], const float q[4]) const;
  template <class Grid>
  ParticleDetail dispatch_color(const Grid& grid, const float t[3], const float q[4]) const;
  bool prepare_field(const sdk::PointCloud& scene);
  template <bool kColor>
  ParticleDetail particle_field(const float t[3], const float q[4]) const;
  ParticleDetail one(const float t[3], const float q[4]) const;
  ParticleDetail finish_detail(double sum, int visible, int matched, const std::uint32_t* hm,
                               const std::uint32_t* hs, int nbins) const;

  Variant variant_;
  Settings s_;
  // Model, SoA.
  std::vector<float> mx_, my_, mz_, mnx_, mny_, mnz_;
  std::vector<std::uint16_t> mbin_;
  bool model_normals_ = false;
  int min_visible_ = 0;  // min_visible_count of the model
  // Scene, permuted into the grid's slot order.
  DenseGrid dense_;
  HashGrid hash_;
  FieldGrid field_;
  std::vector<FieldRecord> frec_;  // field: scene points in slot order (+ a sentinel)
  std::vector<float> snx_, sny_, snz_;
  std::vector<std::uint16_t> sbin_;
  bool scene_normals_ = false;
  std::vector<float> vp_;  // viewpoints, 3 per viewpoint
  int num_vp_ = 0;
  std::size_t scene_n_ = 0;
  double prepare_ms_ = 0;
  Structure active_ = Structure::Dense;
  std::uint64_t fallbacks_ = 0;
};

}  // namespace tpsc::lik
