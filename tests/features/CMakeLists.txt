# The local-feature pose detector: its pipeline, the component, real scenes.
add_executable(tpsc_features_tests test_matcher.cpp test_detector.cpp)
target_link_libraries(tpsc_features_tests PRIVATE tpsc_features_detector tpsc_synthetic_core
  tpsc_model_core tpsc_preprocess_core tpsc_warnings GTest::gtest_main)
gtest_discover_tests(tpsc_features_tests TEST_PREFIX "features." DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=2" TIMEOUT 600)

# Real mOSD scenes (skipped when tests/data/real is absent); prints what it measures.
add_executable(tpsc_features_real_tests test_realdata.cpp)
target_link_libraries(tpsc_features_real_tests PRIVATE tpsc_features_detector tpsc_sequence_core
  tpsc_synthetic_core tpsc_model_core tpsc_preprocess_core
  tpsc_warnings GTest::gtest_main)
target_compile_definitions(tpsc_features_real_tests PRIVATE
  TPSC_REALDATA_DIR="${CMAKE_SOURCE_DIR}/tests/data/real")
gtest_discover_tests(tpsc_features_real_tests TEST_PREFIX "features." DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=2" TIMEOUT 900)

# Through the host and the real plugin .so files.
if(TARGET tpsc_framework AND TARGET tpsc_features)
  add_executable(tpsc_features_plugin_tests test_plugin.cpp)
  target_link_libraries(tpsc_features_plugin_tests PRIVATE tpsc_test_support)  # plugins.h
  target_link_libraries(tpsc_features_plugin_tests PRIVATE tpsc_framework tpsc_preprocess_core
    tpsc_synthetic_core tpsc_model_core
    tpsc_warnings GTest::gtest_main)
  add_dependencies(tpsc_features_plugin_tests tpsc_features)
  gtest_discover_tests(tpsc_features_plugin_tests TEST_PREFIX "features." DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins;OMP_NUM_THREADS=2")
endif()
