#include "tpsc/likelihood/likelihood.h"

#include <emmintrin.h>
#include <immintrin.h>
#include <omp.h>
#include <xmmintrin.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <stdexcept>

#include "tpsc/sdk/color.h"
#include "tpsc/sdk/cpu.h"
#include "tpsc/sdk/geometry.h"

namespace tpsc::lik {

using sdk::color::hs_bin;

Likelihood::Likelihood(Variant variant, const Settings& settings)
    : variant_(variant), s_(settings) {
  if (!(s_.radius > 0.0f)) throw std::invalid_argument("radius must be > 0");
  if (!(s_.sigma > 0.0f)) throw std::invalid_argument("sigma must be > 0");
  if (s_.hue_bins < 1 || s_.sat_bins < 1 || s_.hue_bins * s_.sat_bins > 4096)
    throw std::invalid_argument("hue_bins * sat_bins must be in [1, 4096]");
  if (!(s_.alpha_c >= 0.0 && s_.alpha_c <= 1.0))
    throw std::invalid_argument("alpha_c must be in [0, 1]");
  if (!(s_.min_visible >= 0.0f && s_.min_visible <= 1.0f))
    throw std::invalid_argument("min_visible must be in [0, 1]");
}

Likelihood::~Likelihood() = default;

void Likelihood::set_model(const sdk::ObjectModel& model) {
  const sdk::PointCloud& c = model.surface;
  const std::size_t n = c.size();
  mx_.clear();
  my_.clear();
  mz_.clear();
  mnx_.clear();
  mny_.clear();
  mnz_.clear();
  mbin_.clear();
  model_normals_ = c.has_normals();
  const bool colors = c.has_colors();
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = &c.xyz[3 * i];
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) continue;
    float nn[3] = {0, 0, 0};
    if (model_normals_) {
      const float* q = &c.normal[3 * i];
      if (!std::isfinite(q[0]) || !std::isfinite(q[1]) || !std::isfinite(q[2])) continue;
      nn[0] = q[0];
      nn[1] = q[1];
      nn[2] = q[2];
    }
    mx_.push_back(p[0]);
    my_.push_back(p[1]);
    mz_.push_back(p[2]);
    mnx_.push_back(nn[0]);
    mny_.push_back(nn[1]);
    mnz_.push_back(nn[2]);
    mbin_.push_back(static_cast<std::uint16_t>(
        colors ? hs_bin(c.rgb[3 * i], c.rgb[3 * i + 1], c.rgb[3 * i + 2], s_.hue_bins, s_.sat_bins)
               : hs_bin(255, 255, 255, s_.hue_bins, s_.sat_bins)));
  }
  min_visible_ = min_visible_count(s_.min_visible, mx_.size());
}

void Likelihood::prepare(const sdk::PointCloud& scene) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t n = scene.size();
  const float* xyz = scene.xyz.data();
  vp_.clear();
  for (const auto& v : scene.viewpoints) vp_.insert(vp_.end(), v.begin(), v.end());
  if (vp_.empty()) vp_ = {0.0f, 0.0f, 0.0f};
  num_vp_ = static_cast<int>(vp_.size() / 3);
  active_ = s_.structure;
  if (s_.structure == Structure::Field) {
    if (prepare_field(scene)) {
      prepare_ms_ =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      return;
    }
    active_ = Structure::Dense;
    ++fallbacks_;
  }
  const SortedCells* grid;
  if (active_ == Structure::Dense) {
    dense_.build(xyz, n, s_.radius);
    grid = &dense_;
  } else {
    hash_.build(xyz, n, s_.radius);
    grid = &hash_;
  }
  const auto& pts = grid->points();
  scene_n_ = pts.size();
  scene_normals_ = scene.has_normals();
  const bool colors = scene.has_colors();
  snx_.assign(pts.size(), 0.0f);
  sny_.assign(pts.size(), 0.0f);
  snz_.assign(pts.size(), 0.0f);
  sbin_.assign(pts.size(), 0);
  const int white = hs_bin(255, 255, 255, s_.hue_bins, s_.sat_bins);
  for (std::size_t k = 0; k < pts.size(); ++k) {
    const std::size_t i = pts[k].index;
    if (scene_normals_) {
      const float a = scene.normal[3 * i], b = scene.normal[3 * i + 1], c = scene.normal[3 * i + 2];
      // A non-finite scene normal is stored as the zero vector (normal term beta / 2).
      if (std::isfinite(a) && std::isfinite(b) && std::isfinite(c)) {
        snx_[k] = a;
        sny_[k] = b;
        snz_[k] = c;
      }
    }
    sbin_[k] =
        static_cast<std::uint16_t>(colors ? hs_bin(scene.rgb[3 * i], scene.rgb[3 * i + 1],
                                                   scene.rgb[3 * i + 2], s_.hue_bins, s_.sat_bins)
                                          : white);
  }
  prepare_ms_ =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

bool Likelihood::prepare_field(const sdk::PointCloud& scene) {
  const std::size_t n = scene.size();
  const int threads = s_.threads > 0 ? s_.threads : omp_get_max_threads();
  const float h = s_.field_cell > 0.0f ? s_.field_cell : 0.5f * s_.radius;
  // No growing of the cell: a coarse field on a wide uncropped scene (frame 0, or while the
  // track is lost and the crop passes everything) gives distances too poor to re-acquire the
  // object; the exact grid is used for such a frame instead.
  if (!field_.build(scene.xyz.data(), n, s_.radius, h, s_.field_max_bytes, threads, false, s_.avx2))
    return false;
  const std::size_t m = field_.slots();
  scene_n_ = m;
  scene_normals_ = scene.has_normals();
  const bool colors = scene.has_colors();
  const int white = hs_bin(255, 255, 255, s_.hue_bins, s_.sat_bins);
  // One record per slot plus a sentinel (index m) far away: "no candidate" reads it and gets
  // d2 > r^2, i.e. e = 1, without a branch.
  frec_.resize(m + 1);
  const auto& slot = field_.slot_of_point();
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t k = slot[i];
    if (k == FieldGrid::kNone) continue;
    FieldRecord& f = frec_[k];
    f.x = scene.xyz[3 * i];
    f.y = scene.xyz[3 * i + 1];
    f.z = scene.xyz[3 * i + 2];
    f.nx = f.ny = f.nz = 0.0f;
    if (scene_normals_) {
      const float a = scene.normal[3 * i], b = scene.normal[3 * i + 1], c = scene.normal[3 * i + 2];
      if (std::isfinite(a) && std::isfinite(b) && std::isfinite(c)) {
        f.nx = a;
        f.ny = b;
        f.nz = c;
      }
    }
    f.bin =
        static_cast<std::uint32_t>(colors ? hs_bin(scene.rgb[3 * i], scene.rgb[3 * i + 1],
                                                   scene.rgb[3 * i + 2], s_.hue_bins, s_.sat_bins)
                                          : white);
    f.pad = 0;
  }
  constexpr float kFar = 1e15f;
  frec_[m] = FieldRecord{kFar, kFar, kFar, 0.0f, 0.0f, 0.0f, 0u, 0u};
  return true;
}

namespace {

// One particle's colour-histogram counts (at most 4096 bins, see the constructor), zeroed: on the
// stack up to 256 bins, on the heap beyond. Without colour, nothing to count.
template <bool kColor>
struct ParticleHistograms {
  explicit ParticleHistograms(int nbins) {
    if (kColor && nbins > 256) {
      big_model.assign(4096, 0);
      big_scene.assign(4096, 0);
      model = big_model.data();
      scene = big_scene.data();
    }
  }
  ParticleHistograms(const ParticleHistograms&) = delete;
  ParticleHistograms& operator=(const ParticleHistograms&) = delete;
  std::uint32_t small_model[kColor ? 256 : 1] = {};
  std::uint32_t small_scene[kColor ? 256 : 1] = {};
  std::vector<std::uint32_t> big_model, big_scene;
  std::uint32_t* model = small_model;
  std::uint32_t* scene = small_scene;
};

}  // namespace

namespace {

// What the field kernel reads, in locals (no aliasing through `this` in the loops).
struct FieldView {
  const float *mx, *my, *mz, *mnx, *mny, *mnz;  // model, SoA
  const std::uint16_t* mbin;
  std::size_t n;
  const float* vp;  // viewpoints, 3 each
  int nvp;
  bool vis_test;
  float ox, oy, oz, ih, umax, vmax, wmax;  // field geometry
  int fnx, fny;
  const std::uint32_t* cells;
  std::uint32_t none;  // the sentinel record's slot
  const FieldRecord* rec;
  float inv_r, r2, half_beta;
};

struct FieldSums {
  double sum = 0.0;
  int visible = 0, matched = 0;
};

constexpr std::size_t kBlock = 256;

// Pass 1's results for a block of model points (padded for 8 lanes).
struct FieldBlock {
  alignas(64) float x[kBlock + 8], y[kBlock + 8], z[kBlock + 8];
  alignas(64) float nx[kBlock + 8], ny[kBlock + 8], nz[kBlock + 8];
  alignas(64) std::int32_t cell[kBlock + 8];
  alignas(64) std::int32_t vis[kBlock + 8];
};

// Pass 1 for model points [b0, b0 + cnt): transform, visibility and cell, with no memory
// indirection (vectorised, at the width of the kernel it is inlined into); lanes up to `pad`
// are invisible. The same IEEE operations at any width.
inline __attribute__((always_inline)) void field_pass1(const FieldView& f, const float R[9],
                                                       const float t[3], std::size_t b0,
                                                       std::size_t cnt, std::size_t pad,
                                                       FieldBlock& b) {
  const float tx = t[0], ty = t[1], tz = t[2];
  const float ox = f.ox, oy = f.oy, oz = f.oz, ih = f.ih;
  const float umax = f.umax, vmax = f.vmax, wmax = f.wmax;
  const int fnx = f.fnx, fny = f.fny;
  const float *mx = f.mx + b0, *my = f.my + b0, *mz = f.mz + b0;
  const float *mnx = f.mnx + b0, *mny = f.mny + b0, *mnz = f.mnz + b0;
  const std::int32_t all_vis = !f.vis_test;
#pragma omp simd
  for (std::size_t j = 0; j < cnt; ++j) {
    const float nx = R[0] * mnx[j] + R[1] * mny[j] + R[2] * mnz[j];
    const float ny = R[3] * mnx[j] + R[4] * mny[j] + R[5] * mnz[j];
    const float nz = R[6] * mnx[j] + R[7] * mny[j] + R[8] * mnz[j];
    const float px = R[0] * mx[j] + R[1] * my[j] + R[2] * mz[j] + tx;
    const float py = R[3] * mx[j] + R[4] * my[j] + R[5] * mz[j] + ty;
    const float pz = R[6] * mx[j] + R[7] * my[j] + R[8] * mz[j] + tz;
    // Cell, branch-free: clamp (NaN -> 0) for a safe address, -1 outside the field.
    const float u = (px - ox) * ih, v = (py - oy) * ih, w = (pz - oz) * ih;
    const bool inside = (u >= 0.0f) & (v >= 0.0f) & (w >= 0.0f) & (u < umax + 0.5f) &
                        (v < vmax + 0.5f) & (w < wmax + 0.5f);
    float uc = u > 0.0f ? u : 0.0f, vc = v > 0.0f ? v : 0.0f, wc = w > 0.0f ? w : 0.0f;
    uc = uc < umax ? uc : umax;
    vc = vc < vmax ? vc : vmax;
    wc = wc < wmax ? wc : wmax;
    const std::int32_t c =
        (static_cast<std::int32_t>(wc) * fny + static_cast<std::int32_t>(vc)) * fnx +
        static_cast<std::int32_t>(uc);
    b.cell[j] = inside ? c : -1;
    b.vis[j] = all_vis;
    b.x[j] = px;
    b.y[j] = py;
    b.z[j] = pz;
    b.nx[j] = nx;
    b.ny[j] = ny;
    b.nz[j] = nz;
  }
  // Visibility, one viewpoint at a time (a simple loop each: vectorised).
  for (int v = 0; v < f.nvp && f.vis_test; ++v) {
    const float cx = f.vp[3 * v], cy = f.vp[3 * v + 1], cz = f.vp[3 * v + 2];
#pragma omp simd
    for (std::size_t j = 0; j < cnt; ++j)
      b.vis[j] |=
          b.nx[j] * (cx - b.x[j]) + b.ny[j] * (cy - b.y[j]) + b.nz[j] * (cz - b.z[j]) > 0.0f;
  }
  for (std::size_t j = cnt; j < pad; ++j) {
    b.cell[j] = -1;
    b.vis[j] = 0;
    b.x[j] = b.y[j] = b.z[j] = b.nx[j] = b.ny[j] = b.nz[j] = 0.0f;
  }
}

// Lane l's candidate record: its cell's slot, or the sentinel (outside the field, no point).
inline const FieldRecord* field_record(const FieldView& f, std::int32_t c) {
  std::uint32_t k = f.cells[c < 0 ? 0 : c];
  k = (c >= 0 && k < f.none) ? k : f.none;
  return f.rec + k;
}

// 4 bits at a time (no POPCNT in the x86-64 baseline: __builtin_popcount is a library call).
inline int bits4(unsigned m) { return static_cast<int>((0x4332322132212110ull >> (4 * m)) & 0xF); }

// A group of kLanes model points [i0, i0 + kLanes) after pass 2: their e (0 for invisible lanes)
// added to D_p's double sum one after the other, in model order; the visible and matched
// (`hit`: within r and visible) counts; per matched lane one count in the model point's and the
// record's colour bin. The same for both kernel widths.
template <bool kColor, int kLanes>
inline __attribute__((always_inline)) void add_group(const FieldView& f, std::size_t i0,
                                                     const float* e, unsigned vmask, unsigned hit,
                                                     const std::uint32_t* bin, FieldSums& acc,
                                                     std::uint32_t* hm, std::uint32_t* hs) {
  for (int l = 0; l < kLanes; ++l) acc.sum += static_cast<double>(e[l]);
  for (int q = 0; q < kLanes; q += 4) acc.visible += bits4((vmask >> q) & 15u);
  if constexpr (kColor) {
    for (int q = 0; q < kLanes; q += 4) acc.matched += bits4((hit >> q) & 15u);
    for (int l = 0; l < kLanes; ++l) {
      const std::uint32_t h = (hit >> l) & 1u;
      hm[f.mbin[i0 + l < f.n ? i0 + l : 0]] += h;
      hs[bin[l]] += h;
    }
  }
}

// One particle's D_p sum, visible / matched counts and histograms over the field: pass 2 per
// group of 4 lanes (SSE2): the candidate slots (scalar loads), their records as two 16-byte loads
// each, transposed to SoA, then the exact distance, normal term and e with the scalar
// expressions lane by lane. D_p's double sum stays in model order: the lanes are added one after
// the other, an invisible lane adding +0.0 (exact: the sum is never -0.0).
template <bool kColor>
void field_particle_sse(const FieldView& f, const float R[9], const float t[3], FieldSums& out,
                        std::uint32_t* hm, std::uint32_t* hs) {
  const __m128 vinv_r = _mm_set1_ps(f.inv_r), vr2 = _mm_set1_ps(f.r2),
               vhalf_beta = _mm_set1_ps(f.half_beta), vone = _mm_set1_ps(1.0f);
  FieldBlock b;
  out = FieldSums{};
  for (std::size_t b0 = 0; b0 < f.n; b0 += kBlock) {
    const std::size_t cnt = std::min(kBlock, f.n - b0);
    field_pass1(f, R, t, b0, cnt, (cnt + 3) & ~std::size_t{3}, b);
    for (std::size_t j = 0; j < cnt; j += 4) {
      const __m128i vis = _mm_cmpgt_epi32(
          _mm_load_si128(reinterpret_cast<const __m128i*>(b.vis + j)), _mm_setzero_si128());
      const int vmask = _mm_movemask_ps(_mm_castsi128_ps(vis));
      if (vmask == 0) continue;  // sum += 0.0 four times: nothing
      const FieldRecord* r[4];
      for (int l = 0; l < 4; ++l) r[l] = field_record(f, b.cell[j + l]);
      __m128 X = _mm_load_ps(&r[0]->x), Y = _mm_load_ps(&r[1]->x), Z = _mm_load_ps(&r[2]->x),
             NX = _mm_load_ps(&r[3]->x);
      _MM_TRANSPOSE4_PS(X, Y, Z, NX);  // rows x, y, z, nx of lanes 0..3
      __m128 NY = _mm_load_ps(&r[0]->ny), NZ = _mm_load_ps(&r[1]->ny), BN = _mm_load_ps(&r[2]->ny),
             PD = _mm_load_ps(&r[3]->ny);
      _MM_TRANSPOSE4_PS(NY, NZ, BN, PD);  // rows ny, nz, bin, pad
      const __m128 dx = _mm_sub_ps(X, _mm_load_ps(b.x + j));
      const __m128 dy = _mm_sub_ps(Y, _mm_load_ps(b.y + j));
      const __m128 dz = _mm_sub_ps(Z, _mm_load_ps(b.z + j));
      const __m128 d2 =
          _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
      const __m128 dot = _mm_add_ps(
          _mm_add_ps(_mm_mul_ps(_mm_load_ps(b.nx + j), NX), _mm_mul_ps(_mm_load_ps(b.ny + j), NY)),
          _mm_mul_ps(_mm_load_ps(b.nz + j), NZ));
      const __m128 e0 = _mm_add_ps(_mm_mul_ps(_mm_sqrt_ps(d2), vinv_r),
                                   _mm_mul_ps(vhalf_beta, _mm_sub_ps(vone, dot)));
      const __m128 hit = _mm_cmple_ps(d2, vr2);
      const __m128 use = _mm_and_ps(hit, _mm_cmplt_ps(e0, vone));
      __m128 e = _mm_or_ps(_mm_and_ps(use, e0), _mm_andnot_ps(use, vone));
      e = _mm_and_ps(e, _mm_castsi128_ps(vis));  // invisible: +0.0
      alignas(16) float ev[4];
      alignas(16) std::uint32_t sb[4];
      _mm_store_ps(ev, e);
      _mm_store_si128(reinterpret_cast<__m128i*>(sb), _mm_castps_si128(BN));
      const auto hmask =
          static_cast<unsigned>(_mm_movemask_ps(_mm_and_ps(hit, _mm_castsi128_ps(vis))));
      add_group<kColor, 4>(f, b0 + j, ev, static_cast<unsigned>(vmask), hmask, sb, out, hm, hs);
    }
  }
}

// The same with pass 1 and pass 2 8 lanes wide (AVX2; no FMA: the same IEEE operations and the
// same model-order sum, so the same bits as field_particle_sse).
template <bool kColor>
__attribute__((target("avx2"))) void field_particle_avx2(const FieldView& f, const float R[9],
                                                         const float t[3], FieldSums& out,
                                                         std::uint32_t* hm, std::uint32_t* hs) {
  const __m256 vinv_r = _mm256_set1_ps(f.inv_r), vr2 = _mm256_set1_ps(f.r2),
               vhalf_beta = _mm256_set1_ps(f.half_beta), vone = _mm256_set1_ps(1.0f);
  // Four 8-lane rows from the 16-byte halves of records 0..7: lane l of row k is record l's
  // float k (records l and l + 4 share a 128-bit half of each row).
  auto rows = [](const FieldRecord* const* r, std::size_t off, __m256& a, __m256& b, __m256& c,
                 __m256& d) __attribute__((target("avx2"))) {
    auto half = [&](int l) {
      return reinterpret_cast<const float*>(reinterpret_cast<const char*>(r[l]) + off);
    };
    const __m256 r0 =
        _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_load_ps(half(0))), _mm_load_ps(half(4)), 1);
    const __m256 r1 =
        _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_load_ps(half(1))), _mm_load_ps(half(5)), 1);
    const __m256 r2 =
        _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_load_ps(half(2))), _mm_load_ps(half(6)), 1);
    const __m256 r3 =
        _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_load_ps(half(3))), _mm_load_ps(half(7)), 1);
    const __m256 t0 = _mm256_unpacklo_ps(r0, r1), t1 = _mm256_unpacklo_ps(r2, r3);
    const __m256 t2 = _mm256_unpackhi_ps(r0, r1), t3 = _mm256_unpackhi_ps(r2, r3);
    a = _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(1, 0, 1, 0));
    b = _mm256_shuffle_ps(t0, t1, _MM_SHUFFLE(3, 2, 3, 2));
    c = _mm256_shuffle_ps(t2, t3, _MM_SHUFFLE(1, 0, 1, 0));
    d = _mm256_shuffle_ps(t2, t3, _MM_SHUFFLE(3, 2, 3, 2));
  };
  FieldBlock b;
  out = FieldSums{};
  for (std::size_t b0 = 0; b0 < f.n; b0 += kBlock) {
    const std::size_t cnt = std::min(kBlock, f.n - b0);
    field_pass1(f, R, t, b0, cnt, (cnt + 7) & ~std::size_t{7}, b);
    for (std::size_t j = 0; j < cnt; j += 8) {
      const __m256i vis = _mm256_cmpgt_epi32(
          _mm256_load_si256(reinterpret_cast<const __m256i*>(b.vis + j)), _mm256_setzero_si256());
      const unsigned vmask = static_cast<unsigned>(_mm256_movemask_ps(_mm256_castsi256_ps(vis)));
      if (vmask == 0) continue;
      const FieldRecord* r[8];
      for (int l = 0; l < 8; ++l) r[l] = field_record(f, b.cell[j + l]);
      __m256 X, Y, Z, NX, NY, NZ, BN, PD;
      rows(r, offsetof(FieldRecord, x), X, Y, Z, NX);
      rows(r, offsetof(FieldRecord, ny), NY, NZ, BN, PD);
      (void)PD;
      const __m256 dx = _mm256_sub_ps(X, _mm256_load_ps(b.x + j));
      const __m256 dy = _mm256_sub_ps(Y, _mm256_load_ps(b.y + j));
      const __m256 dz = _mm256_sub_ps(Z, _mm256_load_ps(b.z + j));
      const __m256 d2 = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                                      _mm256_mul_ps(dz, dz));
      const __m256 dot = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(_mm256_load_ps(b.nx + j), NX),
                                                     _mm256_mul_ps(_mm256_load_ps(b.ny + j), NY)),
                                       _mm256_mul_ps(_mm256_load_ps(b.nz + j), NZ));
      const __m256 e0 = _mm256_add_ps(_mm256_mul_ps(_mm256_sqrt_ps(d2), vinv_r),
                                      _mm256_mul_ps(vhalf_beta, _mm256_sub_ps(vone, dot)));
      const __m256 hit = _mm256_cmp_ps(d2, vr2, _CMP_LE_OQ);
      const __m256 use = _mm256_and_ps(hit, _mm256_cmp_ps(e0, vone, _CMP_LT_OQ));
      __m256 e = _mm256_or_ps(_mm256_and_ps(use, e0), _mm256_andnot_ps(use, vone));
      e = _mm256_and_ps(e, _mm256_castsi256_ps(vis));  // invisible: +0.0
      alignas(32) float ev[8];
      alignas(32) std::uint32_t sb[8];
      _mm256_store_ps(ev, e);
      _mm256_store_si256(reinterpret_cast<__m256i*>(sb), _mm256_castps_si256(BN));
      const auto hmask =
          static_cast<unsigned>(_mm256_movemask_ps(_mm256_and_ps(hit, _mm256_castsi256_ps(vis))));
      add_group<kColor, 8>(f, b0 + j, ev, vmask, hmask, sb, out, hm, hs);
    }
  }
}

}  // namespace

template <bool kColor>
ParticleDetail Likelihood::particle_field(const float t[3], const float q_in[4]) const {
  float q[4] = {q_in[0], q_in[1], q_in[2], q_in[3]};
  sdk::geom::quat_normalize(q);
  float R[9];
  sdk::geom::quat_to_matrix(q, R);
  const int nbins = s_.hue_bins * s_.sat_bins;
  ParticleHistograms<kColor> hist(nbins);
  std::uint32_t* hm = hist.model;
  std::uint32_t* hs = hist.scene;
  const std::size_t n = mx_.size();
  const std::uint32_t* cells = field_.cells();
  if (cells == nullptr || field_.nx() == 0) {
    // No scene point: every visible point has e = 1.
    const float tx = t[0], ty = t[1], tz = t[2];
    const float *mx = mx_.data(), *my = my_.data(), *mz = mz_.data();
    const float *mnx = mnx_.data(), *mny = mny_.data(), *mnz = mnz_.data();
    const float* vp = vp_.data();
    int visible = 0;
    for (std::size_t i = 0; i < n; ++i) {
      bool vis = !model_normals_;
      const float nx = R[0] * mnx[i] + R[1] * mny[i] + R[2] * mnz[i];
      const float ny = R[3] * mnx[i] + R[4] * mny[i] + R[5] * mnz[i];
      const float nz = R[6] * mnx[i] + R[7] * mny[i] + R[8] * mnz[i];
      const float px = R[0] * mx[i] + R[1] * my[i] + R[2] * mz[i] + tx;
      const float py = R[3] * mx[i] + R[4] * my[i] + R[5] * mz[i] + ty;
      const float pz = R[6] * mx[i] + R[7] * my[i] + R[8] * mz[i] + tz;
      for (int v = 0; v < num_vp_; ++v)
        vis |= nx * (vp[3 * v] - px) + ny * (vp[3 * v + 1] - py) + nz * (vp[3 * v + 2] - pz) > 0.0f;
      visible += vis;
    }
    return finish_detail(visible, visible, 0, hm, hs, nbins);
  }
  FieldView f;
  f.mx = mx_.data();
  f.my = my_.data();
  f.mz = mz_.data();
  f.mnx = mnx_.data();
  f.mny = mny_.data();
  f.mnz = mnz_.data();
  f.mbin = mbin_.data();
  f.n = n;
  f.vp = vp_.data();
  f.nvp = num_vp_;
  f.vis_test = model_normals_;
  f.ox = field_.ox();
  f.oy = field_.oy();
  f.oz = field_.oz();
  f.ih = field_.inv_h();
  f.fnx = field_.nx();
  f.fny = field_.ny();
  f.umax = static_cast<float>(field_.nx()) - 0.5f;
  f.vmax = static_cast<float>(field_.ny()) - 0.5f;
  f.wmax = static_cast<float>(field_.nz()) - 0.5f;
  f.cells = cells;
  f.none = static_cast<std::uint32_t>(field_.slots());
  f.rec = frec_.data();
  f.inv_r = 1.0f / s_.radius;
  f.r2 = s_.radius * s_.radius;
  f.half_beta = (scene_normals_ && model_normals_) ? 0.5f * s_.beta : 0.0f;
  FieldSums sums;
  if (s_.avx2 && sdk::cpu_has_avx2())
    field_particle_avx2<kColor>(f, R, t, sums, hm, hs);
  else
    field_particle_sse<kColor>(f, R, t, sums, hm, hs);
  return finish_detail(sums.sum, sums.visible, sums.matched, hm, hs, nbins);
}

ParticleDetail Likelihood::finish_detail(double sum, int visible, int matched,
                                         const std::uint32_t* hm, const std::uint32_t* hs,
                                         int nbins) const {
  ParticleDetail d;
  d.visible = visible;
  d.matched = matched;
  const int seen = std::max(visible, min_visible_);  // the shortfall counts as unmatched
  d.dp = seen > 0 ? (sum + (seen - visible)) / seen : 1.0;
  if (variant_ != Variant::Point) {
    if (matched > 0) {
      double bc = 0.0;
      for (int b = 0; b < nbins; ++b)
        if (hm[b] && hs[b]) bc += std::sqrt(static_cast<double>(hm[b]) * hs[b]);
      bc /= std::max(matched, min_visible_);
      d.dc = std::sqrt(std::max(0.0, 1.0 - bc));
    } else {
      d.dc = 1.0;
    }
  }
  switch (variant_) {
    case Variant::Point:
      d.df = d.dp;
      break;
    case Variant::Color:
      d.df = d.dc;
      break;
    case Variant::Fused:
      d.df = (1.0 - s_.alpha_c) * d.dp + s_.alpha_c * d.dc;
      break;
  }
  return d;
}

template <class Grid, bool kColor>
ParticleDetail Likelihood::particle(const Grid& grid, const float t[3], const float q_in[4]) const {
  float q[4] = {q_in[0], q_in[1], q_in[2], q_in[3]};
  sdk::geom::quat_normalize(q);
  float R[9];
  sdk::geom::quat_to_matrix(q, R);
  const float tx = t[0], ty = t[1], tz = t[2];
  const float inv_r = 1.0f / s_.radius;
  const float half_beta = (scene_normals_ && model_normals_) ? 0.5f * s_.beta : 0.0f;
  const std::size_t n = mx_.size();
  const float* vp = vp_.data();
  const int nvp = num_vp_;
  double sum = 0.0;
  int visible = 0, matched = 0;
  const int nbins = s_.hue_bins * s_.sat_bins;
  ParticleHistograms<kColor> hist(nbins);
  std::uint32_t* hm = hist.model;
  std::uint32_t* hs = hist.scene;
  for (std::size_t i = 0; i < n; ++i) {
    const float nx = R[0] * mnx_[i] + R[1] * mny_[i] + R[2] * mnz_[i];
    const float ny = R[3] * mnx_[i] + R[4] * mny_[i] + R[5] * mnz_[i];
    const float nz = R[6] * mnx_[i] + R[7] * mny_[i] + R[8] * mnz_[i];
    const float px = R[0] * mx_[i] + R[1] * my_[i] + R[2] * mz_[i] + tx;
    const float py = R[3] * mx_[i] + R[4] * my_[i] + R[5] * mz_[i] + ty;
    const float pz = R[6] * mx_[i] + R[7] * my_[i] + R[8] * mz_[i] + tz;
    if (model_normals_) {
      bool vis = false;
      for (int v = 0; v < nvp; ++v) {
        const float f =
            nx * (vp[3 * v] - px) + ny * (vp[3 * v + 1] - py) + nz * (vp[3 * v + 2] - pz);
        if (f > 0.0f) {
          vis = true;
          break;
        }
      }
      if (!vis) continue;
    }
    ++visible;
    float d2;
    const int k = grid.nearest(px, py, pz, d2);
    if (k < 0) {
      sum += 1.0;
      continue;
    }
    const float dot = nx * snx_[k] + ny * sny_[k] + nz * snz_[k];
    const float e = std::sqrt(d2) * inv_r + half_beta * (1.0f - dot);
    sum += e < 1.0f ? e : 1.0f;
    if constexpr (kColor) {
      ++matched;
      ++hm[mbin_[i]];
      ++hs[sbin_[k]];
    }
  }
  return finish_detail(sum, visible, matched, hm, hs, nbins);
}

template <class Grid>
ParticleDetail Likelihood::dispatch_color(const Grid& grid, const float t[3],
                                          const float q[4]) const {
  if (variant_ == Variant::Point) return particle<Grid, false>(grid, t, q);
  return particle<Grid, true>(grid, t, q);
}

ParticleDetail Likelihood::one(const float t[3], const float q[4]) const {
  if (active_ == Structure::Field)
    return variant_ == Variant::Point ? particle_field<false>(t, q) : particle_field<true>(t, q);
  if (active_ == Structure::Dense) return dispatch_color(dense_, t, q);
  return dispatch_color(hash_, t, q);
}

ParticleDetail Likelihood::evaluate_one(const float t[3], const float q[4]) const {
  return one(t, q);
}

void Likelihood::evaluate(const sdk::ParticleSet& particles, sdk::LikelihoodModel::Result& out) {
  const std::size_t n = particles.size();
  if (particles.q.size() != 4 * n)
    throw std::invalid_argument("ParticleSet: q holds " + std::to_string(particles.q.size()) +
                                " floats for " + std::to_string(n) + " particles");
  out.log_likelihood.resize(n);
  out.distance.resize(n);
  std::uint64_t evals = 0;
  const int threads = s_.threads > 0 ? s_.threads : omp_get_max_threads();
  const float inv_sigma = 1.0f / s_.sigma;
  const long long nn = static_cast<long long>(n);
#pragma omp parallel for schedule(dynamic, 8) num_threads(threads) reduction(+ : evals)
  for (long long i = 0; i < nn; ++i) {
    const ParticleDetail d = one(&particles.t[3 * i], &particles.q[4 * i]);
    const float D = static_cast<float>(d.df);
    out.distance[i] = D;
    out.log_likelihood[i] = -(D * D) * inv_sigma;
    evals += static_cast<std::uint64_t>(d.visible);
  }
  out.point_evaluations = evals;
}

}  // namespace tpsc::lik
