add_executable(tpsc_likelihood_tests test_likelihood.cpp test_field_identity.cpp test_color.cpp)
target_link_libraries(tpsc_likelihood_tests PRIVATE tpsc_test_support)  # box_scene.h
target_link_libraries(tpsc_likelihood_tests PRIVATE tpsc_likelihood_core tpsc_preprocess_core
  tpsc_warnings GTest::gtest_main)
gtest_discover_tests(tpsc_likelihood_tests TEST_PREFIX "likelihood." DISCOVERY_TIMEOUT 60)

# Through the host and the real plugin .so files.
if(TARGET tpsc_framework)
  add_executable(tpsc_likelihood_plugin_tests test_plugin.cpp)
  target_link_libraries(tpsc_likelihood_plugin_tests PRIVATE tpsc_test_support)  # box_scene.h, plugins.h
  target_link_libraries(tpsc_likelihood_plugin_tests PRIVATE tpsc_framework tpsc_preprocess_core
    tpsc_warnings GTest::gtest_main)
  add_dependencies(tpsc_likelihood_plugin_tests tpsc_likelihood tpsc_preprocess)
  gtest_discover_tests(tpsc_likelihood_plugin_tests TEST_PREFIX "likelihood."
    PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins" DISCOVERY_TIMEOUT 60)
endif()
