add_executable(tpsc_preprocess_tests test_preprocess.cpp)
target_link_libraries(tpsc_preprocess_tests PRIVATE tpsc_preprocess_core tpsc_warnings
  GTest::gtest_main)
gtest_discover_tests(tpsc_preprocess_tests TEST_PREFIX "preprocess." DISCOVERY_TIMEOUT 60)
