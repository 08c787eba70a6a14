# Constraint solver and association: pure unit tests of tpsc_constraints_core.
add_executable(tpsc_constraints_tests test_solver.cpp test_association.cpp)
target_link_libraries(tpsc_constraints_tests PRIVATE tpsc_constraints_core GTest::gtest_main
                      tpsc_warnings)
gtest_discover_tests(tpsc_constraints_tests
  PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins")
