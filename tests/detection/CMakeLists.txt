# Global pose detection: the verifier and the primitive-matching detector on the synthetic scene.
add_executable(tpsc_detection_tests test_verify.cpp test_primitive_matcher.cpp)
target_link_libraries(tpsc_detection_tests PRIVATE tpsc_test_support)  # box_scene.h
target_link_libraries(tpsc_detection_tests PRIVATE tpsc_detection_core tpsc_preprocess_core
  tpsc_model_core Eigen3::Eigen tpsc_warnings GTest::gtest_main)
gtest_discover_tests(tpsc_detection_tests TEST_PREFIX "detection." DISCOVERY_TIMEOUT 60)

# The labelled mOSD scenes (tests/data/real; skipped when absent).
add_executable(tpsc_detection_realdata_tests test_realdata.cpp)
target_link_libraries(tpsc_detection_realdata_tests PRIVATE tpsc_test_support)  # box_scene.h
target_compile_definitions(tpsc_detection_realdata_tests PRIVATE
  TPSC_REALDATA_DIR="${CMAKE_SOURCE_DIR}/tests/data/real")
target_link_libraries(tpsc_detection_realdata_tests PRIVATE tpsc_detection_core
  tpsc_preprocess_core tpsc_sequence_core tpsc_model_core Eigen3::Eigen tpsc_warnings
  GTest::gtest_main)
gtest_discover_tests(tpsc_detection_realdata_tests TEST_PREFIX "detection." DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 600)

# Through the host and the real plugin .so.
if(TARGET tpsc_framework)
  add_executable(tpsc_detection_plugin_tests test_plugin.cpp)
  target_link_libraries(tpsc_detection_plugin_tests PRIVATE tpsc_test_support)  # box_scene.h, plugins.h
  target_link_libraries(tpsc_detection_plugin_tests PRIVATE tpsc_framework tpsc_detection_core
    tpsc_preprocess_core tpsc_model_core Eigen3::Eigen tpsc_warnings GTest::gtest_main)
  add_dependencies(tpsc_detection_plugin_tests tpsc_detection)
  gtest_discover_tests(tpsc_detection_plugin_tests TEST_PREFIX "detection."
    PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins" DISCOVERY_TIMEOUT 60)
endif()
