# CUDA kernel library (added by the root only when nvcc is found; builds without a GPU present).
# Static, no relocatable device code, hidden symbols; sm_90 machine code + PTX from the root's
# CMAKE_CUDA_ARCHITECTURES. The .cu files include no Eigen/PCL (nvcc is slow); the host-only parts
# are .cpp files compiled by the host compiler.
add_library(tpsc_cuda_kernels STATIC
  src/runtime.cpp
  src/grid.cu
  src/field.cu
  src/likelihood.cu
  src/filter.cu)
target_include_directories(tpsc_cuda_kernels
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(tpsc_cuda_kernels PUBLIC tpsc_sdk CUDA::cudart_static PRIVATE tpsc_warnings)
# -fmad=false: no fused multiply-add contraction, so that every float/double operation rounds as in
# the CPU plugins (bit-for-bit distances, visibility tests and predictions).
target_compile_options(tpsc_cuda_kernels PRIVATE
  $<$<COMPILE_LANGUAGE:CUDA>:--fmad=false -lineinfo -Xcompiler=-fvisibility=hidden>)
set_target_properties(tpsc_cuda_kernels PROPERTIES
  CUDA_SEPARABLE_COMPILATION OFF
  CUDA_ARCHITECTURES "${CMAKE_CUDA_ARCHITECTURES}"
  CXX_VISIBILITY_PRESET hidden
  CUDA_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON
  POSITION_INDEPENDENT_CODE ON)
