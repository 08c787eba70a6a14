// ABI version and build fingerprint. Every plugin embeds the fingerprint of the translation unit
// that expands TPSC_PLUGIN(); the host compares it with its own and refuses a mismatch, because
// separately built binaries that disagree on the C++ standard library ABI or on Eigen's alignment
// crash in ways that are very hard to trace back to the build.
#pragma once

#include <Eigen/Core>  // for EIGEN_MAX_ALIGN_BYTES, as the plugin sees it
#include <string>

// Bump when any type in sdk/include changes layout or any virtual interface changes.
#define TPSC_SDK_ABI_VERSION \
  7  // 7: Estimate::covariance; 6: ParamValue holds a list of strings (ParamType::StringList)

#define TPSC_SDK_STR2(x) #x
#define TPSC_SDK_STR(x) TPSC_SDK_STR2(x)

#if defined(__clang__)
#define TPSC_SDK_COMPILER "clang-" TPSC_SDK_STR(__clang_major__)
#elif defined(__GNUC__)
#define TPSC_SDK_COMPILER "gcc-" TPSC_SDK_STR(__GNUC__)
#else
#define TPSC_SDK_COMPILER "unknown"
#endif

#if defined(_GLIBCXX_USE_CXX11_ABI)
#define TPSC_SDK_STDLIB "libstdc++-cxx11abi" TPSC_SDK_STR(_GLIBCXX_USE_CXX11_ABI)
#elif defined(_LIBCPP_VERSION)
#define TPSC_SDK_STDLIB "libc++"
#else
#define TPSC_SDK_STDLIB "unknown"
#endif

#if defined(__AVX512F__)
#define TPSC_SDK_SIMD "avx512"
#elif defined(__AVX2__)
#define TPSC_SDK_SIMD "avx2"
#elif defined(__AVX__)
#define TPSC_SDK_SIMD "avx"
#elif defined(__SSE4_2__)
#define TPSC_SDK_SIMD "sse4.2"
#elif defined(__SSE2__)
#define TPSC_SDK_SIMD "sse2"
#else
#define TPSC_SDK_SIMD "none"
#endif

#if defined(TPSC_WITH_CUDA) && TPSC_WITH_CUDA
#define TPSC_SDK_CUDA "cuda-on"
#else
#define TPSC_SDK_CUDA "cuda-off"
#endif

namespace tpsc::sdk {

// The parts of the fingerprint that must match between host and plugin. CUDA on/off is recorded
// for information only: a CPU plugin in a CUDA-enabled host is fine.
struct BuildFingerprint {
  const char* compiler;
  const char* stdlib;
  const char* simd;
  int eigen_max_align_bytes;
  const char* cuda;
};

inline constexpr BuildFingerprint kBuildFingerprint{
    TPSC_SDK_COMPILER, TPSC_SDK_STDLIB, TPSC_SDK_SIMD, EIGEN_MAX_ALIGN_BYTES, TPSC_SDK_CUDA};

inline std::string to_string(const BuildFingerprint& f) {
  return std::string(f.compiler) + "/" + f.stdlib + "/simd=" + f.simd +
         "/eigen-align=" + std::to_string(f.eigen_max_align_bytes) + "/" + f.cuda;
}

}  // namespace tpsc::sdk
