// The GPU likelihood interface (kind CudaLikelihood, method.md §6), held by a CUDA filter. Plain
// C++: no CUDA header is needed to use it, device memory crosses it as raw pointers. All work of
// one component runs in order on the component's own CUDA stream (stream(), a cudaStream_t);
// a filter that shares the device pointers runs its kernels on that same stream.
//
// The likelihood is exactly the one of the CPU models (docs/CONTRIBUTING-agents.md, "Likelihood,
// exactly"): the same particles and scene give the same D within float rounding.
#pragma once

#include <cstddef>
#include <cstdint>

#include "tpsc/sdk/component.h"

namespace tpsc::sdk {

class CudaLikelihood : public Component {
 public:
  // Uploads the model sample (once per model; the same model again is a no-op).
  virtual void set_model(const ObjectModel& model) = 0;
  // Once per frame: one host->device copy of the cloud, then the neighbour grid is built on the
  // device. Throws std::runtime_error("no CUDA device: ...") without a usable GPU.
  virtual void prepare(const PointCloud& scene) = 0;
  // All particles at once, device memory: d_t (3 floats a particle, x y z), d_q (4 floats, x y z
  // w) in; d_log_likelihood (-D^2/sigma) and d_distance (D) out, n floats each. Adds the number of
  // visible model points summed over the particles to *d_point_evaluations (device memory; may be
  // null). Asynchronous on stream().
  virtual void evaluate_device(const float* d_t, const float* d_q, std::size_t n,
                               float* d_log_likelihood, float* d_distance,
                               unsigned long long* d_point_evaluations) = 0;
  // Host convenience (tests, benchmarks, CPU/GPU parity): copies the particles in, evaluates,
  // copies the results out. Synchronous.
  virtual void evaluate(const ParticleSet& particles, LikelihoodModel::Result& out) = 0;
  // The colour weight alpha_c (eq. 6); models without a colour term report 0 and ignore set.
  virtual double color_weight() const { return 0.0; }
  virtual void set_color_weight(double alpha_c) { (void)alpha_c; }
  virtual double sigma() const = 0;
  // The cudaStream_t (as void*) this component's work runs on.
  virtual void* stream() const = 0;
};

}  // namespace tpsc::sdk
