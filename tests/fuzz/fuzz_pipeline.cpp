// Fuzz target: pipeline load + validation, what `tpsc validate PIPELINE --set ...` runs
// (tpsc::fw::Pipeline::load, framework/src/pipeline.cpp and schema.cpp) against the real plugins
// of the build tree (their schemas and ports; nothing is instantiated or run).
//
// Input: the pipeline YAML, then optionally NUL-separated `--set` overrides
// ("source.object=box"): YAML '\0' override '\0' override ... (at most 4 are used).
// Every failure must be a ConfigError with a one-line message; any other exception is a finding.
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "fuzz_util.h"
#include "tpsc/framework/host.h"

namespace {

const tpsc::fw::PluginRegistry& registry() {
  static const tpsc::fw::PluginRegistry* reg = [] {
    auto* r = new tpsc::fw::PluginRegistry();  // never freed: plugins are never unloaded
    // The build tree's plugins; TPSC_FUZZ_PLUGIN_DIR overrides it where the build was moved
    // (tests/fuzz/device_run.sh).
    const char* dir = std::getenv("TPSC_FUZZ_PLUGIN_DIR");
    r->load_directories({dir && *dir ? dir : TPSC_FUZZ_PLUGIN_DIR});
    if (r->plugins().empty()) std::abort();  // a harness without plugins fuzzes nothing
    return r;
  }();
  return *reg;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  registry();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string in(tpsc::fuzz::as_text(data, size));
  const std::size_t nul = in.find('\0');
  tpsc::fw::RunOptions opt;
  opt.progress = false;
  opt.quiet = true;
  for (std::size_t at = nul; at != std::string::npos && opt.overrides.size() < 4;) {
    const std::size_t next = in.find('\0', at + 1);
    opt.overrides.push_back(in.substr(at + 1, next == std::string::npos ? next : next - at - 1));
    at = next;
  }
  const std::string yaml = in.substr(0, nul);
  const std::string path = tpsc::fuzz::write_temp(
      "pipeline.yaml", reinterpret_cast<const std::uint8_t*>(yaml.data()), yaml.size());
  try {
    const auto p = tpsc::fw::Pipeline::load(path, registry(), opt);
    TPSC_FUZZ_REQUIRE(!p.node_names().empty());
  } catch (const tpsc::fw::ConfigError& e) {
    const std::string what = e.what();
    TPSC_FUZZ_REQUIRE_ONE_LINE(what);
  }
  return 0;
}
