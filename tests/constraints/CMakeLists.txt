# Constraint solver and association: pure unit tests of tpsc_constraints_core.
add_executable(tpsc_constraints_tests test_solver.cpp test_association.cpp)
target_link_libraries(tpsc_constraints_tests PRIVATE tpsc_constraints_core GTest::gtest_main
                      tpsc_warnings)
gtest_discover_tests(tpsc_constraints_tests
  PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins")

# The plugins through the framework, and the constraint pipelines end to end.
if(TARGET tpsc_framework)
  add_executable(tpsc_psc_pipeline_tests test_psc_pipelines.cpp)
  target_link_libraries(tpsc_psc_pipeline_tests PRIVATE tpsc_framework GTest::gtest_main
    tpsc_warnings nlohmann_json::nlohmann_json Boost::filesystem)
  target_compile_definitions(tpsc_psc_pipeline_tests PRIVATE
    TPSC_SOURCE_DIR="${PROJECT_SOURCE_DIR}" TPSC_BUILD_PLUGIN_DIR="${TPSC_BUILD_PLUGIN_DIR}")
  foreach(_p tpsc_primitives tpsc_constraints tpsc_filter tpsc_evaluation tpsc_synthetic
          tpsc_preprocess tpsc_likelihood)
    if(TARGET ${_p})
      add_dependencies(tpsc_psc_pipeline_tests ${_p})
    endif()
  endforeach()
  gtest_discover_tests(tpsc_psc_pipeline_tests DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins;OMP_NUM_THREADS=2"
    TIMEOUT 600)
endif()
