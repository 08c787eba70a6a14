# Synthetic scene tests: ray casting, noise model, determinism, trajectory, ground truth, node.
add_executable(tpsc_synthetic_tests test_synthetic.cpp)
target_link_libraries(tpsc_synthetic_tests PRIVATE tpsc_synthetic_core tpsc_model_core
  tpsc_warnings GTest::gtest_main ${CMAKE_DL_LIBS})
target_compile_definitions(tpsc_synthetic_tests PRIVATE
  TPSC_TEST_PLUGIN_DIR="${CMAKE_BINARY_DIR}/plugins")
if(TARGET tpsc_synthetic)
  add_dependencies(tpsc_synthetic_tests tpsc_synthetic)
endif()
gtest_discover_tests(tpsc_synthetic_tests
  PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins;OMP_NUM_THREADS=2")

# Render timing (not a test): prints ms per frame for the default scene.
add_executable(tpsc_synthetic_bench bench_render.cpp)
target_link_libraries(tpsc_synthetic_bench PRIVATE tpsc_synthetic_core tpsc_model_core tpsc_warnings)
