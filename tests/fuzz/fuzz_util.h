// Helpers of the fuzz targets (tests/fuzz, docs/reliability.md): the readers under test take a
// path, so each input is written to a per-process temp file first.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

// A property every accepted (or rejected) input must have; a violation is a finding.
#define TPSC_FUZZ_REQUIRE(cond)                                                          \
  do {                                                                                   \
    if (!(cond)) {                                                                       \
      std::fprintf(stderr, "%s:%d: fuzz check failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                      \
    }                                                                                    \
  } while (0)

// An error message must be one non-empty line (the project's rule for every error).
#define TPSC_FUZZ_REQUIRE_ONE_LINE(msg)                                                          \
  do {                                                                                           \
    const std::string& m_ = (msg);                                                               \
    if (m_.empty() || m_.find('\n') != std::string::npos) {                                      \
      std::fprintf(stderr, "%s:%d: fuzz check failed: not one line: [%s]\n", __FILE__, __LINE__, \
                   m_.c_str());                                                                  \
      std::abort();                                                                              \
    }                                                                                            \
  } while (0)

namespace tpsc::fuzz {

// A private directory for this process (under $TMPDIR or /tmp), created on first use; the
// process then works in it, so that the paths the readers see (and quote in their errors) are the
// same in every run: with a fixed libFuzzer seed the run is reproducible (FUZZ_RUNS, run.sh).
inline void enter_temp_dir() {
  static const bool entered = [] {
    const char* base = std::getenv("TMPDIR");
    std::string tmpl = std::string(base && *base ? base : "/tmp") + "/tpsc-fuzz-XXXXXX";
    if (!::mkdtemp(tmpl.data()) || ::chdir(tmpl.c_str()) != 0) std::abort();
    return true;
  }();
  (void)entered;
}

// Writes `data` to ./<name> in the private directory (replacing it) and returns that relative path.
inline std::string write_temp(const std::string& name, const std::uint8_t* data, std::size_t size) {
  enter_temp_dir();
  std::FILE* f = std::fopen(name.c_str(), "wb");
  if (!f) std::abort();
  if (size && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
  return name;
}

inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

}  // namespace tpsc::fuzz
