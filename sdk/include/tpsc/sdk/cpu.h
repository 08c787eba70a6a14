// Run-time CPU features, for plugins that keep the baseline x86-64 build and pick a wider SIMD
// kernel where the CPU has it (functions with __attribute__((target("avx2"))), no FMA: the same
// IEEE operations, so the same results as the baseline kernel).
#pragma once

namespace tpsc::sdk {

// True where the CPU (and the OS, for the YMM state) supports AVX2; checked once.
inline bool cpu_has_avx2() {
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
  static const bool yes = __builtin_cpu_supports("avx2");
  return yes;
#else
  return false;
#endif
}

}  // namespace tpsc::sdk
