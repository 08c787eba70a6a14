# Object model tests: YAML parsing and errors, shorthands, sampling, symmetry, lookup, the node.
add_executable(tpsc_model_tests test_model.cpp)
target_link_libraries(tpsc_model_tests PRIVATE tpsc_model_core tpsc_warnings GTest::gtest_main
  ${CMAKE_DL_LIBS})
target_compile_definitions(tpsc_model_tests PRIVATE
  TPSC_TEST_PLUGIN_DIR="${CMAKE_BINARY_DIR}/plugins"
  TPSC_TEST_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
if(TARGET tpsc_model)
  add_dependencies(tpsc_model_tests tpsc_model)
endif()
gtest_discover_tests(tpsc_model_tests
  PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins")

# The PLY / OBJ / STL readers, checked against PCL's PLY reader on the files PCL writes.
add_executable(tpsc_mesh_format_tests test_mesh_formats.cpp)
target_link_libraries(tpsc_mesh_format_tests PRIVATE tpsc_model_core tpsc_pcl tpsc_warnings
  GTest::gtest_main)
gtest_discover_tests(tpsc_mesh_format_tests)
