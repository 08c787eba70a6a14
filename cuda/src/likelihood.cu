// D_p, D_c and D_f for all particles (method.md §6; the exact rule is docs/CONTRIBUTING-agents.md
// "Likelihood, exactly"). One warp per particle, persistent blocks of 16 warps; the model sample
// is staged once per block in shared memory; visible model points are compacted into a per-warp
// queue so that all 32 lanes search the grid together. Compiled with -fmad=false: every float
// operation rounds as in the CPU model, so D agrees to the rounding of the final sums.
#include <cmath>
#include <stdexcept>

#include "grid_query.cuh"
#include "internal.h"
#include "tpsc/sdk/geometry.h"

namespace tpsc::cuda {

namespace {

constexpr int kWarps = 16;
constexpr int kThreads = kWarps * 32;
constexpr int kQueue = 64;  // per warp; at most 31 + 32 entries wait
constexpr int kMaxViewpoints = 16;
constexpr int kMaxBins = 256;

struct LikeArgs {
  GridView g;
  FieldView f;
  const float4* mpos;
  const float4* mnrm;
  int m;
  int model_normals;
  int model_smem;
  int nvp;
  float vp[kMaxViewpoints][3];
  float r2, rr, inv_r, half_beta, inv_sigma;
  int variant;  // 0 point, 1 color, 2 fused
  double alpha;
  int nbins;
  int min_visible;  // lik::min_visible_count of the model
  int group;        // warps per particle: 1, 2, 4, 8 or 16
  const float* t;
  const float* q;
  int n;
  float* ll;
  float* dist;
  unsigned long long* evals;
};

__device__ __forceinline__ double warp_sum(double v) {
  for (int o = 16; o > 0; o >>= 1) v += __shfl_xor_sync(0xffffffffu, v, o);
  return v;
}
__device__ __forceinline__ int warp_sum(int v) {
  for (int o = 16; o > 0; o >>= 1) v += __shfl_xor_sync(0xffffffffu, v, o);
  return v;
}

// The particle's D_p / D_c / D_f from its warps' partial sums (combined in a fixed order) and its
// colour histograms; writes dist and ll and counts the evaluations. Shared by the exact-grid and
// the field kernel; contains a __syncthreads(), so every thread of the block calls it.
template <bool kColor>
__device__ __forceinline__ void finish_particle(const LikeArgs& a, int p, bool valid, int warp,
                                                int lane, int G, int sub, double sum, int visible,
                                                int matched, double* s_sum, int* s_vis,
                                                int* s_match, const unsigned* hist,
                                                unsigned long long& my_evals) {
  if (lane == 0) {
    s_sum[warp] = sum;
    s_vis[warp] = visible;
    s_match[warp] = matched;
  }
  __syncthreads();
  if (valid && sub == 0) {
    double S = 0.0;
    int V = 0, Mt = 0;
    for (int w = warp; w < warp + G; ++w) {  // fixed order
      S += s_sum[w];
      V += s_vis[w];
      Mt += s_match[w];
    }
    const int seen = V > a.min_visible ? V : a.min_visible;  // the shortfall counts as unmatched
    const double dp = seen > 0 ? (S + (seen - V)) / seen : 1.0;
    double dc = 1.0;
    if (kColor) {
      double bc = 0.0;
      for (int b = lane; b < a.nbins; b += 32) {
        const unsigned hm = hist[b], hs = hist[a.nbins + b];
        if (hm && hs) bc += sqrt(static_cast<double>(hm) * static_cast<double>(hs));
      }
      bc = warp_sum(bc);
      if (Mt > 0) {
        bc /= Mt > a.min_visible ? Mt : a.min_visible;
        dc = sqrt(fmax(0.0, 1.0 - bc));
      }
    }
    const double df = a.variant == 0   ? dp
                      : a.variant == 1 ? dc
                                       : (1.0 - a.alpha) * dp + a.alpha * dc;
    if (lane == 0) {
      const float D = static_cast<float>(df);
      a.dist[p] = D;
      a.ll[p] = -(D * D) * a.inv_sigma;
      my_evals += static_cast<unsigned long long>(V);
    }
  }
}

template <bool kColor>
__global__ void __launch_bounds__(kThreads, 2) k_likelihood(const LikeArgs a) {
  extern __shared__ float4 smem[];
  const int lane = threadIdx.x & 31, warp = threadIdx.x >> 5;
  // `group` warps share one particle (few particles: all SMs busy), each taking every group-th
  // 32-point slice of the model; their partial sums are combined in a fixed order.
  const int G = a.group, ppb = kWarps / a.group;
  const int slot = warp / G, sub = warp % G;
  const int ms = a.model_smem ? a.m : 0;
  float4* s_pos = smem;
  float4* s_nrm = smem + ms;
  float* qbase = reinterpret_cast<float*>(smem + 2 * ms);
  float* Q = qbase + warp * (kQueue * 7);
  double* s_sum = reinterpret_cast<double*>(qbase + kWarps * kQueue * 7);
  int* s_vis = reinterpret_cast<int*>(s_sum + kWarps);
  int* s_match = s_vis + kWarps;
  unsigned* hist = reinterpret_cast<unsigned*>(s_match + kWarps) + slot * 2 * a.nbins;
  for (int i = threadIdx.x; i < ms; i += blockDim.x) {
    s_pos[i] = a.mpos[i];
    s_nrm[i] = a.mnrm[i];
  }
  const float4* mp = a.model_smem ? s_pos : a.mpos;
  const float4* mn = a.model_smem ? s_nrm : a.mnrm;
  const GridView& g = a.g;
  unsigned long long my_evals = 0;

  for (int pbase = blockIdx.x * ppb; pbase < a.n; pbase += gridDim.x * ppb) {  // block-uniform
    const int p = pbase + slot;
    const bool valid = p < a.n;  // warp-uniform
    __syncthreads();  // the model is staged; last iteration's histograms and partials are read
    if (kColor)
      for (int b = sub * 32 + lane; b < 2 * a.nbins; b += G * 32) hist[b] = 0u;
    __syncthreads();
    double sum = 0.0;
    int visible = 0, matched = 0;
    if (valid) {
      float q[4] = {a.q[4 * p], a.q[4 * p + 1], a.q[4 * p + 2], a.q[4 * p + 3]};
      sdk::geom::quat_normalize(q);
      float R[9];
      sdk::geom::quat_to_matrix(q, R);
      const float tx = a.t[3 * p], ty = a.t[3 * p + 1], tz = a.t[3 * p + 2];
      int qn = 0;

      // Search the grid for one queued (visible) model point.
      auto process = [&](float px, float py, float pz, float nx, float ny, float nz, int j) {
        ++visible;
        float d2;
        const int k = grid_nearest(g, px, py, pz, a.r2, a.rr, &d2);
        if (k < 0) {
          sum += 1.0;
          return;
        }
        const float4 sn = __ldg(&g.nrm[k]);
        const float dot = nx * sn.x + ny * sn.y + nz * sn.z;
        const float e = sqrtf(d2) * a.inv_r + a.half_beta * (1.0f - dot);
        sum += e < 1.0f ? e : 1.0f;
        if (kColor) {
          ++matched;
          atomicAdd(&hist[__float_as_int(mp[j].w)], 1u);
          atomicAdd(&hist[a.nbins + __float_as_int(__ldg(&g.pos[k]).w)], 1u);
        }
      };

      for (int base = sub * 32; base < a.m; base += G * 32) {
        const int j = base + lane;
        bool vis = false;
        float px = 0, py = 0, pz = 0, nx = 0, ny = 0, nz = 0;
        if (j < a.m) {
          const float4 P = mp[j], N = mn[j];
          nx = R[0] * N.x + R[1] * N.y + R[2] * N.z;
          ny = R[3] * N.x + R[4] * N.y + R[5] * N.z;
          nz = R[6] * N.x + R[7] * N.y + R[8] * N.z;
          px = R[0] * P.x + R[1] * P.y + R[2] * P.z + tx;
          py = R[3] * P.x + R[4] * P.y + R[5] * P.z + ty;
          pz = R[6] * P.x + R[7] * P.y + R[8] * P.z + tz;
          if (a.model_normals) {
            for (int v = 0; v < a.nvp; ++v) {
              const float f =
                  nx * (a.vp[v][0] - px) + ny * (a.vp[v][1] - py) + nz * (a.vp[v][2] - pz);
              if (f > 0.0f) {
                vis = true;
                break;
              }
            }
          } else {
            vis = true;
          }
        }
        const unsigned ball = __ballot_sync(0xffffffffu, vis);
        if (vis) {
          const int sl = qn + __popc(ball & ((1u << lane) - 1u));
          Q[sl] = px;
          Q[kQueue + sl] = py;
          Q[2 * kQueue + sl] = pz;
          Q[3 * kQueue + sl] = nx;
          Q[4 * kQueue + sl] = ny;
          Q[5 * kQueue + sl] = nz;
          Q[6 * kQueue + sl] = __int_as_float(j);
        }
        qn += __popc(ball);
        if (qn >= 32) {
          __syncwarp();
          const float ex = Q[lane], ey = Q[kQueue + lane], ez = Q[2 * kQueue + lane];
          const float fx = Q[3 * kQueue + lane], fy = Q[4 * kQueue + lane],
                      fz = Q[5 * kQueue + lane];
          const int ej = __float_as_int(Q[6 * kQueue + lane]);
          __syncwarp();
          if (lane < qn - 32)
            for (int f = 0; f < 7; ++f) Q[f * kQueue + lane] = Q[f * kQueue + 32 + lane];
          qn -= 32;
          __syncwarp();
          process(ex, ey, ez, fx, fy, fz, ej);
        }
      }
      __syncwarp();
      if (lane < qn)
        process(Q[lane], Q[kQueue + lane], Q[2 * kQueue + lane], Q[3 * kQueue + lane],
                Q[4 * kQueue + lane], Q[5 * kQueue + lane], __float_as_int(Q[6 * kQueue + lane]));
      sum = warp_sum(sum);
      visible = warp_sum(visible);
      if (kColor) matched = warp_sum(matched);
    }
    finish_particle<kColor>(a, p, valid, warp, lane, G, sub, sum, visible, matched, s_sum, s_vis,
                            s_match, hist, my_evals);
  }
  if (lane == 0 && a.evals && my_evals) atomicAdd(a.evals, my_evals);
}

// Structure `field`: one cell lookup and one 32-byte record per visible model point, the exact
// d2 and normal term to that candidate (the CPU's Likelihood::particle_field, expression for
// expression). No queue: a lookup costs about what the compaction would, so each lane simply
// takes its own model points. Same block layout and particle split as k_likelihood.
template <bool kColor, int kMinBlocks>
__global__ void __launch_bounds__(kThreads, kMinBlocks) k_likelihood_field(const LikeArgs a) {
  extern __shared__ float4 smem[];
  const int lane = threadIdx.x & 31, warp = threadIdx.x >> 5;
  const int G = a.group, ppb = kWarps / a.group;
  const int slot = warp / G, sub = warp % G;
  const int ms = a.model_smem ? a.m : 0;
  float4* s_pos = smem;
  float4* s_nrm = smem + ms;
  double* s_sum = reinterpret_cast<double*>(smem + 2 * ms);
  int* s_vis = reinterpret_cast<int*>(s_sum + kWarps);
  int* s_match = s_vis + kWarps;
  unsigned* hist = reinterpret_cast<unsigned*>(s_match + kWarps) + slot * 2 * a.nbins;
  for (int i = threadIdx.x; i < ms; i += blockDim.x) {
    s_pos[i] = a.mpos[i];
    s_nrm[i] = a.mnrm[i];
  }
  const float4* mp = a.model_smem ? s_pos : a.mpos;
  const float4* mn = a.model_smem ? s_nrm : a.mnrm;
  const FieldView& f = a.f;
  unsigned long long my_evals = 0;

  for (int pbase = blockIdx.x * ppb; pbase < a.n; pbase += gridDim.x * ppb) {  // block-uniform
    const int p = pbase + slot;
    const bool valid = p < a.n;  // warp-uniform
    __syncthreads();
    if (kColor)
      for (int b = sub * 32 + lane; b < 2 * a.nbins; b += G * 32) hist[b] = 0u;
    __syncthreads();
    double sum = 0.0;
    int visible = 0, matched = 0;
    if (valid) {
      float q[4] = {a.q[4 * p], a.q[4 * p + 1], a.q[4 * p + 2], a.q[4 * p + 3]};
      sdk::geom::quat_normalize(q);
      float R[9];
      sdk::geom::quat_to_matrix(q, R);
      const float tx = a.t[3 * p], ty = a.t[3 * p + 1], tz = a.t[3 * p + 2];
#pragma unroll 2
      for (int j = sub * 32 + lane; j < a.m; j += G * 32) {
        const float4 P = mp[j], N = mn[j];
        const float nx = R[0] * N.x + R[1] * N.y + R[2] * N.z;
        const float ny = R[3] * N.x + R[4] * N.y + R[5] * N.z;
        const float nz = R[6] * N.x + R[7] * N.y + R[8] * N.z;
        const float px = R[0] * P.x + R[1] * P.y + R[2] * P.z + tx;
        const float py = R[3] * P.x + R[4] * P.y + R[5] * P.z + ty;
        const float pz = R[6] * P.x + R[7] * P.y + R[8] * P.z + tz;
        bool vis = !a.model_normals;
        for (int v = 0; v < a.nvp; ++v)
          vis |= nx * (a.vp[v][0] - px) + ny * (a.vp[v][1] - py) + nz * (a.vp[v][2] - pz) > 0.0f;
        if (!vis) continue;
        ++visible;
        const float u = (px - f.ox) * f.ih, vv = (py - f.oy) * f.ih, w = (pz - f.oz) * f.ih;
        const bool inside =
            (u >= 0.0f) & (vv >= 0.0f) & (w >= 0.0f) & (u < f.ulim) & (vv < f.vlim) & (w < f.wlim);
        const int c = inside ? (static_cast<int>(w) * f.ny + static_cast<int>(vv)) * f.nx +
                                   static_cast<int>(u)
                             : f.ncells;
        const float4 A = __ldg(&f.rec[2 * c]), B = __ldg(&f.rec[2 * c + 1]);
        const float dx = A.x - px, dy = A.y - py, dz = A.z - pz;
        const float d2 = dx * dx + dy * dy + dz * dz;
        const float dot = nx * B.x + ny * B.y + nz * B.z;
        float e = sqrtf(d2) * a.inv_r + a.half_beta * (1.0f - dot);
        const bool hit = d2 <= a.r2;
        e = (hit && e < 1.0f) ? e : 1.0f;
        sum += e;
        if (kColor && hit) {
          ++matched;
          atomicAdd(&hist[__float_as_int(P.w)], 1u);
          atomicAdd(&hist[a.nbins + __float_as_int(A.w)], 1u);
        }
      }
      sum = warp_sum(sum);
      visible = warp_sum(visible);
      if (kColor) matched = warp_sum(matched);
    }
    finish_particle<kColor>(a, p, valid, warp, lane, G, sub, sum, visible, matched, s_sum, s_vis,
                            s_match, hist, my_evals);
  }
  if (lane == 0 && a.evals && my_evals) atomicAdd(a.evals, my_evals);
}

std::size_t smem_bytes_field(int ms, bool color, int nbins) {
  return 2 * static_cast<std::size_t>(ms) * sizeof(float4) +
         static_cast<std::size_t>(kWarps) * (sizeof(double) + 2 * sizeof(int)) +
         (color ? static_cast<std::size_t>(kWarps) * 2 * nbins * sizeof(unsigned) : 0);
}

std::size_t smem_bytes(int ms, bool color, int nbins) {
  return 2 * static_cast<std::size_t>(ms) * sizeof(float4) +
         static_cast<std::size_t>(kWarps) * kQueue * 7 * sizeof(float) +
         static_cast<std::size_t>(kWarps) * (sizeof(double) + 2 * sizeof(int)) +
         (color ? static_cast<std::size_t>(kWarps) * 2 * nbins * sizeof(unsigned) : 0);
}

}  // namespace

void evaluate_likelihood(const SceneGrid& scene, const DeviceModel& model,
                         const LikelihoodParams& p, const float* d_t, const float* d_q,
                         std::size_t n, float* d_ll, float* d_dist, unsigned long long* d_evals,
                         void* stream) {
  if (n == 0) return;
  require_device();
  const SceneGrid::Impl& s = scene.impl();
  const DeviceModel::Impl& m = model.impl();
  const int nbins = p.hue_bins * p.sat_bins;
  if (p.color && (nbins < 1 || nbins > kMaxBins))
    throw std::invalid_argument("CUDA likelihood: hue_bins * sat_bins must be in [1, 256], is " +
                                std::to_string(nbins));
  if (s.viewpoints.size() / 3 > static_cast<std::size_t>(kMaxViewpoints))
    throw std::invalid_argument("CUDA likelihood: the scene has " +
                                std::to_string(s.viewpoints.size() / 3) +
                                " viewpoints, at most 16 are supported");
  if (n > 0x7FFFFFFFu) throw std::invalid_argument("CUDA likelihood: too many particles");
  LikeArgs a{};
  a.g = s.view();
  a.f = s.fview;
  const bool field = s.field;
  a.mpos = m.pos.as<float4>();
  a.mnrm = m.nrm.as<float4>();
  a.m = static_cast<int>(m.n);
  a.model_normals = m.normals ? 1 : 0;
  a.nvp = static_cast<int>(s.viewpoints.size() / 3);
  for (int v = 0; v < a.nvp; ++v)
    for (int k = 0; k < 3; ++k) a.vp[v][k] = s.viewpoints[3 * v + k];
  if (a.nvp == 0) {  // no viewpoints: a camera at the origin
    a.nvp = 1;
    a.vp[0][0] = a.vp[0][1] = a.vp[0][2] = 0.0f;
  }
  a.r2 = p.radius * p.radius;
  a.rr = p.radius * 1.001f + 1e-7f;
  a.inv_r = 1.0f / p.radius;
  a.half_beta = (s.normals && m.normals) ? 0.5f * p.beta : 0.0f;
  a.inv_sigma = 1.0f / p.sigma;
  a.variant = !p.color ? 0 : (p.alpha_c >= 1.0 ? 1 : 2);
  a.alpha = p.alpha_c;
  a.nbins = p.color ? nbins : 0;
  a.min_visible = static_cast<int>(ceil(static_cast<double>(p.min_visible) *
                                        static_cast<double>(m.n)));  // lik::min_visible_count
  a.t = d_t;
  a.q = d_q;
  a.n = static_cast<int>(n);
  a.ll = d_ll;
  a.dist = d_dist;
  a.evals = d_evals;
  // Model in shared memory when it fits (up to ~5000 points), else read through L1.
  constexpr std::size_t kSmemLimit = 200 * 1024;
  auto smem = field ? smem_bytes_field : smem_bytes;
  a.model_smem = smem(a.m, p.color, a.nbins) <= kSmemLimit ? 1 : 0;
  const std::size_t bytes = smem(a.model_smem ? a.m : 0, p.color, a.nbins);
  static bool attr_set = false;
  if (!attr_set) {
    const int lim = static_cast<int>(kSmemLimit);
    const auto attr = cudaFuncAttributeMaxDynamicSharedMemorySize;
    TPSC_CUDA_CHECK(cudaFuncSetAttribute(k_likelihood<true>, attr, lim));
    TPSC_CUDA_CHECK(cudaFuncSetAttribute(k_likelihood<false>, attr, lim));
    TPSC_CUDA_CHECK(cudaFuncSetAttribute(k_likelihood_field<true, 2>, attr, lim));
    TPSC_CUDA_CHECK(cudaFuncSetAttribute(k_likelihood_field<false, 2>, attr, lim));
    attr_set = true;
  }
  // Enough warps to fill every SM twice over: few particles are split across up to 16 warps.
  const std::size_t target_warps = static_cast<std::size_t>(2 * sm_count() * kWarps);
  int group = 1;
  while (group < kWarps && n * static_cast<std::size_t>(group) < target_warps) group *= 2;
  a.group = group;
  const int ppb = kWarps / group;
  const std::size_t want = (n + ppb - 1) / ppb;
  // 2 resident blocks of 16 warps per SM for both kernels (a 3-block variant of the field
  // kernel, <= 42 registers, measured 8.9e10 vs 1.0e11 evals/s on the H100: docs/cuda.md).
  const int blocks =
      want < static_cast<std::size_t>(2 * sm_count()) ? static_cast<int>(want) : 2 * sm_count();
  cudaStream_t st = as_stream(stream);
  if (field && p.color)
    k_likelihood_field<true, 2><<<blocks, kThreads, bytes, st>>>(a);
  else if (field)
    k_likelihood_field<false, 2><<<blocks, kThreads, bytes, st>>>(a);
  else if (p.color)
    k_likelihood<true><<<blocks, kThreads, bytes, st>>>(a);
  else
    k_likelihood<false><<<blocks, kThreads, bytes, st>>>(a);
  TPSC_CUDA_CHECK(cudaGetLastError());
}

}  // namespace tpsc::cuda
