# Scoring math (tpsc_eval_core).
add_executable(tpsc_eval_tests test_score.cpp)
target_link_libraries(tpsc_eval_tests PRIVATE tpsc_eval_core GTest::gtest_main tpsc_warnings)
gtest_discover_tests(tpsc_eval_tests
  PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins")
