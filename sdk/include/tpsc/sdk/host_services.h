// What the host owns for the whole process and offers components (docs/architecture.md, "Host
// services"): the frame clock's fallback, the memory and thread policy, and the CUDA device and
// stream. A component reaches them through Config::host, set by the host before configure().
// Process-wide state (allocator tuning, OpenMP's environment, the CUDA device) is the host's to
// change: a component asks, the host decides and applies, once, before frames run.
#pragma once

#include <cstdlib>
#include <string>
#include <vector>

namespace tpsc::sdk {

// A ':'-separated search path (TPSC_PLUGIN_PATH, TPSC_DATA_PATH) as its entries, in order; empty
// entries ("a::b", a trailing ':') are dropped. nullptr (an unset variable) gives none.
inline std::vector<std::string> split_search_path(const char* value) {
  std::vector<std::string> out;
  if (!value) return out;
  const std::string s = value;
  std::size_t start = 0;
  while (start <= s.size()) {
    std::size_t end = s.find(':', start);
    if (end == std::string::npos) end = s.size();
    if (end > start) out.push_back(s.substr(start, end - start));
    start = end + 1;
  }
  return out;
}

// The entries of the environment variable `name` (none when it is unset).
inline std::vector<std::string> search_path_from_env(const char* name) {
  return split_search_path(std::getenv(name));
}

// The CUDA device and stream the host assigns to the process's CUDA components. Plain values, no
// CUDA headers: `stream` is a cudaStream_t cast to void*. Contract: device < 0 means the host has
// chosen none (a component uses its own `device` parameter, else device 0); stream == nullptr
// means no shared stream (a component uses its own stream). A non-null stream belongs to the
// host: components enqueue work on it and never destroy it.
struct CudaContext {
  int device = -1;
  void* stream = nullptr;
};

// How the process treats freed memory. Retain: freed multi-MB buffers stay in the heap (glibc
// mallopt: mmap threshold kRetainMmapThreshold, trim threshold kRetainTrimThreshold) instead of
// going back to the kernel and faulting in again for the next frame. Release: the allocator's
// defaults.
enum class HeapPolicy { Release, Retain };
inline constexpr int kRetainMmapThreshold = 32 << 20;
inline constexpr int kRetainTrimThreshold = 256 << 20;

class HostServices {
 public:
  virtual ~HostServices() = default;

  // The clock. A frame's stamp comes from its source (FrameIO::stamp, set in process()); this is
  // the stamp the host hands a frame no source stamps (seconds).
  virtual double fallback_stamp(int frame) const = 0;

  // Memory. A component whose frames are large asks for Retain (`who` names it in the log); the
  // pipeline's `memory:` key decides, and the host applies the result once, before the first
  // frame. Calling it changes nothing at once.
  virtual void request_heap_policy(HeapPolicy policy, const std::string& who) = 0;
  // The policy in force (Release until the host applied Retain).
  virtual HeapPolicy heap_policy() const = 0;

  // Threads: OpenMP's wait policy in force, as OpenMP read it when it loaded: the host sets
  // "passive" before any plugin or core library loads unless the user's environment chose one
  // ("" when none is set).
  virtual std::string omp_wait_policy() const = 0;

  // CUDA: the device and shared stream for CUDA components (see CudaContext).
  virtual CudaContext cuda() const = 0;
};

}  // namespace tpsc::sdk
