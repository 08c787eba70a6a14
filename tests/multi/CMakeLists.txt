# Several objects at once (docs/multi-object.md): pipelines/multi_object.yaml end to end with the
# real plugins, each object held to its single-object run, and the CLI's errors for bad objects.
if(TARGET tpsc_framework AND TARGET tpsc)
  add_executable(tpsc_multi_object_tests test_multi_object.cpp)
  target_link_libraries(tpsc_multi_object_tests PRIVATE tpsc_framework tpsc_test_support tpsc_warnings
    GTest::gtest_main nlohmann_json::nlohmann_json Boost::filesystem)
  target_compile_definitions(tpsc_multi_object_tests PRIVATE
    TPSC_EXE="$<TARGET_FILE:tpsc>"
    TPSC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    TPSC_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
  add_dependencies(tpsc_multi_object_tests tpsc)
  foreach(_p tpsc_synthetic tpsc_preprocess tpsc_primitives tpsc_constraints tpsc_filter
          tpsc_likelihood tpsc_evaluation)
    if(TARGET ${_p})
      add_dependencies(tpsc_multi_object_tests ${_p})
    endif()
  endforeach()
  gtest_discover_tests(tpsc_multi_object_tests TEST_PREFIX "multi." DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins;OMP_NUM_THREADS=2"
    TIMEOUT 600)
endif()
