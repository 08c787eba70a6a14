// Host API of the CUDA kernel library `tpsc_cuda_kernels`: plain C++ (no CUDA header), so plugin
// and test sources compile with the host compiler. Everything device-resident is owned by these
// classes; every call runs on the stream it was given (a cudaStream_t passed as void*).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "tpsc/sdk/motion.h"
#include "tpsc/sdk/types.h"

namespace tpsc::cuda {

// True when a CUDA device can be used; otherwise false and a one-line reason in *why.
bool device_available(std::string* why = nullptr);
// Throws std::runtime_error("no CUDA device: <reason>") when none is usable.
void require_device();
std::string device_description();  // "NVIDIA H100 80GB HBM3 (sm_90, 132 SMs, 79.2 GiB)"
struct MemInfo {
  std::size_t free = 0, total = 0;
};
MemInfo mem_info();

// An owned CUDA stream.
class Stream {
 public:
  Stream();
  ~Stream();
  Stream(const Stream&) = delete;
  Stream& operator=(const Stream&) = delete;
  void* get() const { return s_; }
  void synchronize() const;

 private:
  void* s_ = nullptr;
};

// A growable device buffer (bytes).
class DeviceBuffer {
 public:
  DeviceBuffer() = default;
  ~DeviceBuffer();
  DeviceBuffer(const DeviceBuffer&) = delete;
  DeviceBuffer& operator=(const DeviceBuffer&) = delete;
  void reserve(std::size_t bytes);  // contents lost when it grows
  void* data() const { return p_; }
  template <class T>
  T* as() const {
    return static_cast<T*>(p_);
  }
  std::size_t capacity() const { return cap_; }
  void swap(DeviceBuffer& o) noexcept {
    std::swap(p_, o.p_);
    std::swap(cap_, o.cap_);
  }

 private:
  void* p_ = nullptr;
  std::size_t cap_ = 0;
};

// Pinned host staging buffer.
class PinnedBuffer {
 public:
  PinnedBuffer() = default;
  ~PinnedBuffer();
  PinnedBuffer(const PinnedBuffer&) = delete;
  PinnedBuffer& operator=(const PinnedBuffer&) = delete;
  void reserve(std::size_t bytes);
  void* data() const { return p_; }
  template <class T>
  T* as() const {
    return static_cast<T*>(p_);
  }

 private:
  void* p_ = nullptr;
  std::size_t cap_ = 0;
};

// CUDA events recorded on a stream, for per-stage device times.
class EventTimer {
 public:
  explicit EventTimer(int events);
  ~EventTimer();
  EventTimer(const EventTimer&) = delete;
  EventTimer& operator=(const EventTimer&) = delete;
  void record(int i, void* stream);
  double elapsed_ms(int from, int to) const;  // waits for event `to`

 private:
  std::vector<void*> ev_;
};

void copy_to_device(void* dst, const void* src, std::size_t bytes, void* stream);
void copy_to_host(void* dst, const void* src, std::size_t bytes, void* stream);
void sync(void* stream);

// The scene on the device: sorted points (float4 position, float4 normal, colour bin) and a
// uniform grid of cell size >= the search radius, its cell keys hashed into a power-of-two table
// (a spatial hash that keeps consecutive x cells consecutive, so that one x row of cells is one
// index range). Rebuilt each frame from one upload of the cloud.
class SceneGrid {
 public:
  SceneGrid();
  ~SceneGrid();
  SceneGrid(const SceneGrid&) = delete;
  SceneGrid& operator=(const SceneGrid&) = delete;

  // One pinned staging copy + one host->device copy of xyz/normal/rgb, then key, CUB radix sort,
  // cell ranges and gather on the device. Asynchronous on `stream`.
  void build(const sdk::PointCloud& cloud, float cell, int hue_bins, int sat_bins, void* stream);
  // Structure `field` (docs/likelihood.md "field", docs/cuda.md): the CPU FieldGrid's lattice
  // (cell h, the finite points' bounding box padded by r + h) and, per cell, the same candidate
  // (nearest to the cell centre within r + h*sqrt(3)/2, ties to the smaller index), built on the
  // device from the one upload: 64-bit atomicMin splat of (d2, index), then one 32-byte record
  // per cell (position + bin, normal). When the field would exceed max_bytes (8 bytes a cell, the
  // CPU's accounting) the exact grid is built instead, as the CPU falls back to `dense`.
  // Returns true when the field is in use for this frame.
  bool build_field(const sdk::PointCloud& cloud, float radius, float h, std::size_t max_bytes,
                   int hue_bins, int sat_bins, void* stream);
  bool field_active() const;
  // Field cells as original cloud indices (0xFFFFFFFF: none), x fastest; dims nx ny nz. Tests.
  void field_cells(std::vector<std::uint32_t>& index, int dims[3], void* stream) const;
  std::size_t size() const;
  bool has_normals() const;
  bool has_colors() const;
  std::size_t device_bytes() const;

  // Nearest scene point within `radius` for each query point (host arrays, 3 floats a query):
  // original cloud index or -1, and the distance. Synchronous. For tests.
  void nearest(const std::vector<float>& queries, float radius, std::vector<int>& index,
               std::vector<float>& distance, void* stream) const;

  struct Impl;
  Impl& impl() const { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

// The model sample on the device (positions, normals, colour bins).
class DeviceModel {
 public:
  DeviceModel();
  ~DeviceModel();
  DeviceModel(const DeviceModel&) = delete;
  DeviceModel& operator=(const DeviceModel&) = delete;
  void upload(const sdk::PointCloud& surface, int hue_bins, int sat_bins, void* stream);
  std::size_t size() const;

  struct Impl;
  Impl& impl() const { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

struct LikelihoodParams {
  float radius = 0.01f;
  float beta = 0.5f;
  float sigma = 0.01f;
  double alpha_c = 0.0;  // D = (1 - alpha_c) D_p + alpha_c D_c
  bool color = false;    // compute D_c (color and fused models)
  int hue_bins = 8, sat_bins = 8;
  // Scene structure: false = the exact grid (CPU `dense`/`hash`), true = `field` with cell
  // field_cell (0: r / 2) and the CPU's cap (exact grid for frames over it).
  bool field = false;
  float field_cell = 0.0f;
  std::size_t field_max_bytes = std::size_t{64} << 20;
  float min_visible = 0.0f;  // the CPU likelihood's Settings::min_visible
};

// D and -D^2/sigma for n particles (device arrays t: 3n, q: 4n). Adds the visible model points to
// *d_evals when it is not null. Asynchronous.
void evaluate_likelihood(const SceneGrid& scene, const DeviceModel& model,
                         const LikelihoodParams& params, const float* d_t, const float* d_q,
                         std::size_t n, float* d_log_likelihood, float* d_distance,
                         unsigned long long* d_evals, void* stream);

// What one estimate reduction returns (the only per-frame download of the filter).
struct EstimateStats {
  bool valid = false;            // false: the weights were uniform (no cloud, or none finite)
  double sum_w = 0, sum_w2 = 0;  // weights exp(ll - max ll)
  double t[3] = {0, 0, 0};       // weighted mean translation
  double q[4] = {0, 0, 0, 1};    // principal eigenvector of sum w q q^T (x y z w), w >= 0
  double max_ll = 0;             // best particle's log-likelihood
  int best = 0;                  // its index
  float best_distance = 1.0f;    // its D
  double best_t[3] = {0, 0, 0};
  double best_q[4] = {0, 0, 0, 1};
  double ess = 0;  // (sum w)^2 / sum w^2
};

// Particles on the device and the filter's stages (method.md §5), all on one stream.
class ParticleFilterGpu {
 public:
  ParticleFilterGpu();
  ~ParticleFilterGpu();
  ParticleFilterGpu(const ParticleFilterGpu&) = delete;
  ParticleFilterGpu& operator=(const ParticleFilterGpu&) = delete;

  void set_stream(void* stream);
  void set_particles(const sdk::ParticleSet& p);  // upload (initialisation only)
  void get_particles(sdk::ParticleSet& p) const;  // download (tests)
  std::size_t size() const;
  float* d_t() const;
  float* d_q() const;
  float* d_log_likelihood() const;
  float* d_distance() const;
  unsigned long long* d_evals() const;  // running counter of point evaluations
  unsigned long long read_evals() const;

  // Normalized weights of the last reduce() (uniform when there were none). Download (KLD, tests).
  void get_weights(std::vector<double>& w) const;

  // The CPU filter's prediction, particle for particle: sdk::motion::predict_particle with the
  // Philox stream `stream` (filter::pass_stream of the frame and pass), in double precision.
  void predict(const sdk::motion::Step& motion, std::uint64_t seed, std::uint32_t stream);
  // After the likelihood filled d_log_likelihood/d_distance (weighted) or without weighting
  // (uniform weights): weights exp(ll - max) and the sums of the estimate, enqueued with their one
  // download; estimate() waits for it.
  void reduce(bool weighted);
  EstimateStats estimate();  // eigen-solves the 4x4 on the host
  // Systematic resampling of the current weights to n_out particles, u = uniform(seed, frame,
  // pass) as in the CPU filter. Weights are uniform afterwards.
  void resample(std::size_t n_out, std::uint64_t seed, std::uint32_t frame, std::uint32_t pass = 0);

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// Host helpers shared with the fallback path: the principal eigenvector of a symmetric 4x4.
void principal_eigenvector4(const double m[16], double v[4]);

}  // namespace tpsc::cuda
