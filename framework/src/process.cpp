// The host's process-wide services (tpsc/framework/process.h).
#include "tpsc/framework/process.h"

#include <spdlog/spdlog.h>

#include <cstdlib>
#include <mutex>
#include <stdexcept>
#include <vector>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace tpsc::fw {

MemorySetting parse_memory_setting(const std::string& text) {
  if (text == "auto") return MemorySetting::Auto;
  if (text == "retain") return MemorySetting::Retain;
  if (text == "release") return MemorySetting::Release;
  throw std::invalid_argument("'memory' must be auto, retain or release, got '" + text + "'");
}

const char* to_string(MemorySetting s) {
  switch (s) {
    case MemorySetting::Retain:
      return "retain";
    case MemorySetting::Release:
      return "release";
    case MemorySetting::Auto:
      break;
  }
  return "auto";
}

struct ProcessHost::State {
  mutable std::mutex mu;
  std::vector<std::string> retain_requests;  // who asked for HeapPolicy::Retain
  sdk::HeapPolicy applied = sdk::HeapPolicy::Release;
  sdk::CudaContext cuda;
};

ProcessHost& ProcessHost::instance() {
  static ProcessHost host;
  return host;
}

ProcessHost::ProcessHost() : state_(std::make_unique<State>()) {}
ProcessHost::~ProcessHost() = default;

// 30 Hz, the rate of the sensors the method was made for (docs/architecture.md, "Stamps").
double ProcessHost::fallback_stamp(int frame) const { return frame / 30.0; }

void ProcessHost::request_heap_policy(sdk::HeapPolicy policy, const std::string& who) {
  if (policy != sdk::HeapPolicy::Retain) return;
  std::lock_guard<std::mutex> lock(state_->mu);
  state_->retain_requests.push_back(who);
}

sdk::HeapPolicy ProcessHost::heap_policy() const {
  std::lock_guard<std::mutex> lock(state_->mu);
  return state_->applied;
}

std::string ProcessHost::omp_wait_policy() const {
  const char* v = std::getenv("OMP_WAIT_POLICY");
  return v ? v : "";
}

sdk::CudaContext ProcessHost::cuda() const {
  std::lock_guard<std::mutex> lock(state_->mu);
  return state_->cuda;
}

void ProcessHost::set_cuda(const sdk::CudaContext& context) {
  std::lock_guard<std::mutex> lock(state_->mu);
  state_->cuda = context;
}

void ProcessHost::apply_memory_policy(MemorySetting setting) {
  State& s = *state_;
  std::lock_guard<std::mutex> lock(s.mu);
  const bool retain = setting == MemorySetting::Retain ||
                      (setting == MemorySetting::Auto && !s.retain_requests.empty());
  if (retain && s.applied != sdk::HeapPolicy::Retain) {
#if defined(__GLIBC__)
    // Frames are ~5-10 MB each: glibc would otherwise hand each freed frame back to the kernel
    // (munmap / trim) and fault every page in again for the next one.
    mallopt(M_MMAP_THRESHOLD, sdk::kRetainMmapThreshold);
    mallopt(M_TRIM_THRESHOLD, sdk::kRetainTrimThreshold);
#endif
    s.applied = sdk::HeapPolicy::Retain;
    spdlog::debug("heap: freed buffers are retained (memory: {}{}{})", to_string(setting),
                  s.retain_requests.empty() ? "" : "; asked by ",
                  s.retain_requests.empty() ? "" : s.retain_requests.front());
  }
  s.retain_requests.clear();
}

}  // namespace tpsc::fw
