// TPSC_HD marks a function that host and CUDA device code share (one implementation for both):
// __host__ __device__ under nvcc, plain inline elsewhere. Headers using it stay plain C++.
#pragma once

#if defined(__CUDACC__)
#define TPSC_HD __host__ __device__ inline
#else
#define TPSC_HD inline
#endif
