// Particle filter stages on the GPU (method.md §5), step for step the CPU filter
// (plugins/filter particle_filter.cpp): systematic resampling from the previous weights, projected
// prediction with the adapted noise and the same Philox draws (seed, frame, particle, slot 0/1),
// then after weighting a deterministic reduction for the estimate. Compiled with -fmad=false so
// that the double-precision prediction rounds as on the CPU.
#include <cmath>
#include <cstring>
#include <cub/device/device_scan.cuh>
#include <stdexcept>

#include "internal.h"
#include "tpsc/sdk/geometry.h"
#include "tpsc/sdk/motion.h"
#include "tpsc/sdk/random.h"

namespace tpsc::cuda {

namespace {

namespace geom = sdk::geom;
namespace rng = sdk::rng;

constexpr int kRedThreads = 256;
constexpr int kRedBlocksMax = 128;
constexpr double kFix = 4503599627370496.0;  // 2^52: fixed-point scale of the resampling weights

// Partial results of the argmax pass.
struct ArgMax {
  float v;
  int i;
};
// Sums of the weighted pass: e = exp(ll - max), then sum e, sum e^2, sum e t (3), sum e q q^T
// (10, upper triangle: xx xy xz xw yy yz yw zz zw ww).
constexpr int kSums = 15;
struct Result {
  float max_ll;
  int best;
  int any_finite;
  int uniform;
  double sums[kSums];
  float best_distance;
  float best_t[3];
  float best_q[4];
};

__global__ void k_predict(float* __restrict__ T, float* __restrict__ Q, int n,
                          const sdk::motion::Step motion, unsigned long long seed,
                          unsigned stream) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  sdk::motion::predict_particle(motion, seed, stream, static_cast<unsigned>(i), T + 3 * i,
                                Q + 4 * i);
}

// Normalized weights (uniform when the last weighting had none), as 2^52 fixed point, so that the
// cumulative sum is exact and the same on every run.
__global__ void k_quantize(const double* __restrict__ e, const Result* __restrict__ r, int n,
                           int uniform, unsigned long long* __restrict__ out) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  const bool u = uniform || r->uniform;
  const double w = u ? 1.0 / n : e[i] / r->sums[0];
  out[i] = static_cast<unsigned long long>(w * kFix);
}

// Systematic resampling: output j takes the first i whose cumulative weight exceeds (u + j) / n.
__global__ void k_resample(const unsigned long long* __restrict__ cum, int n_in, int n_out,
                           double u, const float* __restrict__ T, const float* __restrict__ Q,
                           float* __restrict__ T2, float* __restrict__ Q2) {
  const int j = blockIdx.x * blockDim.x + threadIdx.x;
  if (j >= n_out) return;
  const double pos = (u + static_cast<double>(j)) * (1.0 / static_cast<double>(n_out)) * kFix;
  int lo = 0, hi = n_in - 1;
  while (lo < hi) {
    const int mid = (lo + hi) >> 1;
    if (static_cast<double>(cum[mid]) > pos)
      hi = mid;
    else
      lo = mid + 1;
  }
  for (int k = 0; k < 3; ++k) T2[3 * j + k] = T[3 * lo + k];
  for (int k = 0; k < 4; ++k) Q2[4 * j + k] = Q[4 * lo + k];
}

__device__ __forceinline__ bool better(float v, int i, float bv, int bi) {
  return v > bv || (v == bv && i < bi);
}

__global__ void k_argmax_partial(const float* __restrict__ ll, int n, ArgMax* __restrict__ part) {
  __shared__ float sv[kRedThreads];
  __shared__ int si[kRedThreads];
  float bv = -INFINITY;
  int bi = 0x7FFFFFFF;
  for (int i = blockIdx.x * blockDim.x + threadIdx.x; i < n; i += gridDim.x * blockDim.x) {
    const float v = ll[i];
    if (isfinite(v) && better(v, i, bv, bi)) {
      bv = v;
      bi = i;
    }
  }
  sv[threadIdx.x] = bv;
  si[threadIdx.x] = bi;
  __syncthreads();
  for (int s = blockDim.x / 2; s > 0; s >>= 1) {
    if (threadIdx.x < s &&
        better(sv[threadIdx.x + s], si[threadIdx.x + s], sv[threadIdx.x], si[threadIdx.x])) {
      sv[threadIdx.x] = sv[threadIdx.x + s];
      si[threadIdx.x] = si[threadIdx.x + s];
    }
    __syncthreads();
  }
  if (threadIdx.x == 0) part[blockIdx.x] = ArgMax{sv[0], si[0]};
}

__global__ void k_argmax_final(const ArgMax* __restrict__ part, int np, int weighted,
                               Result* __restrict__ r) {
  float bv = -INFINITY;
  int bi = 0x7FFFFFFF;
  for (int b = 0; b < np; ++b)
    if (better(part[b].v, part[b].i, bv, bi)) {
      bv = part[b].v;
      bi = part[b].i;
    }
  r->max_ll = bv;
  r->best = bi == 0x7FFFFFFF ? 0 : bi;
  r->any_finite = bi != 0x7FFFFFFF;
  r->uniform = !(weighted && r->any_finite);
}

__global__ void k_sums_partial(const float* __restrict__ ll, const float* __restrict__ T,
                               const float* __restrict__ Q, int n, const Result* __restrict__ r,
                               double* __restrict__ e_out, double* __restrict__ part) {
  __shared__ double sh[kSums][kRedThreads];
  double acc[kSums];
  for (int k = 0; k < kSums; ++k) acc[k] = 0.0;
  const bool uniform = r->uniform;
  const double mx = r->max_ll;
  for (int i = blockIdx.x * blockDim.x + threadIdx.x; i < n; i += gridDim.x * blockDim.x) {
    const float v = ll[i];
    const double e = uniform ? 1.0 : (isfinite(v) ? exp(static_cast<double>(v) - mx) : 0.0);
    e_out[i] = e;
    const double t0 = T[3 * i], t1 = T[3 * i + 1], t2 = T[3 * i + 2];
    const double x = Q[4 * i], y = Q[4 * i + 1], z = Q[4 * i + 2], w = Q[4 * i + 3];
    acc[0] += e;
    acc[1] += e * e;
    acc[2] += e * t0;
    acc[3] += e * t1;
    acc[4] += e * t2;
    acc[5] += e * x * x;
    acc[6] += e * x * y;
    acc[7] += e * x * z;
    acc[8] += e * x * w;
    acc[9] += e * y * y;
    acc[10] += e * y * z;
    acc[11] += e * y * w;
    acc[12] += e * z * z;
    acc[13] += e * z * w;
    acc[14] += e * w * w;
  }
  for (int k = 0; k < kSums; ++k) sh[k][threadIdx.x] = acc[k];
  __syncthreads();
  for (int s = blockDim.x / 2; s > 0; s >>= 1) {
    if (threadIdx.x < s)
      for (int k = 0; k < kSums; ++k) sh[k][threadIdx.x] += sh[k][threadIdx.x + s];
    __syncthreads();
  }
  if (threadIdx.x < kSums) part[blockIdx.x * kSums + threadIdx.x] = sh[threadIdx.x][0];
}

__global__ void k_sums_final(const double* __restrict__ part, int np, const float* __restrict__ T,
                             const float* __restrict__ Q, const float* __restrict__ dist, int n,
                             Result* __restrict__ r) {
  const int k = threadIdx.x;
  if (k < kSums) {
    double s = 0.0;
    for (int b = 0; b < np; ++b) s += part[b * kSums + k];
    r->sums[k] = s;
  }
  if (k == 0) {
    const int b = r->best < n ? r->best : 0;
    r->best_distance = dist ? dist[b] : 1.0f;
    for (int c = 0; c < 3; ++c) r->best_t[c] = T[3 * b + c];
    for (int c = 0; c < 4; ++c) r->best_q[c] = Q[4 * b + c];
  }
}

inline int blocks_for(std::size_t n, int threads) {
  return static_cast<int>((n + threads - 1) / threads);
}

}  // namespace

struct ParticleFilterGpu::Impl {
  cudaStream_t stream = nullptr;
  std::size_t n = 0;
  DeviceBuffer t, q, t2, q2, ll, dist, e, qw, cum, temp, part, result, evals;
  PinnedBuffer host_result;
  bool uniform = true;   // weights uniform (after initialisation and after resampling)
  bool reduced = false;  // a reduction is in flight / was done
  void ensure(std::size_t cap) {
    t.reserve(cap * 3 * sizeof(float));
    q.reserve(cap * 4 * sizeof(float));
    t2.reserve(cap * 3 * sizeof(float));
    q2.reserve(cap * 4 * sizeof(float));
    ll.reserve(cap * sizeof(float));
    dist.reserve(cap * sizeof(float));
    e.reserve(cap * sizeof(double));
    qw.reserve(cap * sizeof(unsigned long long));
    cum.reserve(cap * sizeof(unsigned long long));
    part.reserve(kRedBlocksMax * kSums * sizeof(double) + kRedBlocksMax * sizeof(ArgMax));
    result.reserve(sizeof(Result));
    host_result.reserve(sizeof(Result));
    if (evals.capacity() == 0) {
      evals.reserve(sizeof(unsigned long long));
      TPSC_CUDA_CHECK(cudaMemsetAsync(evals.data(), 0, sizeof(unsigned long long), stream));
    }
  }
  int red_blocks() const {
    const int b = blocks_for(n, kRedThreads);
    return b < 1 ? 1 : (b > kRedBlocksMax ? kRedBlocksMax : b);
  }
};

ParticleFilterGpu::ParticleFilterGpu() : impl_(std::make_unique<Impl>()) { require_device(); }
ParticleFilterGpu::~ParticleFilterGpu() = default;

void ParticleFilterGpu::set_stream(void* s) { impl_->stream = as_stream(s); }
std::size_t ParticleFilterGpu::size() const { return impl_->n; }
float* ParticleFilterGpu::d_t() const { return impl_->t.as<float>(); }
float* ParticleFilterGpu::d_q() const { return impl_->q.as<float>(); }
float* ParticleFilterGpu::d_log_likelihood() const { return impl_->ll.as<float>(); }
float* ParticleFilterGpu::d_distance() const { return impl_->dist.as<float>(); }
unsigned long long* ParticleFilterGpu::d_evals() const {
  return impl_->evals.as<unsigned long long>();
}
unsigned long long ParticleFilterGpu::read_evals() const {
  unsigned long long v = 0;
  if (impl_->evals.capacity() == 0) return 0;
  TPSC_CUDA_CHECK(
      cudaMemcpyAsync(&v, impl_->evals.data(), sizeof v, cudaMemcpyDeviceToHost, impl_->stream));
  TPSC_CUDA_CHECK(cudaStreamSynchronize(impl_->stream));
  return v;
}

void ParticleFilterGpu::set_particles(const sdk::ParticleSet& p) {
  Impl& m = *impl_;
  if (p.q.size() != 4 * p.size())
    throw std::invalid_argument("ParticleSet: q holds " + std::to_string(p.q.size()) +
                                " floats for " + std::to_string(p.size()) + " particles");
  m.n = p.size();
  m.ensure(m.n);
  TPSC_CUDA_CHECK(cudaMemcpyAsync(m.t.data(), p.t.data(), m.n * 3 * sizeof(float),
                                  cudaMemcpyHostToDevice, m.stream));
  TPSC_CUDA_CHECK(cudaMemcpyAsync(m.q.data(), p.q.data(), m.n * 4 * sizeof(float),
                                  cudaMemcpyHostToDevice, m.stream));
  TPSC_CUDA_CHECK(cudaStreamSynchronize(m.stream));
  m.uniform = true;
  m.reduced = false;
}

void ParticleFilterGpu::get_particles(sdk::ParticleSet& p) const {
  const Impl& m = *impl_;
  p.resize(m.n);
  TPSC_CUDA_CHECK(cudaMemcpyAsync(p.t.data(), m.t.data(), m.n * 3 * sizeof(float),
                                  cudaMemcpyDeviceToHost, m.stream));
  TPSC_CUDA_CHECK(cudaMemcpyAsync(p.q.data(), m.q.data(), m.n * 4 * sizeof(float),
                                  cudaMemcpyDeviceToHost, m.stream));
  TPSC_CUDA_CHECK(cudaStreamSynchronize(m.stream));
}

void ParticleFilterGpu::get_weights(std::vector<double>& w) const {
  const Impl& m = *impl_;
  w.assign(m.n, m.n ? 1.0 / static_cast<double>(m.n) : 0.0);
  if (m.uniform || !m.reduced || m.n == 0) return;
  Result r;
  TPSC_CUDA_CHECK(cudaMemcpyAsync(&r, m.result.data(), sizeof r, cudaMemcpyDeviceToHost, m.stream));
  TPSC_CUDA_CHECK(cudaMemcpyAsync(w.data(), m.e.data(), m.n * sizeof(double),
                                  cudaMemcpyDeviceToHost, m.stream));
  TPSC_CUDA_CHECK(cudaStreamSynchronize(m.stream));
  if (r.uniform) {
    w.assign(m.n, 1.0 / static_cast<double>(m.n));
    return;
  }
  for (double& v : w) v /= r.sums[0];
}

void ParticleFilterGpu::predict(const sdk::motion::Step& motion, std::uint64_t seed,
                                std::uint32_t stream) {
  Impl& m = *impl_;
  if (m.n == 0) return;
  k_predict<<<blocks_for(m.n, 128), 128, 0, m.stream>>>(
      m.t.as<float>(), m.q.as<float>(), static_cast<int>(m.n), motion, seed, stream);
  TPSC_CUDA_CHECK(cudaGetLastError());
}

void ParticleFilterGpu::reduce(bool weighted) {
  Impl& m = *impl_;
  if (m.n == 0) return;
  const int nb = m.red_blocks();
  ArgMax* pa =
      reinterpret_cast<ArgMax*>(m.part.as<char>() + kRedBlocksMax * kSums * sizeof(double));
  double* ps = m.part.as<double>();
  Result* r = m.result.as<Result>();
  const int n = static_cast<int>(m.n);
  k_argmax_partial<<<nb, kRedThreads, 0, m.stream>>>(m.ll.as<float>(), n, pa);
  k_argmax_final<<<1, 1, 0, m.stream>>>(pa, nb, weighted ? 1 : 0, r);
  k_sums_partial<<<nb, kRedThreads, 0, m.stream>>>(m.ll.as<float>(), m.t.as<float>(),
                                                   m.q.as<float>(), n, r, m.e.as<double>(), ps);
  k_sums_final<<<1, 32, 0, m.stream>>>(ps, nb, m.t.as<float>(), m.q.as<float>(),
                                       weighted ? m.dist.as<float>() : nullptr, n, r);
  TPSC_CUDA_CHECK(cudaGetLastError());
  TPSC_CUDA_CHECK(
      cudaMemcpyAsync(m.host_result.data(), r, sizeof(Result), cudaMemcpyDeviceToHost, m.stream));
  m.uniform = false;  // decided on the device (Result::uniform)
  m.reduced = true;
}

EstimateStats ParticleFilterGpu::estimate() {
  Impl& m = *impl_;
  EstimateStats st;
  if (!m.reduced || m.n == 0) return st;
  TPSC_CUDA_CHECK(cudaStreamSynchronize(m.stream));
  Result r;
  std::memcpy(&r, m.host_result.data(), sizeof r);
  const double* s = r.sums;
  st.sum_w = s[0];
  st.sum_w2 = s[1];
  st.valid = !r.uniform;
  const double inv = s[0] > 0 ? 1.0 / s[0] : 0.0;
  for (int k = 0; k < 3; ++k) st.t[k] = s[2 + k] * inv;
  const double M[16] = {s[5], s[6],  s[7],  s[8],  s[6], s[9],  s[10], s[11],
                        s[7], s[10], s[12], s[13], s[8], s[11], s[13], s[14]};
  double Mn[16];
  for (int k = 0; k < 16; ++k) Mn[k] = M[k] * inv;
  principal_eigenvector4(Mn, st.q);
  st.ess = s[1] > 0 ? s[0] * s[0] / s[1] : 0.0;
  st.max_ll = r.any_finite ? r.max_ll : -INFINITY;
  st.best = r.best;
  st.best_distance = r.best_distance;
  for (int k = 0; k < 3; ++k) st.best_t[k] = r.best_t[k];
  for (int k = 0; k < 4; ++k) st.best_q[k] = r.best_q[k];
  return st;
}

void ParticleFilterGpu::resample(std::size_t n_out, std::uint64_t seed, std::uint32_t frame,
                                 std::uint32_t pass) {
  Impl& m = *impl_;
  if (n_out == 0) throw std::invalid_argument("resample: n_out must be >= 1");
  if (m.n == 0) throw std::logic_error("resample before set_particles");
  m.t2.reserve(n_out * 3 * sizeof(float));  // outputs: contents need not survive growth
  m.q2.reserve(n_out * 4 * sizeof(float));
  const int n = static_cast<int>(m.n);
  k_quantize<<<blocks_for(m.n, 256), 256, 0, m.stream>>>(m.e.as<double>(), m.result.as<Result>(), n,
                                                         (m.uniform || !m.reduced) ? 1 : 0,
                                                         m.qw.as<unsigned long long>());
  std::size_t bytes = 0;
  TPSC_CUDA_CHECK(cub::DeviceScan::InclusiveSum(nullptr, bytes, m.qw.as<unsigned long long>(),
                                                m.cum.as<unsigned long long>(), n, m.stream));
  m.temp.reserve(bytes);
  TPSC_CUDA_CHECK(cub::DeviceScan::InclusiveSum(m.temp.data(), bytes, m.qw.as<unsigned long long>(),
                                                m.cum.as<unsigned long long>(), n, m.stream));
  const double u = rng::uniform(seed, frame, pass);
  k_resample<<<blocks_for(n_out, 256), 256, 0, m.stream>>>(
      m.cum.as<unsigned long long>(), n, static_cast<int>(n_out), u, m.t.as<float>(),
      m.q.as<float>(), m.t2.as<float>(), m.q2.as<float>());
  TPSC_CUDA_CHECK(cudaGetLastError());
  m.t.swap(m.t2);
  m.q.swap(m.q2);
  if (m.ll.capacity() < n_out * sizeof(float) || m.e.capacity() < n_out * sizeof(double) ||
      m.cum.capacity() < n_out * sizeof(unsigned long long)) {
    TPSC_CUDA_CHECK(cudaStreamSynchronize(m.stream));  // the buffers below are in use until now
    m.ensure(n_out);
  }
  m.n = n_out;
  m.uniform = true;
  m.reduced = false;
}

}  // namespace tpsc::cuda
