// The host's side of sdk::HostServices (host_services.h): what tpsc owns for the whole process.
// One instance per process; Pipeline::run and create_component hand it to every component
// through Config::host.
#pragma once

#include <memory>
#include <string>

#include "tpsc/sdk/host_services.h"

namespace tpsc::fw {

// The pipeline's `memory:` key: auto retains freed frame buffers when a component asks for it
// (tpsc.source.sequence does, with keep_memory: true), retain always, release never.
enum class MemorySetting { Auto, Retain, Release };
MemorySetting parse_memory_setting(const std::string& text);  // throws std::invalid_argument
const char* to_string(MemorySetting s);

class ProcessHost final : public sdk::HostServices {
 public:
  static ProcessHost& instance();

  double fallback_stamp(int frame) const override;
  void request_heap_policy(sdk::HeapPolicy policy, const std::string& who) override;
  sdk::HeapPolicy heap_policy() const override;
  std::string omp_wait_policy() const override;
  sdk::CudaContext cuda() const override;

  // Applies the memory policy the setting and the components' requests give, once per process
  // (glibc mallopt; elsewhere nothing), and forgets the requests. Called before the first frame.
  void apply_memory_policy(MemorySetting setting);
  void set_cuda(const sdk::CudaContext& context);

 private:
  ProcessHost();
  ~ProcessHost() override;
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace tpsc::fw
