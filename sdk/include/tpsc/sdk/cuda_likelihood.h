// The device facet of a likelihood model (method.md §6): a LikelihoodModel that can also weigh
// particles where a CUDA filter keeps them, in device memory. It is an sdk::LikelihoodModel
// (kind Likelihood), so any filter takes it: the CPU filter calls the host evaluate(), the CUDA
// filter evaluate_device(). Plain C++: no CUDA header is needed to use it, device memory crosses
// it as raw pointers. All work of one component runs in order on the component's own CUDA stream
// (stream(), a cudaStream_t); a filter that shares the device pointers runs its kernels on that
// same stream.
//
// The likelihood is exactly the one of the CPU models (docs/CONTRIBUTING-agents.md, "Likelihood,
// exactly"): the same particles and scene give the same D within float rounding.
#pragma once

#include <cstddef>

#include "tpsc/sdk/component.h"

namespace tpsc::sdk {

class CudaLikelihood : public LikelihoodModel {
 public:
  // LikelihoodModel, on the device: set_model() uploads the model sample (the same model again
  // is a no-op); prepare() makes one host->device copy of the cloud and builds the neighbour
  // grid on the device, and throws std::runtime_error("no CUDA device: ...") without a usable
  // GPU; evaluate() copies the particles in, evaluates and copies the results out (synchronous).

  // All particles at once, device memory: d_t (3 floats a particle, x y z), d_q (4 floats, x y z
  // w) in; d_log_likelihood (-D^2/sigma) and d_distance (D) out, n floats each. Adds the number of
  // visible model points summed over the particles to *d_point_evaluations (device memory; may be
  // null). Asynchronous on stream().
  virtual void evaluate_device(const float* d_t, const float* d_q, std::size_t n,
                               float* d_log_likelihood, float* d_distance,
                               unsigned long long* d_point_evaluations) = 0;
  // The cudaStream_t (as void*) this component's work runs on; null before set_model().
  virtual void* stream() const = 0;
};

}  // namespace tpsc::sdk
