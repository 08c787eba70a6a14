// Scene grid (built on the GPU every frame) and model upload.
#include <cmath>
#include <cstring>
#include <cub/device/device_radix_sort.cuh>
#include <cub/device/device_scan.cuh>
#include <stdexcept>

#include "grid_query.cuh"
#include "internal.h"

namespace tpsc::cuda {

namespace {

__global__ void k_keys(const float* __restrict__ xyz, int n, float inv_cell, unsigned mask,
                       unsigned sentinel, unsigned* __restrict__ keys, unsigned* __restrict__ vals,
                       unsigned* __restrict__ count) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  const float x = xyz[3 * i], y = xyz[3 * i + 1], z = xyz[3 * i + 2];
  vals[i] = static_cast<unsigned>(i);
  if (!isfinite(x) || !isfinite(y) || !isfinite(z)) {
    keys[i] = sentinel;  // sorted behind every cell, never scanned
    return;
  }
  const unsigned ix = static_cast<unsigned>(__float2int_rd(x * inv_cell));
  const unsigned iy = static_cast<unsigned>(__float2int_rd(y * inv_cell));
  const unsigned iz = static_cast<unsigned>(__float2int_rd(z * inv_cell));
  const unsigned k = (ix + iy * kHashY + iz * kHashZ) & mask;
  keys[i] = k;
  atomicAdd(&count[k], 1u);
}

__global__ void k_gather(const float* __restrict__ xyz, const float* __restrict__ normal,
                         const unsigned char* __restrict__ rgb, int n,
                         const unsigned* __restrict__ perm, int hue_bins, int sat_bins,
                         int white_bin, float4* __restrict__ pos, float4* __restrict__ nrm) {
  const int j = blockIdx.x * blockDim.x + threadIdx.x;
  if (j >= n) return;
  const unsigned i = perm[j];
  const int bin =
      rgb ? sdk::color::hs_bin(rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2], hue_bins, sat_bins)
          : white_bin;
  pos[j] = make_float4(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2], __int_as_float(bin));
  float4 m = make_float4(0.f, 0.f, 0.f, 0.f);
  if (normal) {
    const float a = normal[3 * i], b = normal[3 * i + 1], c = normal[3 * i + 2];
    if (isfinite(a) && isfinite(b) && isfinite(c)) m = make_float4(a, b, c, 0.f);
  }
  nrm[j] = m;
}

__global__ void k_nearest(GridView g, const float* __restrict__ q, int nq, float r2, float rr,
                          int* __restrict__ index, float* __restrict__ dist) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= nq) return;
  float d2;
  const int k = grid_nearest(g, q[3 * i], q[3 * i + 1], q[3 * i + 2], r2, rr, &d2);
  index[i] = k < 0 ? -1 : static_cast<int>(g.orig[k]);
  dist[i] = k < 0 ? -1.0f : sqrtf(d2);
}

inline int blocks_for(std::size_t n, int threads) {
  return static_cast<int>((n + threads - 1) / threads);
}

}  // namespace

RawCloud upload_cloud(SceneGrid::Impl& m, const sdk::PointCloud& cloud, cudaStream_t s) {
  // One upload: xyz | normal | rgb packed into pinned memory.
  const std::size_t n = cloud.size();
  const std::size_t bx = 3 * n * sizeof(float), bn = m.normals ? bx : 0, bc = m.colors ? 3 * n : 0;
  m.host_stage.reserve(bx + bn + bc);
  m.raw.reserve(bx + bn + bc);
  char* h = m.host_stage.as<char>();
  char* d = m.raw.as<char>();
  // Packed and sent in 1 MB pieces: the DMA of one piece overlaps the host copy of the next
  // (still one upload of the frame, one pinned buffer).
  constexpr std::size_t kPiece = std::size_t{1} << 20;
  auto send = [&](std::size_t off, const void* src, std::size_t bytes) {
    for (std::size_t o = 0; o < bytes; o += kPiece) {
      const std::size_t len = bytes - o < kPiece ? bytes - o : kPiece;
      std::memcpy(h + off + o, static_cast<const char*>(src) + o, len);
      TPSC_CUDA_CHECK(cudaMemcpyAsync(d + off + o, h + off + o, len, cudaMemcpyHostToDevice, s));
    }
  };
  send(0, cloud.xyz.data(), bx);
  if (bn) send(bx, cloud.normal.data(), bn);
  if (bc) send(bx + bn, cloud.rgb.data(), bc);
  RawCloud r;
  r.xyz = m.raw.as<float>();
  r.normal = bn ? reinterpret_cast<const float*>(m.raw.as<char>() + bx) : nullptr;
  r.rgb = bc ? reinterpret_cast<const unsigned char*>(m.raw.as<char>() + bx + bn) : nullptr;
  return r;
}

GridView SceneGrid::Impl::view() const {
  GridView v;
  v.pos = pos.as<float4>();
  v.nrm = nrm.as<float4>();
  v.orig = vals_sorted.as<unsigned>();
  v.begin = begin.as<unsigned>();
  v.mask = (1u << table_bits) - 1u;
  v.cell = cell;
  v.inv_cell = 1.0f / cell;
  v.n = static_cast<int>(n_in);
  return v;
}

SceneGrid::SceneGrid() : impl_(std::make_unique<Impl>()) {}
SceneGrid::~SceneGrid() = default;
std::size_t SceneGrid::size() const { return impl_->n_in; }
bool SceneGrid::has_normals() const { return impl_->normals; }
bool SceneGrid::has_colors() const { return impl_->colors; }
std::size_t SceneGrid::device_bytes() const {
  const Impl& m = *impl_;
  return m.raw.capacity() + m.keys.capacity() + m.keys_sorted.capacity() + m.vals.capacity() +
         m.vals_sorted.capacity() + m.begin.capacity() + m.count.capacity() + m.pos.capacity() +
         m.nrm.capacity() + m.temp.capacity() + m.fkeys.capacity() + m.frec.capacity();
}

void SceneGrid::build(const sdk::PointCloud& cloud, float cell, int hue_bins, int sat_bins,
                      void* stream) {
  require_device();
  if (!(cell > 0.0f)) throw std::invalid_argument("SceneGrid: cell size must be > 0");
  Impl& m = *impl_;
  cudaStream_t s = as_stream(stream);
  // The previous frame's kernels may still read these buffers (and the staging buffer may still
  // be in flight): wait before anything is reallocated or overwritten.
  TPSC_CUDA_CHECK(cudaStreamSynchronize(s));
  const std::size_t n = cloud.size();
  if (n > 0x7FFFFFFFu) throw std::invalid_argument("SceneGrid: cloud too large");
  m.n_in = n;
  m.field = false;
  m.cell = cell;
  m.normals = cloud.has_normals();
  m.colors = cloud.has_colors();
  m.viewpoints.clear();
  for (const auto& v : cloud.viewpoints)
    m.viewpoints.insert(m.viewpoints.end(), v.begin(), v.end());
  unsigned bits = 12;
  while (bits < 30 && (std::size_t{1} << bits) < 2 * n) ++bits;
  m.table_bits = bits;
  const std::size_t table = std::size_t{1} << bits;
  m.begin.reserve((table + 1) * sizeof(unsigned));
  if (n == 0) {
    TPSC_CUDA_CHECK(cudaMemsetAsync(m.begin.data(), 0, (table + 1) * sizeof(unsigned), s));
    return;
  }
  const RawCloud raw = upload_cloud(m, cloud, s);
  const float* d_xyz = raw.xyz;
  const float* d_nrm = raw.normal;
  const unsigned char* d_rgb = raw.rgb;

  m.keys.reserve(n * sizeof(unsigned));
  m.keys_sorted.reserve(n * sizeof(unsigned));
  m.vals.reserve(n * sizeof(unsigned));
  m.vals_sorted.reserve(n * sizeof(unsigned));
  m.pos.reserve(n * sizeof(float4));
  m.nrm.reserve(n * sizeof(float4));
  m.count.reserve((table + 1) * sizeof(unsigned));
  unsigned* count = m.count.as<unsigned>();
  unsigned* begin = m.begin.as<unsigned>();
  TPSC_CUDA_CHECK(cudaMemsetAsync(count, 0, (table + 1) * sizeof(unsigned), s));
  const int threads = 256;
  const int ni = static_cast<int>(n);
  k_keys<<<blocks_for(n, threads), threads, 0, s>>>(
      d_xyz, ni, 1.0f / cell, static_cast<unsigned>(table - 1), static_cast<unsigned>(table),
      m.keys.as<unsigned>(), m.vals.as<unsigned>(), count);
  TPSC_CUDA_CHECK(cudaGetLastError());
  // Stable radix sort of (cell key, index) over bits + 1 bits (the sentinel is `table`).
  std::size_t sort_bytes = 0, scan_bytes = 0;
  TPSC_CUDA_CHECK(cub::DeviceRadixSort::SortPairs(
      nullptr, sort_bytes, m.keys.as<unsigned>(), m.keys_sorted.as<unsigned>(),
      m.vals.as<unsigned>(), m.vals_sorted.as<unsigned>(), ni, 0, static_cast<int>(bits) + 1, s));
  TPSC_CUDA_CHECK(cub::DeviceScan::ExclusiveSum(nullptr, scan_bytes, count, begin,
                                                static_cast<int>(table + 1), s));
  m.temp.reserve(sort_bytes > scan_bytes ? sort_bytes : scan_bytes);
  TPSC_CUDA_CHECK(cub::DeviceRadixSort::SortPairs(
      m.temp.data(), sort_bytes, m.keys.as<unsigned>(), m.keys_sorted.as<unsigned>(),
      m.vals.as<unsigned>(), m.vals_sorted.as<unsigned>(), ni, 0, static_cast<int>(bits) + 1, s));
  TPSC_CUDA_CHECK(cub::DeviceScan::ExclusiveSum(m.temp.data(), scan_bytes, count, begin,
                                                static_cast<int>(table + 1), s));
  const int white = sdk::color::hs_bin(255, 255, 255, hue_bins, sat_bins);
  k_gather<<<blocks_for(n, threads), threads, 0, s>>>(
      d_xyz, d_nrm, d_rgb, ni, m.vals_sorted.as<unsigned>(), hue_bins, sat_bins, white,
      m.pos.as<float4>(), m.nrm.as<float4>());
  TPSC_CUDA_CHECK(cudaGetLastError());
}

void SceneGrid::nearest(const std::vector<float>& queries, float radius, std::vector<int>& index,
                        std::vector<float>& distance, void* stream) const {
  require_device();
  const std::size_t nq = queries.size() / 3;
  index.assign(nq, -1);
  distance.assign(nq, -1.0f);
  if (nq == 0 || impl_->n_in == 0) return;
  cudaStream_t s = as_stream(stream);
  DeviceBuffer dq, di, dd;
  dq.reserve(nq * 3 * sizeof(float));
  di.reserve(nq * sizeof(int));
  dd.reserve(nq * sizeof(float));
  TPSC_CUDA_CHECK(cudaMemcpyAsync(dq.data(), queries.data(), nq * 3 * sizeof(float),
                                  cudaMemcpyHostToDevice, s));
  const float rr = radius * 1.001f + 1e-7f;
  k_nearest<<<blocks_for(nq, 128), 128, 0, s>>>(impl_->view(), dq.as<float>(), static_cast<int>(nq),
                                                radius * radius, rr, di.as<int>(), dd.as<float>());
  TPSC_CUDA_CHECK(cudaGetLastError());
  TPSC_CUDA_CHECK(
      cudaMemcpyAsync(index.data(), di.data(), nq * sizeof(int), cudaMemcpyDeviceToHost, s));
  TPSC_CUDA_CHECK(
      cudaMemcpyAsync(distance.data(), dd.data(), nq * sizeof(float), cudaMemcpyDeviceToHost, s));
  TPSC_CUDA_CHECK(cudaStreamSynchronize(s));
}

DeviceModel::DeviceModel() : impl_(std::make_unique<Impl>()) {}
DeviceModel::~DeviceModel() = default;
std::size_t DeviceModel::size() const { return impl_->n; }

void DeviceModel::upload(const sdk::PointCloud& c, int hue_bins, int sat_bins, void* stream) {
  require_device();
  Impl& m = *impl_;
  TPSC_CUDA_CHECK(cudaStreamSynchronize(as_stream(stream)));  // buffers may still be in use
  const std::size_t n = c.size();
  m.normals = c.has_normals();
  const bool colors = c.has_colors();
  // The CPU model's rule: drop points with a non-finite position or normal.
  std::vector<float4> pos, nrm;
  pos.reserve(n);
  nrm.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = &c.xyz[3 * i];
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) continue;
    float4 nn = make_float4(0.f, 0.f, 0.f, 0.f);
    if (m.normals) {
      const float* q = &c.normal[3 * i];
      if (!std::isfinite(q[0]) || !std::isfinite(q[1]) || !std::isfinite(q[2])) continue;
      nn = make_float4(q[0], q[1], q[2], 0.f);
    }
    const int bin = colors ? sdk::color::hs_bin(c.rgb[3 * i], c.rgb[3 * i + 1], c.rgb[3 * i + 2],
                                                hue_bins, sat_bins)
                           : sdk::color::hs_bin(255, 255, 255, hue_bins, sat_bins);
    float w;
    std::memcpy(&w, &bin, sizeof w);
    pos.push_back(make_float4(p[0], p[1], p[2], w));
    nrm.push_back(nn);
  }
  m.n = pos.size();
  m.pos.reserve(m.n * sizeof(float4) + 16);
  m.nrm.reserve(m.n * sizeof(float4) + 16);
  cudaStream_t s = as_stream(stream);
  TPSC_CUDA_CHECK(
      cudaMemcpyAsync(m.pos.data(), pos.data(), m.n * sizeof(float4), cudaMemcpyHostToDevice, s));
  TPSC_CUDA_CHECK(
      cudaMemcpyAsync(m.nrm.data(), nrm.data(), m.n * sizeof(float4), cudaMemcpyHostToDevice, s));
  TPSC_CUDA_CHECK(cudaStreamSynchronize(s));  // the host vectors go out of scope
}

}  // namespace tpsc::cuda
