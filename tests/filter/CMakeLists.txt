# Particle filter: pure properties with an analytic likelihood (tpsc_filter_core only).
add_executable(tpsc_filter_tests test_filter_core.cpp test_track_bookkeeping.cpp)
target_link_libraries(tpsc_filter_tests PRIVATE tpsc_filter_core GTest::gtest_main tpsc_warnings)
gtest_discover_tests(tpsc_filter_tests
  PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins")

# Any registered likelihood in tpsc.filter.particle: through the host and the real plugin .so files.
if(TARGET tpsc_framework)
  add_executable(tpsc_filter_plugin_tests test_likelihood_conformance.cpp)
  target_link_libraries(tpsc_filter_plugin_tests PRIVATE tpsc_test_support)  # box_scene.h, plugins.h
  target_link_libraries(tpsc_filter_plugin_tests PRIVATE tpsc_framework tpsc_preprocess_core
    tpsc_warnings GTest::gtest_main)
  add_dependencies(tpsc_filter_plugin_tests tpsc_filter tpsc_likelihood)
  if(TARGET tpsc_cuda)
    add_dependencies(tpsc_filter_plugin_tests tpsc_cuda)
  endif()
  gtest_discover_tests(tpsc_filter_plugin_tests DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins")
endif()
