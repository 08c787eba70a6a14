# Global pose detection: the verifier and the primitive-matching detector on the synthetic scene.
add_executable(tpsc_detection_tests test_verify.cpp test_primitive_matcher.cpp)
target_link_libraries(tpsc_detection_tests PRIVATE tpsc_detection_core tpsc_preprocess_core
  tpsc_model_core Eigen3::Eigen tpsc_warnings GTest::gtest_main)
gtest_discover_tests(tpsc_detection_tests TEST_PREFIX "detection." DISCOVERY_TIMEOUT 60)
