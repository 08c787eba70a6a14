#include "tpsc/preprocess/preprocess.h"

#include <emmintrin.h>
#include <immintrin.h>
#include <omp.h>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "tpsc/sdk/cpu.h"

namespace tpsc::pre {
namespace {

inline bool finite3(const float* p) {
  return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
}

void copy_meta(const sdk::PointCloud& in, sdk::PointCloud& out) {
  out.frame_id = in.frame_id;
  out.stamp = in.stamp;
  out.viewpoints = in.viewpoints;
}

// Gathers the selected points (indices, increasing) of `in` into `out`, all channels. `out` may
// be `in` (compacted in place: idx[k] >= k) or a buffer reused from an earlier call: its
// vectors keep their capacity and are resized to the result.
void gather(const sdk::PointCloud& in, const std::uint32_t* idx, std::size_t m,
            sdk::PointCloud& out) {
  const bool normals = in.has_normals(), colors = in.has_colors();
  const bool sensors = in.sensor.size() == in.size() && !in.sensor.empty();
  copy_meta(in, out);
  const bool same = &in == &out;
  // Into another cloud: sized first; in place: shrunk once the points are moved down.
  auto size_out = [&] {
    out.xyz.resize(3 * m);
    out.normal.resize(normals ? 3 * m : 0);
    out.rgb.resize(colors ? 3 * m : 0);
    out.sensor.resize(sensors ? m : 0);
  };
  if (!same) size_out();
  // One channel at a time; in place the same loops run forward (idx[k] >= k) over the same
  // arrays, so only distinct arrays may be declared non-aliasing.
  const std::uint32_t* ix = idx;
  auto copy3 = [m, ix](const auto* src, auto* dst) {
    for (std::size_t k = 0; k < m; ++k) {
      const std::size_t i = ix[k];
      dst[3 * k] = src[3 * i];
      dst[3 * k + 1] = src[3 * i + 1];
      dst[3 * k + 2] = src[3 * i + 2];
    }
  };
  auto copy3r = [m, ix](const auto* __restrict src, auto* __restrict dst) {
    for (std::size_t k = 0; k < m; ++k) {
      const std::size_t i = ix[k];
      dst[3 * k] = src[3 * i];
      dst[3 * k + 1] = src[3 * i + 1];
      dst[3 * k + 2] = src[3 * i + 2];
    }
  };
  auto channel3 = [&](const auto* src, auto* dst) {
    if (same)
      copy3(src, dst);
    else
      copy3r(src, dst);
  };
  channel3(in.xyz.data(), out.xyz.data());
  if (normals) channel3(in.normal.data(), out.normal.data());
  if (colors) channel3(in.rgb.data(), out.rgb.data());
  if (sensors) {
    const std::uint8_t* src = in.sensor.data();
    std::uint8_t* dst = out.sensor.data();
    for (std::size_t k = 0; k < m; ++k) dst[k] = src[ix[k]];
  }
  if (same) size_out();
}

// Open-addressing map from a 64-bit cell key to a dense id (insertion order).
class CellMap {
 public:
  explicit CellMap(std::size_t expected) {
    std::size_t cap = 64;
    while (cap < 2 * expected) cap <<= 1;
    keys_.assign(cap, kEmpty);
    ids_.resize(cap);
    mask_ = cap - 1;
  }
  // id of the key; inserts with id `next` when new (then returns next and sets inserted).
  std::uint32_t find_or_insert(std::uint64_t key, std::uint32_t next, bool& inserted) {
    std::size_t i = static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> 20) & mask_;
    for (;;) {
      if (keys_[i] == key) {
        inserted = false;
        return ids_[i];
      }
      if (keys_[i] == kEmpty) {
        keys_[i] = key;
        ids_[i] = next;
        inserted = true;
        return next;
      }
      i = (i + 1) & mask_;
    }
  }

 private:
  static constexpr std::uint64_t kEmpty = ~std::uint64_t{0};
  std::vector<std::uint64_t> keys_;
  std::vector<std::uint32_t> ids_;
  std::size_t mask_ = 0;
};

}  // namespace

void viewpoint_of(const sdk::PointCloud& c, std::size_t i, float out[3]) {
  out[0] = out[1] = out[2] = 0.0f;
  if (c.viewpoints.empty()) return;
  std::size_t s = 0;
  if (c.sensor.size() == c.size() && i < c.sensor.size() && c.sensor[i] < c.viewpoints.size())
    s = c.sensor[i];
  out[0] = c.viewpoints[s][0];
  out[1] = c.viewpoints[s][1];
  out[2] = c.viewpoints[s][2];
}

void fuse(const sdk::RgbdFrame& frame, sdk::PointCloud& out) {
  // `out` may be a buffer reused from an earlier frame: its vectors keep their capacity (no
  // allocation, no page faults) and every element below is overwritten.
  out.frame_id = "world";
  out.stamp = frame.stamp;
  out.viewpoints.clear();
  const std::size_t nv = std::min(frame.cameras.size(), frame.views.size());
  bool any_normals = false;
  // Chunks of consecutive points of one view: count the finite points per chunk (parallel),
  // prefix sum, then transform and write each chunk at its offset (parallel). The output order
  // is the input order (views, then points), whatever the thread count. Dynamic chunks: on an
  // oversubscribed machine a descheduled thread then holds up at most one chunk.
  constexpr std::size_t kChunk = 8192;
  struct Chunk {
    std::size_t view, begin, end, offset;
  };
  std::vector<Chunk> chunks;
  struct View {
    Eigen::Matrix3f R;
    Eigen::Vector3f t;
  };
  std::vector<View> xf(nv);
  for (std::size_t v = 0; v < nv; ++v) {
    any_normals = any_normals || frame.views[v].has_normals();
    const sdk::Pose& P = frame.cameras[v].world_from_camera;
    const Eigen::Quaterniond q(P.q[3], P.q[0], P.q[1], P.q[2]);
    xf[v].R = q.normalized().toRotationMatrix().cast<float>();
    xf[v].t = Eigen::Vector3f(static_cast<float>(P.t[0]), static_cast<float>(P.t[1]),
                              static_cast<float>(P.t[2]));
    out.viewpoints.push_back({xf[v].t.x(), xf[v].t.y(), xf[v].t.z()});
    const std::size_t n = frame.views[v].size();
    for (std::size_t b = 0; b < n; b += kChunk)
      chunks.push_back({v, b, std::min(n, b + kChunk), 0});
  }
  const long long nc = static_cast<long long>(chunks.size());
  // A few chunks (a cropped view: ~20 k points) are done faster by this thread alone than by
  // waking a team twice (measured: 0.063 vs 0.074-0.098 ms on 18 k points, 2 shared cores).
  const bool team = nc > 4;
#pragma omp parallel for schedule(dynamic, 1) if (team)
  for (long long c = 0; c < nc; ++c) {
    Chunk& ch = chunks[static_cast<std::size_t>(c)];
    const float* src = frame.views[ch.view].xyz.data();
    std::size_t k = 0;
    for (std::size_t i = ch.begin; i < ch.end; ++i) k += finite3(src + 3 * i);
    ch.offset = k;
  }
  std::size_t m = 0;
  for (auto& ch : chunks) {
    const std::size_t k = ch.offset;
    ch.offset = m;
    m += k;
  }
  out.xyz.resize(3 * m);
  out.rgb.resize(3 * m);
  out.sensor.resize(m);
  if (any_normals)
    out.normal.resize(3 * m);
  else
    out.normal.clear();
  float* dst = out.xyz.data();
  std::uint8_t* drgb = out.rgb.data();
  std::uint8_t* dsen = out.sensor.data();
  float* dnrm = any_normals ? out.normal.data() : nullptr;
#pragma omp parallel for schedule(dynamic, 1) if (team)
  for (long long c = 0; c < nc; ++c) {
    const Chunk& ch = chunks[static_cast<std::size_t>(c)];
    const sdk::PointCloud& in = frame.views[ch.view];
    const bool normals = in.has_normals(), colors = in.has_colors();
    const Eigen::Matrix3f& R = xf[ch.view].R;
    const Eigen::Vector3f& t = xf[ch.view].t;
    const float* src = in.xyz.data();
    std::size_t o = ch.offset;
    const std::size_t len = ch.end - ch.begin;
    const bool dense = (c + 1 < nc ? chunks[static_cast<std::size_t>(c) + 1].offset : m) - o == len;
    if (dense && !dnrm) {
      // Every point of the chunk is finite (a cropped or an invalid-free view, as a sequence's
      // ROI read gives): one channel at a time, the colours and sensors as block copies. The
      // same transform expression as below (the same float operations).
      const float* __restrict s3 = src + 3 * ch.begin;
      float* __restrict d3 = dst + 3 * o;
      for (std::size_t j = 0; j < len; ++j) {
        const Eigen::Vector3f w = R * Eigen::Vector3f(s3[3 * j], s3[3 * j + 1], s3[3 * j + 2]) + t;
        d3[3 * j] = w.x();
        d3[3 * j + 1] = w.y();
        d3[3 * j + 2] = w.z();
      }
      if (colors)
        std::memcpy(drgb + 3 * o, in.rgb.data() + 3 * ch.begin, 3 * len);
      else
        std::memset(drgb + 3 * o, 255, 3 * len);
      std::memset(dsen + o, static_cast<int>(ch.view), len);
      continue;
    }
    for (std::size_t i = ch.begin; i < ch.end; ++i) {
      const float* p = src + 3 * i;
      if (!finite3(p)) continue;
      const Eigen::Vector3f w = R * Eigen::Vector3f(p[0], p[1], p[2]) + t;
      dst[3 * o] = w.x();
      dst[3 * o + 1] = w.y();
      dst[3 * o + 2] = w.z();
      if (colors) {
        drgb[3 * o] = in.rgb[3 * i];
        drgb[3 * o + 1] = in.rgb[3 * i + 1];
        drgb[3 * o + 2] = in.rgb[3 * i + 2];
      } else {
        drgb[3 * o] = drgb[3 * o + 1] = drgb[3 * o + 2] = 255;
      }
      if (dnrm) {
        Eigen::Vector3f nn = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
        if (normals)
          nn = R * Eigen::Vector3f(in.normal[3 * i], in.normal[3 * i + 1], in.normal[3 * i + 2]);
        dnrm[3 * o] = nn.x();
        dnrm[3 * o + 1] = nn.y();
        dnrm[3 * o + 2] = nn.z();
      }
      dsen[o] = static_cast<std::uint8_t>(ch.view);
      ++o;
    }
  }
}

void crop_sphere(const sdk::PointCloud& in, const float* center, float radius,
                 sdk::PointCloud& out) {
  std::vector<std::uint32_t> keep;
  crop_sphere(in, center, radius, out, keep);
}

void crop_sphere(const sdk::PointCloud& in, const float* center, float radius, sdk::PointCloud& out,
                 std::vector<std::uint32_t>& keep) {
  const std::size_t m = crop_indices(in, center, radius, keep);
  if (&in == &out && m == in.size()) return;
  gather(in, keep.data(), m, out);
}

std::size_t crop_indices(const sdk::PointCloud& in, const float* center, float radius,
                         std::vector<std::uint32_t>& keep) {
  const std::size_t n = in.size();
  // Scratch of at least n entries (kept between calls, never shrunk: no zero filling per
  // call), written without a branch per point: the index always, the count only if kept.
  if (keep.size() < n) keep.resize(n);
  std::uint32_t* __restrict kp = keep.data();
  std::size_t m = 0;
  const float r2 = radius * radius;
  const float* __restrict p = in.xyz.data();
  if (center) {
    const float cx = center[0], cy = center[1], cz = center[2];
    for (std::size_t i = 0; i < n; ++i) {
      const float dx = p[3 * i] - cx, dy = p[3 * i + 1] - cy, dz = p[3 * i + 2] - cz;
      kp[m] = static_cast<std::uint32_t>(i);
      m += dx * dx + dy * dy + dz * dz <= r2;  // NaN compares false: dropped
    }
  } else {
    for (std::size_t i = 0; i < n; ++i) {
      kp[m] = static_cast<std::uint32_t>(i);
      m += finite3(p + 3 * i);
    }
  }
  return m;
}

std::size_t crop_indices_any(const sdk::PointCloud& in, const std::vector<CropSphere>& spheres,
                             std::vector<std::uint32_t>& keep) {
  if (spheres.size() == 1) return crop_indices(in, spheres[0].centre, spheres[0].radius, keep);
  const std::size_t n = in.size();
  if (keep.size() < n) keep.resize(n);
  std::uint32_t* __restrict kp = keep.data();
  std::size_t m = 0;
  const float* __restrict p = in.xyz.data();
  // Most points of a scene lie outside every sphere: one test against the spheres' common box
  // first, then each sphere without a branch.
  float lo[3] = {HUGE_VALF, HUGE_VALF, HUGE_VALF}, hi[3] = {-HUGE_VALF, -HUGE_VALF, -HUGE_VALF};
  for (const CropSphere& s : spheres)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], s.centre[k] - s.radius);
      hi[k] = std::max(hi[k], s.centre[k] + s.radius);
    }
  for (std::size_t i = 0; i < n; ++i) {
    const float x = p[3 * i], y = p[3 * i + 1], z = p[3 * i + 2];
    kp[m] = static_cast<std::uint32_t>(i);
    // NaN compares false: dropped.
    if (!(x >= lo[0] && x <= hi[0] && y >= lo[1] && y <= hi[1] && z >= lo[2] && z <= hi[2]))
      continue;
    bool inside = false;
    for (const CropSphere& s : spheres) {
      const float dx = x - s.centre[0], dy = y - s.centre[1], dz = z - s.centre[2];
      inside |= dx * dx + dy * dy + dz * dz <= s.radius * s.radius;
    }
    m += inside;
  }
  return m;
}

void gather_points(const sdk::PointCloud& in, const std::uint32_t* keep, std::size_t m,
                   sdk::PointCloud& out) {
  gather(in, keep, m, out);
}

namespace {

using VoxelAcc = VoxelWorkspace::Acc;

// Adds finite point i (p = its xyz) to its voxel's sums: the same additions in the same order
// (the points' order) on the hashed and the dense path.
inline void voxel_add(VoxelAcc& a, const sdk::PointCloud& in, std::size_t i, const float* p,
                      bool normals, bool colors) {
  a.x += p[0];
  a.y += p[1];
  a.z += p[2];
  if (normals) {
    const float* q = &in.normal[3 * i];
    if (finite3(q)) {
      a.nx += q[0];
      a.ny += q[1];
      a.nz += q[2];
    }
  }
  if (colors) {
    a.r += in.rgb[3 * i];
    a.g += in.rgb[3 * i + 1];
    a.b += in.rgb[3 * i + 2];
  }
  ++a.count;
}

// The voxel of finite point p, counted from the box corner lo in cells of 1 / inv (the same
// arithmetic on the hashed and the dense path).
inline void voxel_of(const float* p, const float* lo, float inv, std::uint64_t& ix,
                     std::uint64_t& iy, std::uint64_t& iz) {
  ix = static_cast<std::uint64_t>((p[0] - lo[0]) * inv);
  iy = static_cast<std::uint64_t>((p[1] - lo[1]) * inv);
  iz = static_cast<std::uint64_t>((p[2] - lo[2]) * inv);
}

// The output cloud: one point per voxel, the means.
void voxel_output(const sdk::PointCloud& in, const std::vector<VoxelAcc>& acc,
                  const std::vector<std::uint8_t>& sen, bool normals, bool colors, bool sensors,
                  sdk::PointCloud& out) {
  const std::size_t m = acc.size();
  sdk::PointCloud o;
  copy_meta(in, o);
  o.xyz.resize(3 * m);
  if (normals) o.normal.resize(3 * m);
  if (colors) o.rgb.resize(3 * m);
  if (sensors) o.sensor.assign(sen.begin(), sen.begin() + static_cast<std::ptrdiff_t>(m));
  for (std::size_t k = 0; k < m; ++k) {
    const VoxelAcc& a = acc[k];
    const float w = 1.0f / static_cast<float>(a.count);
    o.xyz[3 * k] = a.x * w;
    o.xyz[3 * k + 1] = a.y * w;
    o.xyz[3 * k + 2] = a.z * w;
    if (normals) {
      const float l = std::sqrt(a.nx * a.nx + a.ny * a.ny + a.nz * a.nz);
      const float nan = std::numeric_limits<float>::quiet_NaN();
      o.normal[3 * k] = l > 0 ? a.nx / l : nan;
      o.normal[3 * k + 1] = l > 0 ? a.ny / l : nan;
      o.normal[3 * k + 2] = l > 0 ? a.nz / l : nan;
    }
    if (colors) {
      const std::uint32_t c = a.count, h = c / 2;
      o.rgb[3 * k] = static_cast<std::uint8_t>((a.r + h) / c);
      o.rgb[3 * k + 1] = static_cast<std::uint8_t>((a.g + h) / c);
      o.rgb[3 * k + 2] = static_cast<std::uint8_t>((a.b + h) / c);
    }
  }
  out = std::move(o);
}

// The hashed grid with the finite points' minimum `lo` already known.
void voxel_grid_hash(const sdk::PointCloud& in, float leaf, const float lo[3],
                     sdk::PointCloud& out) {
  const std::size_t n = in.size();
  const bool normals = in.has_normals(), colors = in.has_colors();
  const bool sensors = in.sensor.size() == n && n > 0;
  const float inv = 1.0f / leaf;
  std::vector<VoxelAcc> acc;
  std::vector<std::uint8_t> sen;
  acc.reserve(n / 4 + 16);
  CellMap map(std::min<std::size_t>(n, 1u << 22));
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = &in.xyz[3 * i];
    if (!finite3(p)) continue;
    std::uint64_t ix, iy, iz;
    voxel_of(p, lo, inv, ix, iy, iz);
    const std::uint64_t key = (ix & 0x1FFFFF) | ((iy & 0x1FFFFF) << 21) | ((iz & 0x1FFFFF) << 42);
    bool inserted;
    const std::uint32_t id =
        map.find_or_insert(key, static_cast<std::uint32_t>(acc.size()), inserted);
    if (inserted) {
      acc.push_back(VoxelAcc{0, 0, 0, 0, 0, 0, 0, 0, 0, 0});
      sen.push_back(sensors ? in.sensor[i] : 0);
    }
    voxel_add(acc[id], in, i, p, normals, colors);
  }
  voxel_output(in, acc, sen, normals, colors, sensors, out);
}

}  // namespace

void voxel_grid_hash(const sdk::PointCloud& in, float leaf, sdk::PointCloud& out) {
  float lo[3] = {std::numeric_limits<float>::max(), std::numeric_limits<float>::max(),
                 std::numeric_limits<float>::max()};
  for (std::size_t i = 0; i < in.size(); ++i) {
    const float* p = &in.xyz[3 * i];
    if (!finite3(p)) continue;
    for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], p[c]);
  }
  voxel_grid_hash(in, leaf, lo, out);
}

void voxel_grid(const sdk::PointCloud& in, float leaf, sdk::PointCloud& out) {
  VoxelWorkspace ws;
  voxel_grid(in, leaf, out, ws);
}

void voxel_grid(const sdk::PointCloud& in, float leaf, sdk::PointCloud& out, VoxelWorkspace& ws) {
  const std::size_t n = in.size();
  const bool normals = in.has_normals(), colors = in.has_colors();
  const bool sensors = in.sensor.size() == n && n > 0;
  const float fmax = std::numeric_limits<float>::max();
  float lo[3] = {fmax, fmax, fmax}, hi[3] = {-fmax, -fmax, -fmax};
  std::size_t finite = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = &in.xyz[3 * i];
    if (!finite3(p)) continue;
    ++finite;
    for (int c = 0; c < 3; ++c) {
      lo[c] = std::min(lo[c], p[c]);
      hi[c] = std::max(hi[c], p[c]);
    }
  }
  const float inv = 1.0f / leaf;
  // Cells per axis: p <= hi gives (p - lo) * inv <= (hi - lo) * inv (rounding is monotonic), so
  // every point's cell index is below dim. At most 2^21 per axis, where the hashed key of
  // voxel_grid_hash() is exact (beyond, it wraps and would merge voxels: keep its result).
  std::size_t dim[3] = {1, 1, 1};
  double cells = 1;
  if (finite >= (std::size_t{1} << 31)) return voxel_grid_hash(in, leaf, lo, out);
  if (finite > 0)
    for (int c = 0; c < 3; ++c) {
      const float e = (hi[c] - lo[c]) * inv;
      if (!(e < float(1 << 21))) return voxel_grid_hash(in, leaf, lo, out);
      dim[c] = static_cast<std::size_t>(static_cast<std::uint64_t>(e)) + 1;
      cells *= static_cast<double>(dim[c]);
    }
  // A sparse box (few points in many cells) is cheaper hashed than touching its pages.
  if (cells > double(kVoxelDenseMaxCells) || cells > 64.0 * static_cast<double>(finite) + 65536.0)
    return voxel_grid_hash(in, leaf, lo, out);
  const std::size_t ncells = dim[0] * dim[1] * dim[2];
  if (ws.cells.size() < ncells) ws.cells.resize(ncells, 0);  // new cells hold 0 < stamp: empty
  // Entries are id + stamp with id < the voxel count; an older entry must read as >= it.
  if (ws.stamp == 0 || ws.stamp > std::numeric_limits<std::uint32_t>::max() - finite - 1) {
    std::fill(ws.cells.begin(), ws.cells.end(), 0u);
    ws.stamp = 1;
  }
  ws.acc.clear();
  ws.sensor.clear();
  std::uint32_t* __restrict grid = ws.cells.data();
  const std::uint32_t stamp = ws.stamp;
  const std::size_t dx = dim[0], dxy = dim[0] * dim[1];
  for (std::size_t i = 0; i < n; ++i) {
    const float* p = &in.xyz[3 * i];
    if (!finite3(p)) continue;
    std::uint64_t ix, iy, iz;
    voxel_of(p, lo, inv, ix, iy, iz);
    std::uint32_t& e = grid[iz * dxy + iy * dx + ix];
    std::uint32_t id = e - stamp;  // an older entry wraps to >= the voxel count
    if (id >= ws.acc.size()) {
      id = static_cast<std::uint32_t>(ws.acc.size());
      e = stamp + id;
      ws.acc.push_back(VoxelAcc{0, 0, 0, 0, 0, 0, 0, 0, 0, 0});
      ws.sensor.push_back(sensors ? in.sensor[i] : 0);
    }
    voxel_add(ws.acc[id], in, i, p, normals, colors);
  }
  ws.stamp += static_cast<std::uint32_t>(ws.acc.size());
  voxel_output(in, ws.acc, ws.sensor, normals, colors, sensors, out);
}

void orient_normals(sdk::PointCloud& c) {
  if (!c.has_normals()) return;
  const std::size_t n = c.size();
  for (std::size_t i = 0; i < n; ++i) {
    float v[3];
    viewpoint_of(c, i, v);
    float* nn = &c.normal[3 * i];
    const float* p = &c.xyz[3 * i];
    if (nn[0] * (v[0] - p[0]) + nn[1] * (v[1] - p[1]) + nn[2] * (v[2] - p[2]) < 0.0f) {
      nn[0] = -nn[0];
      nn[1] = -nn[1];
      nn[2] = -nn[2];
    }
  }
}

namespace {

// Unit eigenvector of the smallest eigenvalue of a symmetric positive semi-definite 3x3 matrix
// (a covariance), without trigonometry, in three steps: the characteristic polynomial of
// C / max|C| (eigen_poly), its smallest root by Newton from 0 (smallest_root: left of the smallest
// root the cubic is increasing and concave, so the iterates rise monotonically to it), then the
// largest cross product of two rows of C - lambda I (eigen_vector). A false step means
// ill-conditioned (zero or non-finite matrix, no convergence, a double smallest eigenvalue): the
// caller then uses Eigen's computeDirect. Agrees with it to ~1e-12 on well-conditioned matrices.
struct EigenPoly {
  double a, b, c, d, e,
      f;              // C / max|C|: diagonal a b c, off-diagonal d = (0,1), e = (1,2), f = (0,2)
  double c0, c1, c2;  // q(x) = x^3 - c2 x^2 + c1 x - c0 = (x - l1)(x - l2)(x - l3)
};

bool eigen_poly(const Eigen::Matrix3d& C, EigenPoly& p) {
  const double scale = C.cwiseAbs().maxCoeff();
  if (!(scale > 0) || !std::isfinite(scale)) return false;
  const Eigen::Matrix3d A = C / scale;
  p.a = A(0, 0);
  p.b = A(1, 1);
  p.c = A(2, 2);
  p.d = A(0, 1);
  p.e = A(1, 2);
  p.f = A(0, 2);
  const double a = p.a, b = p.b, c = p.c, d = p.d, e = p.e, f = p.f;
  p.c2 = a + b + c;
  p.c1 = a * b + a * c + b * c - d * d - e * e - f * f;
  p.c0 = a * (b * c - e * e) - d * (d * c - e * f) + f * (d * e - b * f);
  return true;
}

bool smallest_root(const EigenPoly& p, double& x) {
  x = 0.0;
  if (!(-p.c0 < 0)) return true;  // q(0) >= 0: l1 = 0
  for (int it = 0; it < 40; ++it) {
    const double q = ((x - p.c2) * x + p.c1) * x - p.c0;
    const double dq = (3 * x - 2 * p.c2) * x + p.c1;
    if (!(dq > 0)) return false;
    const double step = -q / dq;
    x += step;
    if (std::fabs(step) <= 1e-15 * (1.0 + std::fabs(x))) return true;
  }
  return false;
}

// smallest_root of four polynomials at once (AVX2, 4 doubles): each lane the same operations in
// the same order as the scalar loop, frozen once it has converged or failed.
__attribute__((target("avx2"))) void smallest_roots4(const EigenPoly* const p[4], double x[4],
                                                     bool ok[4]) {
  const __m256d c0 = _mm256_setr_pd(p[0]->c0, p[1]->c0, p[2]->c0, p[3]->c0);
  const __m256d c1 = _mm256_setr_pd(p[0]->c1, p[1]->c1, p[2]->c1, p[3]->c1);
  const __m256d c2 = _mm256_setr_pd(p[0]->c2, p[1]->c2, p[2]->c2, p[3]->c2);
  const __m256d zero = _mm256_setzero_pd(), three = _mm256_set1_pd(3.0), two = _mm256_set1_pd(2.0),
                one = _mm256_set1_pd(1.0), tol = _mm256_set1_pd(1e-15);
  const __m256d sign = _mm256_set1_pd(-0.0);
  __m256d vx = zero;
  // Lanes iterating: -c0 < 0; the others keep x = 0 and succeed.
  __m256d active = _mm256_cmp_pd(_mm256_xor_pd(c0, sign), zero, _CMP_LT_OQ);
  __m256d failed = _mm256_setzero_pd();
  for (int it = 0; it < 40 && _mm256_movemask_pd(active); ++it) {
    const __m256d q = _mm256_sub_pd(
        _mm256_mul_pd(_mm256_add_pd(_mm256_mul_pd(_mm256_sub_pd(vx, c2), vx), c1), vx), c0);
    const __m256d dq = _mm256_add_pd(
        _mm256_mul_pd(_mm256_sub_pd(_mm256_mul_pd(three, vx), _mm256_mul_pd(two, c2)), vx), c1);
    const __m256d bad = _mm256_andnot_pd(_mm256_cmp_pd(dq, zero, _CMP_GT_OQ), active);
    failed = _mm256_or_pd(failed, bad);
    active = _mm256_andnot_pd(bad, active);
    const __m256d step = _mm256_div_pd(_mm256_xor_pd(q, sign), dq);
    vx = _mm256_blendv_pd(vx, _mm256_add_pd(vx, step), active);
    const __m256d absx = _mm256_andnot_pd(sign, vx), absstep = _mm256_andnot_pd(sign, step);
    const __m256d done = _mm256_and_pd(
        active, _mm256_cmp_pd(absstep, _mm256_mul_pd(tol, _mm256_add_pd(one, absx)), _CMP_LE_OQ));
    active = _mm256_andnot_pd(done, active);
  }
  failed = _mm256_or_pd(failed, active);  // not converged in 40 steps
  _mm256_storeu_pd(x, vx);
  const int f = _mm256_movemask_pd(failed);
  for (int l = 0; l < 4; ++l) ok[l] = !((f >> l) & 1);
}

bool eigen_vector(const EigenPoly& p, double x, Eigen::Vector3d& v) {
  const Eigen::Vector3d r0(p.a - x, p.d, p.f), r1(p.d, p.b - x, p.e), r2(p.f, p.e, p.c - x);
  const Eigen::Vector3d x01 = r0.cross(r1), x02 = r0.cross(r2), x12 = r1.cross(r2);
  const double n01 = x01.squaredNorm(), n02 = x02.squaredNorm(), n12 = x12.squaredNorm();
  const double best = std::max({n01, n02, n12});
  if (!(best > 1e-18)) return false;
  v = (best == n01 ? x01 : best == n02 ? x02 : x12) / std::sqrt(best);
  return true;
}

}  // namespace

namespace {

// The offsets q - p of the candidates q within sqrt(r2) of p, in list order, into ox, oy, oz
// (each with room for len + 8); returns their count. len is a multiple of 8, the list padded
// with +inf (never within the radius). 4 candidates at a time (SSE2: the IEEE float operations
// of the scalar (dx*dx + dy*dy) + dz*dz), each lane written at the count, which it then
// advances if within: no branch per candidate (about a third pass, unpredictably).
int within_sse(const float* qx, const float* qy, const float* qz, std::size_t len, float px,
               float py, float pz, float r2, float* ox, float* oy, float* oz) {
  const __m128 vpx = _mm_set1_ps(px), vpy = _mm_set1_ps(py), vpz = _mm_set1_ps(pz);
  const __m128 vr2 = _mm_set1_ps(r2);
  int m = 0;
  for (std::size_t j = 0; j < len; j += 4) {
    const __m128 dx = _mm_sub_ps(_mm_loadu_ps(qx + j), vpx);
    const __m128 dy = _mm_sub_ps(_mm_loadu_ps(qy + j), vpy);
    const __m128 dz = _mm_sub_ps(_mm_loadu_ps(qz + j), vpz);
    const __m128 d2 =
        _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
    const int in = _mm_movemask_ps(_mm_cmple_ps(d2, vr2));
    alignas(16) float ax[4], ay[4], az[4];
    _mm_store_ps(ax, dx);
    _mm_store_ps(ay, dy);
    _mm_store_ps(az, dz);
    for (int l = 0; l < 4; ++l) {
      ox[m] = ax[l];
      oy[m] = ay[l];
      oz[m] = az[l];
      m += (in >> l) & 1;
    }
  }
  return m;
}

// Lane permutations that move the lanes set in an 8-bit mask to the front, in order.
struct CompressTable {
  alignas(32) std::int32_t perm[256][8];
  int count[256];
  CompressTable() {
    for (int mask = 0; mask < 256; ++mask) {
      int k = 0;
      for (int l = 0; l < 8; ++l)
        if (mask >> l & 1) perm[mask][k++] = l;
      count[mask] = k;
      for (int l = k; l < 8; ++l) perm[mask][l] = 0;
    }
  }
};
const CompressTable kCompress;

// The same, 8 candidates at a time (AVX2), the lanes within packed to the front by one
// permutation: the same offsets in the same order.
__attribute__((target("avx2"))) int within_avx2(const float* qx, const float* qy, const float* qz,
                                                std::size_t len, float px, float py, float pz,
                                                float r2, float* ox, float* oy, float* oz) {
  const __m256 vpx = _mm256_set1_ps(px), vpy = _mm256_set1_ps(py), vpz = _mm256_set1_ps(pz);
  const __m256 vr2 = _mm256_set1_ps(r2);
  int m = 0;
  for (std::size_t j = 0; j < len; j += 8) {
    const __m256 dx = _mm256_sub_ps(_mm256_loadu_ps(qx + j), vpx);
    const __m256 dy = _mm256_sub_ps(_mm256_loadu_ps(qy + j), vpy);
    const __m256 dz = _mm256_sub_ps(_mm256_loadu_ps(qz + j), vpz);
    const __m256 d2 = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                                    _mm256_mul_ps(dz, dz));
    const int in = _mm256_movemask_ps(_mm256_cmp_ps(d2, vr2, _CMP_LE_OQ));
    if (in == 0) continue;
    const __m256i perm = _mm256_load_si256(reinterpret_cast<const __m256i*>(kCompress.perm[in]));
    _mm256_storeu_ps(ox + m, _mm256_permutevar8x32_ps(dx, perm));
    _mm256_storeu_ps(oy + m, _mm256_permutevar8x32_ps(dy, perm));
    _mm256_storeu_ps(oz + m, _mm256_permutevar8x32_ps(dz, perm));
    m += kCompress.count[in];
  }
  return m;
}

// The points sorted by the cell of a dense grid over their bounding box (cell size the radius,
// grown until at most 2^23 cells; counting sort), their coordinates in that order, and the
// occupied cells.
struct CellGrid {
  int dim[3] = {0, 0, 0};
  std::vector<std::uint32_t> start;  // points of cell c: [start[c], start[c + 1]) in `order`
  std::vector<std::uint32_t> order;  // sorted position -> point
  std::vector<std::uint32_t> occupied;
  std::vector<float> sx, sy, sz;  // by sorted position
};

CellGrid sort_into_cells(const float* xyz, std::size_t n, float radius) {
  CellGrid g;
  float lo[3] = {xyz[0], xyz[1], xyz[2]}, hi[3] = {xyz[0], xyz[1], xyz[2]};
  for (std::size_t i = 1; i < n; ++i)
    for (int c = 0; c < 3; ++c) {
      lo[c] = std::min(lo[c], xyz[3 * i + c]);
      hi[c] = std::max(hi[c], xyz[3 * i + c]);
    }
  float s = std::max(radius, 1e-6f);
  int* dim = g.dim;
  for (;;) {
    double cells = 1;
    for (int c = 0; c < 3; ++c) {
      dim[c] = static_cast<int>((hi[c] - lo[c]) / s) + 1;
      cells *= dim[c];
    }
    if (cells <= double(1 << 23)) break;
    s *= static_cast<float>(std::cbrt(cells / double(1 << 23)) * 1.01);
  }
  const float inv = 1.0f / s;
  auto cell_axis = [&](float v, int c) {
    int i = static_cast<int>((v - lo[c]) * inv);
    return i < 0 ? 0 : (i >= dim[c] ? dim[c] - 1 : i);
  };
  const std::size_t ncells = static_cast<std::size_t>(dim[0]) * dim[1] * dim[2];
  g.start.assign(ncells + 1, 0);
  g.order.resize(n);
  std::vector<std::uint32_t> cell(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t c = (static_cast<std::size_t>(cell_axis(xyz[3 * i + 2], 2)) * dim[1] +
                           cell_axis(xyz[3 * i + 1], 1)) *
                              dim[0] +
                          cell_axis(xyz[3 * i], 0);
    cell[i] = static_cast<std::uint32_t>(c);
    ++g.start[c + 1];
  }
  for (std::size_t c = 0; c < ncells; ++c) g.start[c + 1] += g.start[c];
  {
    std::vector<std::uint32_t> fill(g.start.begin(), g.start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) g.order[fill[cell[i]]++] = static_cast<std::uint32_t>(i);
  }
  g.sx.resize(n);
  g.sy.resize(n);
  g.sz.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    g.sx[k] = xyz[3 * g.order[k]];
    g.sy[k] = xyz[3 * g.order[k] + 1];
    g.sz[k] = xyz[3 * g.order[k] + 2];
  }
  g.occupied.reserve(n);
  for (std::size_t c = 0; c < ncells; ++c)
    if (g.start[c + 1] > g.start[c]) g.occupied.push_back(static_cast<std::uint32_t>(c));
  return g;
}

// Sums of a point's neighbour offsets and of their products (relative to the point, for
// precision), and the covariance they give.
struct Moments {
  double sum[3] = {0, 0, 0}, sq[6] = {0, 0, 0, 0, 0, 0};
  int count = 0;
  // Products in the offsets' own type (float from the scan, double for the k nearest).
  template <class T>
  void add(T dx, T dy, T dz) {
    sum[0] += dx;
    sum[1] += dy;
    sum[2] += dz;
    sq[0] += dx * dx;
    sq[1] += dx * dy;
    sq[2] += dx * dz;
    sq[3] += dy * dy;
    sq[4] += dy * dz;
    sq[5] += dz * dz;
    ++count;
  }
  Eigen::Matrix3d covariance() const {
    const double w = 1.0 / count;
    const double m0 = sum[0] * w, m1 = sum[1] * w, m2 = sum[2] * w;
    Eigen::Matrix3d C;
    C(0, 0) = sq[0] * w - m0 * m0;
    C(0, 1) = C(1, 0) = sq[1] * w - m0 * m1;
    C(0, 2) = C(2, 0) = sq[2] * w - m0 * m2;
    C(1, 1) = sq[3] * w - m1 * m1;
    C(1, 2) = C(2, 1) = sq[4] * w - m1 * m2;
    C(2, 2) = sq[5] * w - m2 * m2;
    return C;
  }
};

// One thread's share of normals_grid: per occupied cell, the candidates of its 3x3x3 cells
// gathered once into one contiguous list (in the order a per-point scan would visit them: z, y,
// then x rows), which each point of the cell then scans; the normals into nrm / ok.
class NormalWorker {
 public:
  NormalWorker(const sdk::PointCloud& cloud, const CellGrid& grid, const NormalOptions& opt,
               bool wide, float* nrm, std::uint8_t* ok)
      : cloud_(cloud), g_(grid), opt_(opt), wide_(wide), nrm_(nrm), ok_(ok) {
    cand_.reserve(256);
    pending_.reserve(4);
  }

  void cell(std::size_t c) {
    const std::size_t len = gather_candidates(c);
    const std::size_t padded = (len + 7) & ~std::size_t{7};
    const float* xyz = cloud_.xyz.data();
    for (std::uint32_t kc = g_.start[c]; kc < g_.start[c + 1]; ++kc) {
      const std::size_t i = g_.order[kc];
      const Moments mo = moments(xyz + 3 * i, len, padded);
      if (mo.count < std::max(3, opt_.min_neighbours)) continue;
      pending_.push_back({i, mo.covariance(), {}});
      if (!eigen_poly(pending_.back().C, pending_.back().poly)) {
        // Zero or non-finite: Eigen's solver.
        solve(pending_.size() - 1, false, 0.0);
        pending_.pop_back();
      } else if (pending_.size() == 4) {
        solve_all();
      }
    }
    solve_all();  // the cell's last points
  }

 private:
  // The candidates of cell c's 3x3x3 block into lx_.. lk_, padded to a multiple of 8 for the
  // SIMD scan (+inf is never within the radius); returns their count.
  std::size_t gather_candidates(std::size_t c) {
    const int* dim = g_.dim;
    const float* __restrict px_s = g_.sx.data();
    const float* __restrict py_s = g_.sy.data();
    const float* __restrict pz_s = g_.sz.data();
    const std::uint32_t* __restrict st = g_.start.data();
    const int cx = static_cast<int>(c % static_cast<std::size_t>(dim[0]));
    const int cy =
        static_cast<int>((c / static_cast<std::size_t>(dim[0])) % static_cast<std::size_t>(dim[1]));
    const int cz =
        static_cast<int>(c / (static_cast<std::size_t>(dim[0]) * static_cast<std::size_t>(dim[1])));
    const int x0 = std::max(cx - 1, 0), x1 = std::min(cx + 1, dim[0] - 1);
    std::size_t len = 0;
    for (int z = std::max(cz - 1, 0); z <= std::min(cz + 1, dim[2] - 1); ++z)
      for (int y = std::max(cy - 1, 0); y <= std::min(cy + 1, dim[1] - 1); ++y) {
        const std::size_t row = (static_cast<std::size_t>(z) * dim[1] + y) * dim[0];
        const std::uint32_t b = st[row + x0], e = st[row + x1 + 1];
        if (lx_.size() < len + (e - b)) grow_lists(2 * (len + (e - b)));
        for (std::uint32_t k = b; k < e; ++k, ++len) {
          lx_[len] = px_s[k];
          ly_[len] = py_s[k];
          lz_[len] = pz_s[k];
          lk_[len] = k;
        }
      }
    const std::size_t padded = (len + 7) & ~std::size_t{7};
    if (lx_.size() < padded) grow_lists(padded);
    for (std::size_t j = len; j < padded; ++j) {
      lx_[j] = ly_[j] = lz_[j] = std::numeric_limits<float>::infinity();
      lk_[j] = 0;
    }
    if (nbx_.size() < padded + 8) {
      nbx_.resize(padded + 8);
      nby_.resize(padded + 8);
      nbz_.resize(padded + 8);
    }
    return len;
  }

  void grow_lists(std::size_t size) {
    lx_.resize(size);
    ly_.resize(size);
    lz_.resize(size);
    lk_.resize(size);
  }

  // The neighbours of point p among the candidates: the k nearest within the radius (opt.k > 0),
  // else all within it, their offsets gathered without a branch per candidate (the radius test
  // passes for about a third of them, unpredictably), then summed in order: the same additions
  // as summing them in the scan.
  Moments moments(const float* p, std::size_t len, std::size_t padded) {
    const float px = p[0], py = p[1], pz = p[2];
    const float r2 = opt_.radius * opt_.radius;
    const float* __restrict qx = lx_.data();
    const float* __restrict qy = ly_.data();
    const float* __restrict qz = lz_.data();
    Moments mo;
    if (opt_.k > 0) {
      cand_.clear();
      for (std::size_t j = 0; j < len; ++j) {
        const float dx = qx[j] - px, dy = qy[j] - py, dz = qz[j] - pz;
        if (dx * dx + dy * dy + dz * dz <= r2)
          cand_.emplace_back(dx * dx + dy * dy + dz * dz, lk_[j]);
      }
      if (static_cast<int>(cand_.size()) > opt_.k) {
        std::nth_element(cand_.begin(), cand_.begin() + opt_.k, cand_.end());
        cand_.resize(static_cast<std::size_t>(opt_.k));
      }
      for (const auto& cd : cand_)
        mo.add(static_cast<double>(g_.sx[cd.second] - px),
               static_cast<double>(g_.sy[cd.second] - py),
               static_cast<double>(g_.sz[cd.second] - pz));
      return mo;
    }
    const int m =
        wide_
            ? within_avx2(qx, qy, qz, padded, px, py, pz, r2, nbx_.data(), nby_.data(), nbz_.data())
            : within_sse(qx, qy, qz, padded, px, py, pz, r2, nbx_.data(), nby_.data(), nbz_.data());
    for (int j = 0; j < m; ++j) mo.add(nbx_[j], nby_[j], nbz_[j]);  // float offsets, as in the scan
    return mo;
  }

  // Point k of pending_: its eigenvector from the root x (root_ok), else from Eigen's solver;
  // normalised, oriented towards its sensor and stored.
  void solve(std::size_t k, bool root_ok, double x) {
    const Pending& pd = pending_[k];
    const std::size_t i = pd.i;
    Eigen::Vector3d v;
    if (!root_ok || !eigen_vector(pd.poly, x, v)) {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
      es.computeDirect(pd.C);
      v = es.eigenvectors().col(0);
    }
    const double l = v.norm();
    if (!(l > 0) || !std::isfinite(l)) return;
    v /= l;
    const float* xyz = cloud_.xyz.data();
    const float px = xyz[3 * i], py = xyz[3 * i + 1], pz = xyz[3 * i + 2];
    float vp[3];
    viewpoint_of(cloud_, i, vp);
    if (v.x() * (vp[0] - px) + v.y() * (vp[1] - py) + v.z() * (vp[2] - pz) < 0) v = -v;
    nrm_[3 * i] = static_cast<float>(v.x());
    nrm_[3 * i + 1] = static_cast<float>(v.y());
    nrm_[3 * i + 2] = static_cast<float>(v.z());
    ok_[i] = 1;
  }

  // Up to 4 pending points, their smallest roots found together (AVX2) or one by one; each
  // point's normal depends only on its own covariance, so the order does not change the result.
  void solve_all() {
    if (wide_ && pending_.size() == 4) {
      const EigenPoly* polys[4] = {&pending_[0].poly, &pending_[1].poly, &pending_[2].poly,
                                   &pending_[3].poly};
      double x[4];
      bool good[4];
      smallest_roots4(polys, x, good);
      for (std::size_t k = 0; k < 4; ++k) solve(k, good[k], x[k]);
    } else {
      for (std::size_t k = 0; k < pending_.size(); ++k) {
        double x;
        const bool good = smallest_root(pending_[k].poly, x);
        solve(k, good, x);
      }
    }
    pending_.clear();
  }

  // A point whose covariance is known, waiting for its eigenvector.
  struct Pending {
    std::size_t i;
    Eigen::Matrix3d C;
    EigenPoly poly;
  };

  const sdk::PointCloud& cloud_;
  const CellGrid& g_;
  const NormalOptions& opt_;
  const bool wide_;
  float* nrm_;
  std::uint8_t* ok_;
  std::vector<std::pair<float, std::uint32_t>> cand_;
  // The cell's candidates (coordinates, sorted index) and one point's offsets within the radius.
  std::vector<float> lx_ = std::vector<float>(256), ly_ = std::vector<float>(256),
                     lz_ = std::vector<float>(256), nbx_ = std::vector<float>(256),
                     nby_ = std::vector<float>(256), nbz_ = std::vector<float>(256);
  std::vector<std::uint32_t> lk_ = std::vector<std::uint32_t>(256);
  std::vector<Pending> pending_;
};

}  // namespace

void normals_grid(sdk::PointCloud& cloud, const NormalOptions& opt) {
  // Finite points only.
  crop_sphere(cloud, nullptr, 0.0f, cloud);
  const std::size_t n = cloud.size();
  if (n == 0) {
    cloud.normal.clear();
    return;
  }
  const CellGrid grid = sort_into_cells(cloud.xyz.data(), n, opt.radius);
  std::vector<float> nrm(3 * n);
  std::vector<std::uint8_t> ok(n, 0);
  const int threads = opt.threads > 0 ? opt.threads : omp_get_max_threads();
  const bool wide = opt.avx2 && sdk::cpu_has_avx2();
  const long long nocc = static_cast<long long>(grid.occupied.size());
#pragma omp parallel num_threads(threads)
  {
    NormalWorker worker(cloud, grid, opt, wide, nrm.data(), ok.data());
#pragma omp for schedule(dynamic, 16)
    for (long long oc = 0; oc < nocc; ++oc)
      worker.cell(grid.occupied[static_cast<std::size_t>(oc)]);
  }
  cloud.normal.swap(nrm);
  std::vector<std::uint32_t> keep;
  keep.reserve(n);
  for (std::size_t i = 0; i < n; ++i)
    if (ok[i]) keep.push_back(static_cast<std::uint32_t>(i));
  if (keep.size() != n) gather(cloud, keep.data(), keep.size(), cloud);
}

}  // namespace tpsc::pre
