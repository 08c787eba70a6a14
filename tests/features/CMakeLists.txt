# The local-feature pose detector: its pipeline, the component, real scenes.
add_executable(tpsc_features_tests test_matcher.cpp test_detector.cpp)
target_link_libraries(tpsc_features_tests PRIVATE tpsc_features_detector tpsc_synthetic_core
  tpsc_model_core tpsc_preprocess_core tpsc_warnings GTest::gtest_main)
gtest_discover_tests(tpsc_features_tests TEST_PREFIX "features." DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=2" TIMEOUT 600)
