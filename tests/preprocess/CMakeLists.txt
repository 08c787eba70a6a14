add_executable(tpsc_preprocess_tests test_preprocess.cpp)
target_link_libraries(tpsc_preprocess_tests PRIVATE tpsc_test_support)  # box_scene.h
target_link_libraries(tpsc_preprocess_tests PRIVATE tpsc_preprocess_core tpsc_warnings
  GTest::gtest_main)
gtest_discover_tests(tpsc_preprocess_tests TEST_PREFIX "preprocess." DISCOVERY_TIMEOUT 60)

# The nodes through the host and the real plugin .so files (tpsc.preprocessor.crop's centre per frame, a
# shipped pipeline's frame 0).
if(TARGET tpsc_framework)
  add_executable(tpsc_preprocess_plugin_tests test_plugin.cpp)
  target_link_libraries(tpsc_preprocess_plugin_tests PRIVATE tpsc_test_support)  # plugins.h
  target_link_libraries(tpsc_preprocess_plugin_tests PRIVATE tpsc_framework tpsc_warnings
    GTest::gtest_main nlohmann_json::nlohmann_json)
  target_compile_definitions(tpsc_preprocess_plugin_tests PRIVATE
    TPSC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(tpsc_preprocess_plugin_tests tpsc_preprocess)
  gtest_discover_tests(tpsc_preprocess_plugin_tests TEST_PREFIX "preprocess."
    PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins" DISCOVERY_TIMEOUT 60)
endif()
