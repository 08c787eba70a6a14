// Device discovery, streams, buffers and the host-side 4x4 eigen-solve of tpsc_cuda_kernels.
#include <cuda_runtime_api.h>

#include <Eigen/Eigenvalues>
#include <cstdio>
#include <mutex>
#include <stdexcept>
#include <string>

#include "internal.h"

namespace tpsc::cuda {

void throw_cuda(cudaError_t e, const char* what, const char* file, int line) {
  throw std::runtime_error(std::string("CUDA error ") + cudaGetErrorName(e) + " (" +
                           cudaGetErrorString(e) + ") in " + what + " at " + file + ":" +
                           std::to_string(line));
}

bool device_available(std::string* why) {
  static std::once_flag once;
  static bool ok = false;
  static std::string reason;
  std::call_once(once, [] {
    int n = 0;
    const cudaError_t e = cudaGetDeviceCount(&n);
    if (e != cudaSuccess) {
      reason = std::string("cudaGetDeviceCount failed: ") + cudaGetErrorName(e) + " (" +
               cudaGetErrorString(e) + ")";
      cudaGetLastError();  // clear the sticky-less error
      return;
    }
    if (n == 0) {
      reason = "cudaGetDeviceCount returned 0 devices";
      return;
    }
    cudaDeviceProp p{};
    if (cudaGetDeviceProperties(&p, 0) != cudaSuccess) {
      reason = "cudaGetDeviceProperties failed";
      return;
    }
    if (p.major < 7) {
      reason = std::string("device 0 (") + p.name + ") has compute capability " +
               std::to_string(p.major) + "." + std::to_string(p.minor) + " < 7.0";
      return;
    }
    ok = true;
  });
  if (!ok && why) *why = reason;
  return ok;
}

void require_device() {
  std::string why;
  if (!device_available(&why)) throw std::runtime_error("no CUDA device: " + why);
}

std::string device_description() {
  std::string why;
  if (!device_available(&why)) return "no CUDA device: " + why;
  cudaDeviceProp p{};
  TPSC_CUDA_CHECK(cudaGetDeviceProperties(&p, 0));
  char buf[1024];
  std::snprintf(buf, sizeof buf, "%s (sm_%d%d, %d SMs, %.1f GiB, L2 %.0f MB)", p.name, p.major,
                p.minor, p.multiProcessorCount, p.totalGlobalMem / 1073741824.0,
                p.l2CacheSize / 1e6);
  return buf;
}

int sm_count() {
  static int n = [] {
    int v = 0;
    if (cudaDeviceGetAttribute(&v, cudaDevAttrMultiProcessorCount, 0) != cudaSuccess) v = 1;
    return v;
  }();
  return n;
}

MemInfo mem_info() {
  MemInfo m;
  if (!device_available()) return m;
  TPSC_CUDA_CHECK(cudaMemGetInfo(&m.free, &m.total));
  return m;
}

Stream::Stream() {
  require_device();
  cudaStream_t s = nullptr;
  TPSC_CUDA_CHECK(cudaStreamCreateWithFlags(&s, cudaStreamNonBlocking));
  s_ = s;
}
Stream::~Stream() {
  if (s_) cudaStreamDestroy(as_stream(s_));
}
void Stream::synchronize() const { TPSC_CUDA_CHECK(cudaStreamSynchronize(as_stream(s_))); }

DeviceBuffer::~DeviceBuffer() {
  if (p_) cudaFree(p_);
}
void DeviceBuffer::reserve(std::size_t bytes) {
  if (bytes <= cap_) return;
  if (p_) TPSC_CUDA_CHECK(cudaFree(p_));
  p_ = nullptr;
  cap_ = 0;
  const std::size_t want = bytes + bytes / 4 + 256;  // headroom: frames vary in size
  TPSC_CUDA_CHECK(cudaMalloc(&p_, want));
  cap_ = want;
}

PinnedBuffer::~PinnedBuffer() {
  if (p_) cudaFreeHost(p_);
}
void PinnedBuffer::reserve(std::size_t bytes) {
  if (bytes <= cap_) return;
  if (p_) TPSC_CUDA_CHECK(cudaFreeHost(p_));
  p_ = nullptr;
  cap_ = 0;
  const std::size_t want = bytes + bytes / 4 + 256;
  TPSC_CUDA_CHECK(cudaMallocHost(&p_, want));
  cap_ = want;
}

EventTimer::EventTimer(int events) {
  require_device();
  ev_.assign(static_cast<std::size_t>(events), nullptr);
  for (auto& e : ev_) {
    cudaEvent_t x = nullptr;
    TPSC_CUDA_CHECK(cudaEventCreate(&x));
    e = x;
  }
}
EventTimer::~EventTimer() {
  for (void* e : ev_)
    if (e) cudaEventDestroy(static_cast<cudaEvent_t>(e));
}
void EventTimer::record(int i, void* stream) {
  TPSC_CUDA_CHECK(cudaEventRecord(static_cast<cudaEvent_t>(ev_.at(i)), as_stream(stream)));
}
double EventTimer::elapsed_ms(int from, int to) const {
  TPSC_CUDA_CHECK(cudaEventSynchronize(static_cast<cudaEvent_t>(ev_.at(to))));
  float ms = 0.f;
  TPSC_CUDA_CHECK(cudaEventElapsedTime(&ms, static_cast<cudaEvent_t>(ev_.at(from)),
                                       static_cast<cudaEvent_t>(ev_.at(to))));
  return ms;
}

void copy_to_device(void* dst, const void* src, std::size_t bytes, void* stream) {
  if (bytes == 0) return;
  TPSC_CUDA_CHECK(cudaMemcpyAsync(dst, src, bytes, cudaMemcpyHostToDevice, as_stream(stream)));
}
void copy_to_host(void* dst, const void* src, std::size_t bytes, void* stream) {
  if (bytes == 0) return;
  TPSC_CUDA_CHECK(cudaMemcpyAsync(dst, src, bytes, cudaMemcpyDeviceToHost, as_stream(stream)));
}
void sync(void* stream) { TPSC_CUDA_CHECK(cudaStreamSynchronize(as_stream(stream))); }

void principal_eigenvector4(const double m[16], double v[4]) {
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = m[4 * r + c];
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(M);
  Eigen::Vector4d e = es.eigenvectors().col(3);  // eigenvalues ascending
  if (e[3] < 0) e = -e;
  const double n = e.norm();
  if (!(n > 0.5)) {
    v[0] = v[1] = v[2] = 0.0;
    v[3] = 1.0;
    return;
  }
  for (int k = 0; k < 4; ++k) v[k] = e[k] / n;
}

}  // namespace tpsc::cuda
