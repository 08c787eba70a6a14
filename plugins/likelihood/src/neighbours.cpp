#include "tpsc/likelihood/neighbours.h"

#include <emmintrin.h>
#include <immintrin.h>
#include <omp.h>

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <utility>

#include "tpsc/sdk/cpu.h"

namespace tpsc::lik {

Structure parse_structure(const std::string& s) {
  if (s == "dense") return Structure::Dense;
  if (s == "hash") return Structure::Hash;
  if (s == "field") return Structure::Field;
  throw std::invalid_argument("structure: unknown value '" + s + "' (dense | hash | field)");
}

bool SortedCells::setup(const float* xyz, std::size_t n, float r, float min_cell) {
  r_ = r;
  r2_ = r * r;
  s_ = std::max(r, min_cell);
  inv_s_ = 1.0f / s_;
  pts_.clear();
  nx_ = ny_ = nz_ = 0;
  float lo[3] = {std::numeric_limits<float>::max(), std::numeric_limits<float>::max(),
                 std::numeric_limits<float>::max()};
  float hi[3] = {-lo[0], -lo[1], -lo[2]};
  std::size_t finite = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = xyz + 3 * i;
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) continue;
    ++finite;
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], p[k]);
      hi[k] = std::max(hi[k], p[k]);
    }
  }
  if (finite == 0) return false;
  ox_ = lo[0];
  oy_ = lo[1];
  oz_ = lo[2];
  ext_[0] = hi[0] - lo[0];
  ext_[1] = hi[1] - lo[1];
  ext_[2] = hi[2] - lo[2];
  const float span = std::max(std::fabs(lo[0]), std::max(std::fabs(lo[1]), std::fabs(lo[2]))) +
                     std::max(ext_[0], std::max(ext_[1], ext_[2]));
  eps_ = 4e-7f * span + 1e-9f;
  return true;
}

namespace {
inline int cell_of(float c, float o, float inv_s, int n) {
  int i = static_cast<int>((c - o) * inv_s);
  return i < 0 ? 0 : (i >= n ? n - 1 : i);
}
// floor / ceil for |x| < 2^20 without a libm call (no SSE4.1 round instruction at the baseline
// x86-64 ISA).
inline int ifloor(float x) {
  const int i = static_cast<int>(x);
  return i - (static_cast<float>(i) > x);
}
inline int iceil(float x) {
  const int i = static_cast<int>(x);
  return i + (static_cast<float>(i) < x);
}
inline bool finite3(const float* p) {
  return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
}
}  // namespace

void DenseGrid::build(const float* xyz, std::size_t n, float r, std::size_t max_cells) {
  start_.assign(1, 0);
  near_.clear();
  mem_ = 0;
  if (!setup(xyz, n, r, r)) return;
  for (;;) {
    nx_ = static_cast<int>(ext_[0] * inv_s_) + 1;
    ny_ = static_cast<int>(ext_[1] * inv_s_) + 1;
    nz_ = static_cast<int>(ext_[2] * inv_s_) + 1;
    const double cells = static_cast<double>(nx_) * ny_ * nz_;
    if (cells <= static_cast<double>(max_cells)) break;
    s_ *= static_cast<float>(std::cbrt(cells / static_cast<double>(max_cells)) * 1.01);
    inv_s_ = 1.0f / s_;
  }
  const std::size_t ncells = static_cast<std::size_t>(nx_) * ny_ * nz_;
  std::vector<std::uint32_t> cell(n);
  start_.assign(ncells + 1, 0);
  std::size_t finite = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = xyz + 3 * i;
    if (!finite3(p)) {
      cell[i] = ~0u;
      continue;
    }
    const std::size_t c = (static_cast<std::size_t>(cell_of(p[2], oz_, inv_s_, nz_)) * ny_ +
                           cell_of(p[1], oy_, inv_s_, ny_)) *
                              nx_ +
                          cell_of(p[0], ox_, inv_s_, nx_);
    cell[i] = static_cast<std::uint32_t>(c);
    ++start_[c + 1];
    ++finite;
  }
  for (std::size_t c = 0; c < ncells; ++c) start_[c + 1] += start_[c];
  pts_.resize(finite);
  std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
  for (std::size_t i = 0; i < n; ++i) {
    if (cell[i] == ~0u) continue;
    const float* p = xyz + 3 * i;
    pts_[fill[cell[i]]++] = GridPoint{p[0], p[1], p[2], static_cast<std::uint32_t>(i)};
  }
  // Dilate the occupancy by one cell along each axis in turn (separable).
  near_.assign(ncells, 0);
  for (std::size_t c = 0; c < ncells; ++c) near_[c] = start_[c + 1] > start_[c];
  const std::size_t stride[3] = {1, static_cast<std::size_t>(nx_),
                                 static_cast<std::size_t>(nx_) * ny_};
  const int dims[3] = {nx_, ny_, nz_};
  std::vector<std::uint8_t> tmp(ncells);
  for (int a = 0; a < 3; ++a) {
    for (std::size_t c = 0; c < ncells; ++c) {
      const int i = static_cast<int>((c / stride[a]) % static_cast<std::size_t>(dims[a]));
      std::uint8_t v = near_[c];
      if (i > 0) v |= near_[c - stride[a]];
      if (i + 1 < dims[a]) v |= near_[c + stride[a]];
      tmp[c] = v;
    }
    near_.swap(tmp);
  }
  mem_ = pts_.size() * sizeof(GridPoint) + start_.size() * sizeof(std::uint32_t) + near_.size();
}

void HashGrid::build(const float* xyz, std::size_t n, float r) {
  table_.clear();
  mem_ = 0;
  // 21 bits per axis: the cell size grows only for scenes wider than 2^21 cells.
  if (!setup(xyz, n, r, r)) return;
  const float widest = std::max(ext_[0], std::max(ext_[1], ext_[2]));
  if (widest * inv_s_ > 2.0e6f) {
    s_ = widest / 2.0e6f;
    inv_s_ = 1.0f / s_;
  }
  nx_ = static_cast<int>(ext_[0] * inv_s_) + 1;
  ny_ = static_cast<int>(ext_[1] * inv_s_) + 1;
  nz_ = static_cast<int>(ext_[2] * inv_s_) + 1;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed;
  keyed.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = xyz + 3 * i;
    if (!finite3(p)) continue;
    keyed.emplace_back(key(cell_of(p[0], ox_, inv_s_, nx_), cell_of(p[1], oy_, inv_s_, ny_),
                           cell_of(p[2], oz_, inv_s_, nz_)),
                       static_cast<std::uint32_t>(i));
  }
  std::sort(keyed.begin(), keyed.end());  // by cell, then by index
  pts_.resize(keyed.size());
  std::size_t cells = 0;
  for (std::size_t k = 0; k < keyed.size(); ++k) {
    const float* p = xyz + 3 * keyed[k].second;
    pts_[k] = GridPoint{p[0], p[1], p[2], keyed[k].second};
    if (k == 0 || keyed[k].first != keyed[k - 1].first) ++cells;
  }
  std::size_t cap = 16;
  while (cap < 2 * cells) cap <<= 1;
  table_.assign(cap, Entry{kEmpty, 0, 0});
  mask_ = cap - 1;
  shift_ = 64;
  for (std::size_t c = cap; c > 1; c >>= 1) --shift_;
  for (std::size_t k = 0; k < keyed.size();) {
    std::size_t e = k;
    while (e < keyed.size() && keyed[e].first == keyed[k].first) ++e;
    std::size_t i = slot_of(keyed[k].first);
    while (table_[i].key != kEmpty) i = (i + 1) & mask_;
    table_[i] = Entry{keyed[k].first, static_cast<std::uint32_t>(k), static_cast<std::uint32_t>(e)};
    k = e;
  }
  mem_ = pts_.size() * sizeof(GridPoint) + table_.size() * sizeof(Entry);
}

namespace {

// The fast path's plane window [xa, xb] for rows [ya, yb] of plane iz, 8 cells at a time (AVX2):
// per cell the arithmetic and the rule of the 4-lane loop in FieldGrid::build, so the same
// field. False (nothing written) when the window takes more than two vectors or the row is
// narrower than the window.
__attribute__((target("avx2"))) bool splat_window_avx2(float* best, std::uint32_t* out,
                                                       std::size_t plane, int iz, int ya, int yb,
                                                       int xa, int xb, int nx, float oy, float hc,
                                                       float py, float dz, float x0, float R2,
                                                       std::uint32_t k) {
  const int nv = (xb - xa + 8) >> 3;
  if (nv > 2 || 8 * nv > nx) return false;
  const int ws = xa + 8 * nv - 1 <= nx - 1 ? xa : nx - 8 * nv;
  const __m256 vx0 = _mm256_set1_ps(x0), vh = _mm256_set1_ps(hc), vR2 = _mm256_set1_ps(R2);
  const __m256 lane = _mm256_setr_ps(0.0f, 1.0f, 2.0f, 3.0f, 4.0f, 5.0f, 6.0f, 7.0f);
  const __m256i ilane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256i lo = _mm256_set1_epi32(xa - 1), hi = _mm256_set1_epi32(xb + 1);
  const __m256i vk = _mm256_set1_epi32(static_cast<int>(k));
  __m256 mask[2], wdx[2];
  for (int j = 0; j < nv; ++j) {
    const __m256i idx = _mm256_add_epi32(_mm256_set1_epi32(ws + 8 * j), ilane);
    mask[j] = _mm256_castsi256_ps(
        _mm256_and_si256(_mm256_cmpgt_epi32(idx, lo), _mm256_cmpgt_epi32(hi, idx)));
    const __m256 fx = _mm256_add_ps(_mm256_set1_ps(static_cast<float>(ws + 8 * j)), lane);
    wdx[j] = _mm256_add_ps(vx0, _mm256_mul_ps(fx, vh));
  }
  for (int iy = ya; iy <= yb; ++iy) {
    const float dy = oy + (static_cast<float>(iy) + 0.5f) * hc - py;
    const float dyz = dz * dz + dy * dy;
    const std::size_t row = plane * static_cast<std::size_t>(iz) +
                            static_cast<std::size_t>(iy) * static_cast<std::size_t>(nx);
    float* __restrict brow = best + row + ws;
    std::uint32_t* __restrict orow = out + row + ws;
    const __m256 vdyz = _mm256_set1_ps(dyz);
    for (int j = 0; j < nv; ++j) {
      const __m256 d2 = _mm256_add_ps(vdyz, _mm256_mul_ps(wdx[j], wdx[j]));
      const __m256 b = _mm256_loadu_ps(brow + 8 * j);
      const __m256 take = _mm256_and_ps(mask[j], _mm256_and_ps(_mm256_cmp_ps(d2, vR2, _CMP_LE_OQ),
                                                               _mm256_cmp_ps(b, d2, _CMP_NLE_UQ)));
      _mm256_storeu_ps(brow + 8 * j,
                       _mm256_or_ps(_mm256_and_ps(take, d2), _mm256_andnot_ps(take, b)));
      const __m256i ti = _mm256_castps_si256(take);
      __m256i* op = reinterpret_cast<__m256i*>(orow + 8 * j);
      const __m256i o = _mm256_loadu_si256(op);
      _mm256_storeu_si256(op,
                          _mm256_or_si256(_mm256_and_si256(ti, vk), _mm256_andnot_si256(ti, o)));
    }
  }
  return true;
}

// The field's arrays and geometry as the splat loops read them.
struct SplatGrid {
  float* best;
  std::uint32_t* out;
  std::size_t plane;  // cells per z plane
  int nx, ny;
  float ox, oy, oz, hc, ih;
  float R2;  // squared splat radius
  float rr;  // splat radius in cells
};

// The plane-window path needs the rounding of u, dx and d2 to stay far below one cell:
// coordinates within 2^16 cells of the origin and a ball of at most ~28 cells.
constexpr int kMaxVec = 16;

// Rows [ya, yb] of plane iz through one x window [xa, xb], 4 cells at a time. False (nothing
// written) when the window is wider than a row.
bool splat_window_sse(const SplatGrid& g, int iz, int ya, int yb, int xa, int xb, float py,
                      float dz, float x0, std::uint32_t k) {
  const int nvp = (xb - xa + 4) >> 2;
  if (!(xa <= xb && 4 * nvp <= g.nx)) return false;
  const __m128 vR2 = _mm_set1_ps(g.R2), vh = _mm_set1_ps(g.hc), vx0 = _mm_set1_ps(x0);
  const __m128 lane = _mm_setr_ps(0.0f, 1.0f, 2.0f, 3.0f);
  const __m128i ilane = _mm_setr_epi32(0, 1, 2, 3);
  const __m128i vk = _mm_set1_epi32(static_cast<int>(k));
  const int ws = xa + 4 * nvp - 1 <= g.nx - 1 ? xa : g.nx - 4 * nvp;
  __m128 mask[kMaxVec], wdx[kMaxVec];
  const __m128i lo = _mm_set1_epi32(xa - 1), hi = _mm_set1_epi32(xb + 1);
  for (int j = 0; j < nvp; ++j) {
    const __m128i idx = _mm_add_epi32(_mm_set1_epi32(ws + 4 * j), ilane);
    mask[j] = _mm_castsi128_ps(_mm_and_si128(_mm_cmpgt_epi32(idx, lo), _mm_cmpgt_epi32(hi, idx)));
    // dx = x0 + float(ix) h per lane, float(ix) = float(ws + 4 j) + lane exactly.
    const __m128 fx = _mm_add_ps(_mm_set1_ps(static_cast<float>(ws + 4 * j)), lane);
    wdx[j] = _mm_add_ps(vx0, _mm_mul_ps(fx, vh));
  }
  for (int iy = ya; iy <= yb; ++iy) {
    const float dy = g.oy + (static_cast<float>(iy) + 0.5f) * g.hc - py;
    const float dyz = dz * dz + dy * dy;
    const std::size_t row = g.plane * static_cast<std::size_t>(iz) +
                            static_cast<std::size_t>(iy) * static_cast<std::size_t>(g.nx);
    float* __restrict brow = g.best + row + ws;
    std::uint32_t* __restrict orow = g.out + row + ws;
    const __m128 vdyz = _mm_set1_ps(dyz);
    for (int j = 0; j < nvp; ++j) {
      const __m128 d2 = _mm_add_ps(vdyz, _mm_mul_ps(wdx[j], wdx[j]));
      const __m128 b = _mm_loadu_ps(brow + 4 * j);
      const __m128 take =
          _mm_and_ps(mask[j], _mm_and_ps(_mm_cmple_ps(d2, vR2), _mm_cmpnle_ps(b, d2)));
      _mm_storeu_ps(brow + 4 * j, _mm_or_ps(_mm_and_ps(take, d2), _mm_andnot_ps(take, b)));
      const __m128i ti = _mm_castps_si128(take);
      __m128i* op = reinterpret_cast<__m128i*>(orow + 4 * j);
      const __m128i o = _mm_loadu_si128(op);
      _mm_storeu_si128(op, _mm_or_si128(_mm_and_si128(ti, vk), _mm_andnot_si128(ti, o)));
    }
  }
  return true;
}

// Rows [ya, yb] of plane iz, each over its own chord of the ball (only for far-from-origin scenes
// or huge balls; the plane window is the usual path). Per cell: dx = x0 + ix h,
// d2 = dyz + dx dx, taken iff d2 <= R2 and !(best <= d2). SSE2, 4 cells at a time on 4-cell
// boundaries of the whole array (a load then matches an earlier store exactly); lanes outside
// [xa, xb] are masked off and write back what they read; near the ends of the slab's cells
// [lo_idx, hi_idx) (where such lanes could be another thread's cells) the scalar loop runs.
// float(ix) = float(s) + lane is exact.
void splat_rows(const SplatGrid& g, int iz, int ya, int yb, float u, float py, float dz, float x0,
                std::uint32_t k, std::ptrdiff_t lo_idx, std::ptrdiff_t hi_idx) {
  const __m128 vR2 = _mm_set1_ps(g.R2), vh = _mm_set1_ps(g.hc), vx0 = _mm_set1_ps(x0);
  const __m128 lane = _mm_setr_ps(0.0f, 1.0f, 2.0f, 3.0f);
  const __m128i ilane = _mm_setr_epi32(0, 1, 2, 3);
  const __m128i vk = _mm_set1_epi32(static_cast<int>(k));
  for (int iy = ya; iy <= yb; ++iy) {
    const float dy = g.oy + (static_cast<float>(iy) + 0.5f) * g.hc - py;
    const float dyz = dz * dz + dy * dy;
    const float ryz = g.R2 - dyz;
    if (ryz < 0.0f) continue;
    const float rx = std::sqrt(ryz) * g.ih;
    // One cell of slack each side; the d2 <= R2 test below is the exact rule.
    const int xa = std::max(0, iceil(u - rx) - 1);
    const int xb = std::min(g.nx - 1, ifloor(u + rx) + 1);
    const std::size_t row = g.plane * static_cast<std::size_t>(iz) +
                            static_cast<std::size_t>(iy) * static_cast<std::size_t>(g.nx);
    float* __restrict brow = g.best + row;
    std::uint32_t* __restrict orow = g.out + row;
    const std::ptrdiff_t s0 =
        xa - static_cast<std::ptrdiff_t>((row + static_cast<std::size_t>(xa)) & 3u);
    if (static_cast<std::ptrdiff_t>(row) + s0 < lo_idx ||
        static_cast<std::ptrdiff_t>(row) + xb + 4 > hi_idx) {
      for (int ix = xa; ix <= xb; ++ix) {
        const float dx = x0 + static_cast<float>(ix) * g.hc;
        const float d2 = dyz + dx * dx;
        const float b = brow[ix];
        const bool take = (d2 <= g.R2) & !(b <= d2);
        brow[ix] = take ? d2 : b;
        orow[ix] = take ? k : orow[ix];
      }
      continue;
    }
    const __m128 vdyz = _mm_set1_ps(dyz);
    const __m128i lo = _mm_set1_epi32(xa - 1), hi = _mm_set1_epi32(xb + 1);
    for (int s = static_cast<int>(s0); s <= xb; s += 4) {
      const __m128i idx = _mm_add_epi32(_mm_set1_epi32(s), ilane);
      const __m128 mask =
          _mm_castsi128_ps(_mm_and_si128(_mm_cmpgt_epi32(idx, lo), _mm_cmpgt_epi32(hi, idx)));
      const __m128 fx = _mm_add_ps(_mm_set1_ps(static_cast<float>(s)), lane);
      const __m128 dx = _mm_add_ps(vx0, _mm_mul_ps(fx, vh));
      const __m128 d2 = _mm_add_ps(vdyz, _mm_mul_ps(dx, dx));
      const __m128 b = _mm_loadu_ps(brow + s);
      const __m128 take = _mm_and_ps(mask, _mm_and_ps(_mm_cmple_ps(d2, vR2), _mm_cmpnle_ps(b, d2)));
      _mm_storeu_ps(brow + s, _mm_or_ps(_mm_and_ps(take, d2), _mm_andnot_ps(take, b)));
      const __m128i ti = _mm_castps_si128(take);
      __m128i* op = reinterpret_cast<__m128i*>(orow + s);
      const __m128i o = _mm_loadu_si128(op);
      _mm_storeu_si128(op, _mm_or_si128(_mm_and_si128(ti, vk), _mm_andnot_si128(ti, o)));
    }
  }
}

// Every point (m of them at sp, slot order) into the cells of its ball within z slab [z0, z1):
// a later slot replaces only at a strictly smaller d2, so ties go to the smaller slot, and the
// result does not depend on the thread count or the slab split. `fast`: the plane-window path
// (the rounding guard holds), `wide`: with AVX2.
void splat_slab(const SplatGrid& g, const float* sp, std::uint32_t m, int z0, int z1, bool fast,
                bool wide) {
  if (z1 <= z0) return;
  // 0xFF bytes: kNone in cell_, NaN in best_ (!(NaN <= d2) holds: the first point wins).
  std::memset(g.out + g.plane * z0, 0xFF, g.plane * (z1 - z0) * sizeof(std::uint32_t));
  std::memset(g.best + g.plane * z0, 0xFF, g.plane * (z1 - z0) * sizeof(float));
  const std::ptrdiff_t lo_idx = static_cast<std::ptrdiff_t>(g.plane) * z0,
                       hi_idx = static_cast<std::ptrdiff_t>(g.plane) * z1;
  for (std::uint32_t k = 0; k < m; ++k) {
    const float px = sp[3 * k], py = sp[3 * k + 1], pz = sp[3 * k + 2];
    // Cell i has its centre at o + (i + 0.5) h; the ball |c - p| <= R spans
    // i in [(p - o - R) / h - 0.5, (p - o + R) / h - 0.5].
    const float w = (pz - g.oz) * g.ih - 0.5f;
    const int za = std::max(z0, iceil(w - g.rr));
    const int zb = std::min(z1 - 1, ifloor(w + g.rr));
    if (za > zb) continue;
    const float v = (py - g.oy) * g.ih - 0.5f, u = (px - g.ox) * g.ih - 0.5f;
    const float x0 = g.ox + 0.5f * g.hc - px;
    for (int iz = za; iz <= zb; ++iz) {
      const float dz = g.oz + (static_cast<float>(iz) + 0.5f) * g.hc - pz;
      const float rz = g.R2 - dz * dz;
      if (rz < 0.0f) continue;
      const float ry = std::sqrt(rz) * g.ih;
      const int ya = std::max(0, iceil(v - ry));
      const int yb = std::min(g.ny - 1, ifloor(v + ry));
      if (fast) {
        // One x window for the whole plane: the union of its rows' ranges (rx <= ry holds in
        // float, so [iceil(u - ry) - 1, ifloor(u + ry) + 1] contains every row's range). A cell
        // of the window outside its row's range is a cell more than one cell beyond that row's
        // ball chord: its d2 exceeds R2 by about h^2 or more, far above the float rounding
        // (guarded by `fast`), so the d2 <= R2 test rejects it exactly as the row range did,
        // and rows with ryz < 0 take nothing either. Same result, no sqrt per row.
        const int xa = std::max(0, iceil(u - ry) - 1);
        const int xb = std::min(g.nx - 1, ifloor(u + ry) + 1);
        if (wide && xa <= xb &&
            splat_window_avx2(g.best, g.out, g.plane, iz, ya, yb, xa, xb, g.nx, g.oy, g.hc, py, dz,
                              x0, g.R2, k))
          continue;
        if (splat_window_sse(g, iz, ya, yb, xa, xb, py, dz, x0, k)) continue;
      }
      splat_rows(g, iz, ya, yb, u, py, dz, x0, k, lo_idx, hi_idx);
    }
  }
}

}  // namespace

// The finite points, in slot order, and their bounding box.
void FieldGrid::gather(const float* xyz, std::size_t n, float lo[3], float hi[3]) {
  slot_of_point_.assign(n, kNone);
  sxyz_.clear();
  sxyz_.reserve(3 * n);
  for (int k = 0; k < 3; ++k) {
    lo[k] = std::numeric_limits<float>::max();
    hi[k] = -lo[k];
  }
  std::uint32_t m = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = xyz + 3 * i;
    if (!finite3(p)) continue;
    slot_of_point_[i] = m++;
    for (int k = 0; k < 3; ++k) {
      sxyz_.push_back(p[k]);
      lo[k] = std::min(lo[k], p[k]);
      hi[k] = std::max(hi[k], p[k]);
    }
  }
  slots_ = m;
}

// Origin and size of the box padded by r + h (a query farther than r outside the box has no
// point within r); with `grow`, h grows until the field fits max_bytes, else false.
bool FieldGrid::size_grid(const float lo[3], const float hi[3], float r, std::size_t max_bytes,
                          bool grow) {
  for (;;) {
    const float pad = r + h_;
    ox_ = lo[0] - pad;
    oy_ = lo[1] - pad;
    oz_ = lo[2] - pad;
    inv_h_ = 1.0f / h_;
    nx_ = static_cast<int>((hi[0] - lo[0] + 2 * pad) * inv_h_) + 1;
    ny_ = static_cast<int>((hi[1] - lo[1] + 2 * pad) * inv_h_) + 1;
    nz_ = static_cast<int>((hi[2] - lo[2] + 2 * pad) * inv_h_) + 1;
    const double cells = static_cast<double>(nx_) * ny_ * nz_;
    // Field (4 bytes) + build scratch (4 bytes) per cell.
    if (cells * 8.0 <= static_cast<double>(max_bytes)) break;
    if (!grow) {
      nx_ = ny_ = nz_ = 0;
      return false;
    }
    h_ *= static_cast<float>(std::cbrt(cells * 8.0 / static_cast<double>(max_bytes)) * 1.01);
  }
  fx_ = static_cast<float>(nx_);
  fy_ = static_cast<float>(ny_);
  fz_ = static_cast<float>(nz_);
  return true;
}

// z slabs of about equal work, 4 per thread taken as threads come free (a thread that the OS
// holds back, e.g. for the source's read-ahead, delays only its current slab): plane iz is
// weighted by the number of points whose z range [za, zb] (splat_slab) covers it. The slab split
// does not change the result. Returns the slab count; slab_ holds their bounds.
int FieldGrid::split_slabs(int threads, float rr) {
  const int nz = nz_;
  const int nslab = threads > 1 ? std::min(nz, 4 * threads) : 1;
  slab_.assign(static_cast<std::size_t>(nslab) + 1, nz);
  slab_[0] = 0;
  if (nslab <= 1) return nslab;
  const float* sp = sxyz_.data();
  std::vector<int>& wz = plane_work_;
  wz.assign(static_cast<std::size_t>(nz) + 1, 0);
  for (std::size_t k = 0; k < slots_; ++k) {
    const float w = (sp[3 * k + 2] - oz_) * inv_h_ - 0.5f;
    const int za = std::max(0, iceil(w - rr)), zb = std::min(nz - 1, ifloor(w + rr));
    if (za > zb) continue;
    ++wz[za];
    --wz[zb + 1];
  }
  long long total = 0, run = 0;
  for (int iz = 0; iz < nz; ++iz) {
    run += wz[iz];
    wz[iz] = static_cast<int>(run);
    total += run;
  }
  long long acc = 0;
  int t = 1;
  for (int iz = 0; iz < nz && t < nslab; ++iz) {
    acc += wz[iz];
    while (t < nslab && acc * nslab >= total * t) slab_[t++] = iz + 1;
  }
  for (; t < nslab; ++t) slab_[t] = nz;
  return nslab;
}

bool FieldGrid::build(const float* xyz, std::size_t n, float r, float h, std::size_t max_bytes,
                      int threads, bool grow, bool avx2) {
  // cell_ and best_ keep their size between frames (resize below initialises only growth; the
  // build overwrites every cell anyway).
  nx_ = ny_ = nz_ = 0;
  fx_ = fy_ = fz_ = 0.0f;
  h_req_ = h_ = h > 0.0f ? h : 0.5f * r;
  float lo[3], hi[3];
  gather(xyz, n, lo, hi);
  if (slots_ == 0) {
    cell_.clear();
    return true;
  }
  if (!size_grid(lo, hi, r, max_bytes, grow)) return false;
  const std::size_t plane = static_cast<std::size_t>(nx_) * ny_;
  const std::size_t ncells = plane * nz_;
  best_.resize(ncells);
  cell_.resize(ncells);
  const float R = r + h_ * 0.8660254f;
  const SplatGrid g{best_.data(), cell_.data(), plane, nx_,    ny_,   ox_,
                    oy_,          oz_,          h_,    inv_h_, R * R, R * inv_h_};
  const int nth = std::max(1, std::min(threads > 0 ? threads : omp_get_max_threads(), nz_));
  const int nslab = split_slabs(nth, g.rr);
  const float span =
      std::max({std::fabs(ox_), std::fabs(oy_), std::fabs(oz_), std::fabs(ox_ + fx_ * h_),
                std::fabs(oy_ + fy_ * h_), std::fabs(oz_ + fz_ * h_)}) *
      inv_h_;
  const bool fast = span < 65536.0f && 2.0f * g.rr + 3.0f < 4.0f * (kMaxVec - 1);
  const bool wide = fast && avx2 && sdk::cpu_has_avx2();
  const float* sp = sxyz_.data();
  const auto m = static_cast<std::uint32_t>(slots_);
  const int* slab = slab_.data();
  // Slab t, [z0, z1), is one thread's.
#pragma omp parallel for num_threads(nth) schedule(dynamic, 1)
  for (int t = 0; t < nslab; ++t) splat_slab(g, sp, m, slab[t], slab[t + 1], fast, wide);
  return true;
}

int brute_force_nearest(const float* xyz, std::size_t n, float r, float px, float py, float pz,
                        float& d2) {
  float best = r * r;
  int b = -1;
  for (std::size_t i = 0; i < n; ++i) {
    const float* q = xyz + 3 * i;
    if (!finite3(q)) continue;
    const float dx = q[0] - px, dy = q[1] - py, dz = q[2] - pz;
    const float d = dx * dx + dy * dy + dz * dz;
    if (d < best || (d == best && b < 0)) {  // ascending index: first of equals wins
      best = d;
      b = static_cast<int>(i);
    }
  }
  d2 = best;
  return b;
}

}  // namespace tpsc::lik
