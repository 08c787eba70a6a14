# Plugin tpsc_cuda: GPU likelihoods + GPU particle filter. Only with CUDA (TPSC_CUDA_ENABLED); the
# kernels live in cuda/ (target tpsc_cuda_kernels). Builds and loads without a GPU present.
if(NOT TPSC_CUDA_ENABLED)
  return()
endif()
add_library(tpsc_cuda_core STATIC src/cuda_likelihood.cpp src/cuda_filter.cpp)
target_include_directories(tpsc_cuda_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tpsc_cuda_core
  PUBLIC tpsc_sdk tpsc_cuda_kernels tpsc_filter_core tpsc_likelihood_core Eigen3::Eigen
  PRIVATE tpsc_warnings)
set_target_properties(tpsc_cuda_core PROPERTIES CXX_VISIBILITY_PRESET hidden
                                                VISIBILITY_INLINES_HIDDEN ON)

tpsc_add_plugin(tpsc_cuda SOURCES src/plugin.cpp LIBRARIES tpsc_cuda_core)
# The fingerprint records CUDA on for this plugin (informational; the host does not require it).
target_compile_definitions(tpsc_cuda PRIVATE TPSC_WITH_CUDA=1)
