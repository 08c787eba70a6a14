# Scoring math (tpsc_eval_core) and, with the framework, the filter/sink plugins end to end.
add_executable(tpsc_eval_tests test_score.cpp)
target_link_libraries(tpsc_eval_tests PRIVATE tpsc_eval_core GTest::gtest_main
  nlohmann_json::nlohmann_json tpsc_warnings)
gtest_discover_tests(tpsc_eval_tests
  PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins")

if(TARGET tpsc_framework)
  set(_eval_fixture_dir ${CMAKE_CURRENT_BINARY_DIR}/fixture_plugins)
  tpsc_add_plugin(tpsc_test_thrower SOURCES fixtures/thrower.cpp NO_INSTALL
                  OUTPUT_DIR ${_eval_fixture_dir})
  add_executable(tpsc_pipeline_tests test_pipelines.cpp)
  target_link_libraries(tpsc_pipeline_tests PRIVATE tpsc_filter_core tpsc_framework tpsc_test_support
    GTest::gtest_main tpsc_warnings nlohmann_json::nlohmann_json Boost::filesystem)
  target_compile_definitions(tpsc_pipeline_tests PRIVATE
    TPSC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    TPSC_BUILD_PLUGIN_DIR="${TPSC_BUILD_PLUGIN_DIR}"
    TPSC_TEST_FIXTURE_DIR="${_eval_fixture_dir}")
  # The plugins the tests load at run time.
  foreach(_p tpsc_test_thrower tpsc_filter tpsc_evaluation tpsc_synthetic tpsc_preprocess
          tpsc_likelihood)
    if(TARGET ${_p})
      add_dependencies(tpsc_pipeline_tests ${_p})
    endif()
  endforeach()
  gtest_discover_tests(tpsc_pipeline_tests DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins;OMP_NUM_THREADS=2"
    TIMEOUT 300)
endif()
