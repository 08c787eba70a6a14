# CUDA tests: compiled wherever nvcc is (CI has no GPU: the GPU tests GTEST_SKIP "no CUDA device";
# the plugin tests check the fallback there).
if(NOT TPSC_CUDA_ENABLED)
  return()
endif()
# Kernels and CPU/GPU parity: link the cores directly (no framework, few shared libraries).
add_executable(tpsc_cuda_tests test_kernels.cpp test_parity.cpp)
target_link_libraries(tpsc_cuda_tests PRIVATE tpsc_cuda_core GTest::gtest_main tpsc_warnings)
gtest_discover_tests(tpsc_cuda_tests DISCOVERY_TIMEOUT 60)
# The plugin through the framework (real .so files).
add_executable(tpsc_cuda_plugin_tests test_plugin.cpp)
target_link_libraries(tpsc_cuda_plugin_tests PRIVATE tpsc_framework tpsc_cuda_kernels
                      GTest::gtest_main tpsc_warnings)
add_dependencies(tpsc_cuda_plugin_tests tpsc_cuda tpsc_filter tpsc_likelihood tpsc_detection)
gtest_discover_tests(tpsc_cuda_plugin_tests DISCOVERY_TIMEOUT 60
                     PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${TPSC_BUILD_PLUGIN_DIR}")
# The GPU-vs-CPU benchmark (the one benchmark of the CUDA kernels; cuda/device_final.sh runs it).
add_executable(tpsc_cuda_bench bench_main.cpp)
target_link_libraries(tpsc_cuda_bench PRIVATE tpsc_cuda_core tpsc_warnings CLI11::CLI11)
