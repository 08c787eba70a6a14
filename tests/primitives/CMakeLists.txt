# Primitive detection: synthetic checks and real Kinect scenes (tests/data/real beside the
# checkout; the real-data tests skip when it is absent).
add_executable(tpsc_primitives_tests test_detector.cpp)
target_compile_definitions(tpsc_primitives_tests PRIVATE
  TPSC_REALDATA_DIR="${CMAKE_SOURCE_DIR}/tests/data/real")
target_link_libraries(tpsc_primitives_tests PRIVATE tpsc_primitives_core tpsc_pcl
                      GTest::gtest_main tpsc_warnings)
gtest_discover_tests(tpsc_primitives_tests DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins")

# The node through the host and the real plugin .so (its region from the model's sphere).
if(TARGET tpsc_framework)
  add_executable(tpsc_primitives_plugin_tests test_detector_plugin.cpp)
  target_link_libraries(tpsc_primitives_plugin_tests PRIVATE tpsc_test_support)  # plugins.h
  target_link_libraries(tpsc_primitives_plugin_tests PRIVATE tpsc_framework tpsc_warnings
    GTest::gtest_main)
  add_dependencies(tpsc_primitives_plugin_tests tpsc_primitives)
  gtest_discover_tests(tpsc_primitives_plugin_tests DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins")
endif()
