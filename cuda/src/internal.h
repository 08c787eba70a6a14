// Internals of tpsc_cuda_kernels shared by its .cpp and .cu files (not installed, not used by
// plugins). Plain C++ plus the CUDA runtime API header.
#pragma once

#include <cuda_runtime_api.h>
#include <vector_types.h>

#include <cstdint>
#include <string>
#include <vector>

#include "tpsc/cuda/gpu.h"
#include "tpsc/sdk/color.h"  // sdk::color::hs_bin, the CPU likelihoods' binning

namespace tpsc::cuda {

[[noreturn]] void throw_cuda(cudaError_t e, const char* what, const char* file, int line);

#define TPSC_CUDA_CHECK(x)                                                                 \
  do {                                                                                     \
    const cudaError_t tpsc_e_ = (x);                                                       \
    if (tpsc_e_ != cudaSuccess) ::tpsc::cuda::throw_cuda(tpsc_e_, #x, __FILE__, __LINE__); \
  } while (0)

inline cudaStream_t as_stream(void* s) { return static_cast<cudaStream_t>(s); }

int sm_count();  // of the current device, cached

// What the kernels see of the scene grid.
struct GridView {
  const float4* pos = nullptr;     // slot order: x y z, w = colour bin (int bits)
  const float4* nrm = nullptr;     // slot order: normal (zero when absent or non-finite)
  const unsigned* orig = nullptr;  // slot -> original cloud index
  const unsigned* begin =
      nullptr;        // table + 1 offsets: cell key k holds slots [begin[k], begin[k+1])
  unsigned mask = 0;  // table size - 1 (power of two)
  float cell = 0.01f, inv_cell = 100.0f;
  int n = 0;  // finite points
};

// Spatial hash of a cell: consecutive ix give consecutive keys, so an x row of cells is one
// (possibly wrapped) slot range.
constexpr unsigned kHashY = 73856093u;
constexpr unsigned kHashZ = 19349663u;

// What the kernels see of the field structure (SceneGrid::build_field). Cell c's record is
// rec[2c] (x y z, w = colour bin bits) and rec[2c + 1] (normal, 0 when absent); cell `ncells` is
// the sentinel (far away: d2 > r^2), read for queries outside the field and for empty cells too.
struct FieldView {
  const float4* rec = nullptr;
  float ox = 0, oy = 0, oz = 0, ih = 1;
  float ulim = 0, vlim = 0, wlim = 0;  // the CPU's (float(n) - 0.5f) + 0.5f per axis
  int nx = 0, ny = 0, nz = 0;
  int ncells = 0;
};

struct SceneGrid::Impl {
  PinnedBuffer host_stage;
  DeviceBuffer raw;  // xyz (3n floats) | normal (3n floats) | rgb (3n bytes)
  DeviceBuffer keys, keys_sorted, vals, vals_sorted, count, begin, pos, nrm, temp;
  std::size_t n_in = 0;  // points uploaded
  int n = 0;             // finite points
  unsigned table_bits = 12;
  float cell = 0.01f;
  bool normals = false, colors = false;
  std::vector<float> viewpoints;  // 3 per viewpoint
  GridView view() const;
  // Field structure (build_field).
  bool field = false;
  DeviceBuffer fkeys, frec;
  FieldView fview;
};

// The frame's one host->device copy (pinned staging buffer, one cudaMemcpyAsync) and where its
// parts landed on the device (normal / rgb null when the cloud has none).
struct RawCloud {
  const float* xyz = nullptr;
  const float* normal = nullptr;
  const unsigned char* rgb = nullptr;
};
RawCloud upload_cloud(SceneGrid::Impl& m, const sdk::PointCloud& cloud, cudaStream_t s);

struct DeviceModel::Impl {
  DeviceBuffer pos, nrm;  // float4 each: x y z bin / nx ny nz 0
  std::size_t n = 0;
  bool normals = false;
};

}  // namespace tpsc::cuda
