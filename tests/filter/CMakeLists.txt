# Particle filter: pure properties with an analytic likelihood (tpsc_filter_core only).
add_executable(tpsc_filter_tests test_filter_core.cpp test_track_bookkeeping.cpp)
target_link_libraries(tpsc_filter_tests PRIVATE tpsc_filter_core GTest::gtest_main tpsc_warnings)
gtest_discover_tests(tpsc_filter_tests
  PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins")
