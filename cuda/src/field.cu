// Structure `field` on the GPU (docs/cuda.md "Structure field"): the CPU lik::FieldGrid
// (plugins/likelihood/src/neighbours.cpp) rebuilt on the device each frame from the one cloud
// upload, with the same lattice and the same candidate per cell. Compiled with -fmad=false, so
// every float expression of the CPU's splat rounds identically here.
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "internal.h"

namespace tpsc::cuda {

namespace {

constexpr unsigned long long kNoKey = ~0ull;
constexpr float kFar = 1e15f;  // the CPU's sentinel record position

struct SplatArgs {
  float ox, oy, oz, h, ih, R, R2;
  int nx, ny, nz;
};

// The CPU's floor / ceil (neighbours.cpp ifloor / iceil): truncation corrected by one.
__device__ __forceinline__ int ifloor_cpu(float x) {
  const int i = static_cast<int>(x);
  return i - (static_cast<float>(i) > x);
}
__device__ __forceinline__ int iceil_cpu(float x) {
  const int i = static_cast<int>(x);
  return i + (static_cast<float>(i) < x);
}

// One warp per scene point; the lanes walk the cells of a box around the point's ball (one
// cell wider than the CPU's per-row ranges can be) and apply, per cell, exactly the CPU's rule:
// its z range, rz >= 0, its y range of that z row, ryz >= 0, its x range of that row (one cell of
// slack), d2 <= R2 with d2 computed by the CPU's expression. A cell keeps the smallest
// (d2 bits, index) key: min d2, ties to the smaller index = the CPU's smaller slot (slots number
// the finite points in index order). A plain L2 read first skips keys that cannot win (keys only
// decrease), so most atomics are never issued.
__global__ void __launch_bounds__(256)
    k_field_splat(const float* __restrict__ xyz, int n, SplatArgs a,
                  unsigned long long* __restrict__ keys) {
  const int lane = threadIdx.x & 31;
  const int nw = static_cast<int>((gridDim.x * blockDim.x) >> 5);
  for (int i = static_cast<int>((blockIdx.x * blockDim.x + threadIdx.x) >> 5); i < n; i += nw) {
    const float px = xyz[3 * i], py = xyz[3 * i + 1], pz = xyz[3 * i + 2];
    if (!isfinite(px) || !isfinite(py) || !isfinite(pz)) continue;  // warp-uniform
    const float w = (pz - a.oz) * a.ih - 0.5f, rr = a.R * a.ih;
    const int za = max(0, iceil_cpu(w - rr)), zb = min(a.nz - 1, ifloor_cpu(w + rr));
    const float v = (py - a.oy) * a.ih - 0.5f, u = (px - a.ox) * a.ih - 0.5f;
    const int ya0 = max(0, iceil_cpu(v - rr) - 1), yb0 = min(a.ny - 1, ifloor_cpu(v + rr) + 1);
    const int xa0 = max(0, iceil_cpu(u - rr) - 2), xb0 = min(a.nx - 1, ifloor_cpu(u + rr) + 2);
    if (za > zb || ya0 > yb0 || xa0 > xb0) continue;
    const int NX = xb0 - xa0 + 1, NY = yb0 - ya0 + 1;
    const int total = NX * NY * (zb - za + 1);
    const float x0 = a.ox + 0.5f * a.h - px;
    for (int t = lane; t < total; t += 32) {
      const int r = t / NX;
      const int ix = xa0 + (t - r * NX);
      const int q = r / NY;
      const int iy = ya0 + (r - q * NY);
      const int iz = za + q;
      const float dz = a.oz + (static_cast<float>(iz) + 0.5f) * a.h - pz;
      const float rz = a.R2 - dz * dz;
      if (rz < 0.0f) continue;
      const float ry = sqrtf(rz) * a.ih;
      const int ya = max(0, iceil_cpu(v - ry)), yb = min(a.ny - 1, ifloor_cpu(v + ry));
      if (iy < ya || iy > yb) continue;
      const float dy = a.oy + (static_cast<float>(iy) + 0.5f) * a.h - py;
      const float dyz = dz * dz + dy * dy;
      const float ryz = a.R2 - dyz;
      if (ryz < 0.0f) continue;
      const float rx = sqrtf(ryz) * a.ih;
      const int xa = max(0, iceil_cpu(u - rx) - 1), xb = min(a.nx - 1, ifloor_cpu(u + rx) + 1);
      if (ix < xa || ix > xb) continue;
      const float dx = x0 + static_cast<float>(ix) * a.h;
      const float d2 = dyz + dx * dx;
      if (!(d2 <= a.R2)) continue;
      const unsigned long long key =
          (static_cast<unsigned long long>(__float_as_uint(d2)) << 32) | static_cast<unsigned>(i);
      const std::size_t c =
          (static_cast<std::size_t>(iz) * a.ny + static_cast<std::size_t>(iy)) * a.nx + ix;
      if (__ldcg(&keys[c]) <= key) continue;
      atomicMin(&keys[c], key);
    }
  }
}

// Per cell (and the sentinel at ncells): the candidate's 32-byte record, or the far sentinel.
__global__ void k_field_records(const unsigned long long* __restrict__ keys, int ncells,
                                const float* __restrict__ xyz, const float* __restrict__ normal,
                                const unsigned char* __restrict__ rgb, int hue_bins, int sat_bins,
                                int white_bin, float4* __restrict__ rec) {
  const int c = blockIdx.x * blockDim.x + threadIdx.x;
  if (c > ncells) return;
  const unsigned long long k = c < ncells ? keys[c] : kNoKey;
  float4 A = make_float4(kFar, kFar, kFar, __int_as_float(0));
  float4 B = make_float4(0.f, 0.f, 0.f, 0.f);
  if (k != kNoKey) {
    const unsigned i = static_cast<unsigned>(k);
    const int bin =
        rgb ? sdk::color::hs_bin(rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2], hue_bins, sat_bins)
            : white_bin;
    A = make_float4(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2], __int_as_float(bin));
    if (normal) {
      const float na = normal[3 * i], nb = normal[3 * i + 1], nc = normal[3 * i + 2];
      if (isfinite(na) && isfinite(nb) && isfinite(nc)) B = make_float4(na, nb, nc, 0.f);
    }
  }
  rec[2 * static_cast<std::size_t>(c)] = A;
  rec[2 * static_cast<std::size_t>(c) + 1] = B;
}

inline int blocks_for(std::size_t n, int threads) {
  return static_cast<int>((n + threads - 1) / threads);
}

}  // namespace

bool SceneGrid::field_active() const { return impl_->field; }

bool SceneGrid::build_field(const sdk::PointCloud& cloud, float radius, float h_in,
                            std::size_t max_bytes, int hue_bins, int sat_bins, void* stream) {
  require_device();
  if (!(radius > 0.0f)) throw std::invalid_argument("SceneGrid: radius must be > 0");
  Impl& m = *impl_;
  cudaStream_t s = as_stream(stream);
  const std::size_t n = cloud.size();
  if (n > 0x7FFFFFFFu) throw std::invalid_argument("SceneGrid: cloud too large");
  // The lattice exactly as lik::FieldGrid::build: bounding box of the finite points (float
  // min/max: exact), padded by r + h; nx = int((hi - lo + 2 pad) / h) + 1 per axis.
  const float h = h_in > 0.0f ? h_in : 0.5f * radius;
  float lo[3] = {FLT_MAX, FLT_MAX, FLT_MAX}, hi[3] = {-FLT_MAX, -FLT_MAX, -FLT_MAX};
  std::size_t finite = 0;
  const float* xyz = cloud.xyz.data();
  for (std::size_t i = 0; i < n; ++i) {
    const float x = xyz[3 * i], y = xyz[3 * i + 1], z = xyz[3 * i + 2];
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) continue;
    ++finite;
    lo[0] = std::min(lo[0], x);
    lo[1] = std::min(lo[1], y);
    lo[2] = std::min(lo[2], z);
    hi[0] = std::max(hi[0], x);
    hi[1] = std::max(hi[1], y);
    hi[2] = std::max(hi[2], z);
  }
  FieldView f;
  SplatArgs sa{};
  if (finite > 0) {
    const float pad = radius + h;
    f.ox = lo[0] - pad;
    f.oy = lo[1] - pad;
    f.oz = lo[2] - pad;
    f.ih = 1.0f / h;
    f.nx = static_cast<int>((hi[0] - lo[0] + 2 * pad) * f.ih) + 1;
    f.ny = static_cast<int>((hi[1] - lo[1] + 2 * pad) * f.ih) + 1;
    f.nz = static_cast<int>((hi[2] - lo[2] + 2 * pad) * f.ih) + 1;
    const double cells = static_cast<double>(f.nx) * f.ny * f.nz;
    if (cells * 8.0 > static_cast<double>(max_bytes)) {
      build(cloud, radius, hue_bins, sat_bins, stream);  // the CPU's `dense` fallback: exact
      return false;
    }
    f.ncells = static_cast<int>(cells);
    f.ulim = (static_cast<float>(f.nx) - 0.5f) + 0.5f;
    f.vlim = (static_cast<float>(f.ny) - 0.5f) + 0.5f;
    f.wlim = (static_cast<float>(f.nz) - 0.5f) + 0.5f;
    sa = SplatArgs{f.ox, f.oy, f.oz, h, f.ih, radius + h * 0.8660254f, 0.0f, f.nx, f.ny, f.nz};
    sa.R2 = sa.R * sa.R;
  }
  // The previous frame's kernels may still read these buffers.
  TPSC_CUDA_CHECK(cudaStreamSynchronize(s));
  m.n_in = n;
  m.n = static_cast<int>(finite);
  m.field = true;
  m.cell = radius;
  m.normals = cloud.has_normals();
  m.colors = cloud.has_colors();
  m.viewpoints.clear();
  for (const auto& v : cloud.viewpoints)
    m.viewpoints.insert(m.viewpoints.end(), v.begin(), v.end());
  const std::size_t nc = static_cast<std::size_t>(f.ncells);
  m.frec.reserve((nc + 1) * 2 * sizeof(float4));
  f.rec = m.frec.as<float4>();
  m.fview = f;
  const int white = sdk::color::hs_bin(255, 255, 255, hue_bins, sat_bins);
  if (finite == 0) {  // no cell: every query reads the sentinel (e = 1), as the CPU's empty field
    k_field_records<<<1, 32, 0, s>>>(nullptr, 0, nullptr, nullptr, nullptr, hue_bins, sat_bins,
                                     white, m.frec.as<float4>());
    TPSC_CUDA_CHECK(cudaGetLastError());
    return true;
  }
  const RawCloud raw = upload_cloud(m, cloud, s);
  m.fkeys.reserve(nc * sizeof(unsigned long long));
  auto* keys = m.fkeys.as<unsigned long long>();
  TPSC_CUDA_CHECK(cudaMemsetAsync(keys, 0xFF, nc * sizeof(unsigned long long), s));
  const int warps_per_block = 8;
  const std::size_t want = (n + warps_per_block - 1) / warps_per_block;
  const std::size_t cap = static_cast<std::size_t>(sm_count()) * 16;
  k_field_splat<<<static_cast<int>(want < cap ? want : cap), 32 * warps_per_block, 0, s>>>(
      raw.xyz, static_cast<int>(n), sa, keys);
  TPSC_CUDA_CHECK(cudaGetLastError());
  k_field_records<<<blocks_for(nc + 1, 256), 256, 0, s>>>(
      keys, f.ncells, raw.xyz, raw.normal, raw.rgb, hue_bins, sat_bins, white, m.frec.as<float4>());
  TPSC_CUDA_CHECK(cudaGetLastError());
  return true;
}

void SceneGrid::field_cells(std::vector<std::uint32_t>& index, int dims[3], void* stream) const {
  require_device();
  const Impl& m = *impl_;
  index.clear();
  dims[0] = dims[1] = dims[2] = 0;
  if (!m.field) return;
  dims[0] = m.fview.nx;
  dims[1] = m.fview.ny;
  dims[2] = m.fview.nz;
  const std::size_t nc = static_cast<std::size_t>(m.fview.ncells);
  if (nc == 0) return;
  std::vector<unsigned long long> k(nc);
  cudaStream_t s = as_stream(stream);
  TPSC_CUDA_CHECK(cudaStreamSynchronize(s));
  TPSC_CUDA_CHECK(cudaMemcpy(k.data(), m.fkeys.data(), nc * sizeof(unsigned long long),
                             cudaMemcpyDeviceToHost));
  index.resize(nc);
  for (std::size_t c = 0; c < nc; ++c)
    index[c] = k[c] == kNoKey ? 0xFFFFFFFFu : static_cast<std::uint32_t>(k[c]);
}

}  // namespace tpsc::cuda
