# Tests on real recordings (../shared/data/real beside the checkout); they skip when it is absent.
set(_realdata_dir ${CMAKE_SOURCE_DIR}/../shared/data/real)
add_executable(tpsc_realdata_tests test_sequence.cpp test_fit.cpp test_builder.cpp)
target_compile_definitions(tpsc_realdata_tests PRIVATE TPSC_REALDATA_DIR="${_realdata_dir}")
target_link_libraries(tpsc_realdata_tests PRIVATE tpsc_sequence_core tpsc_pcl GTest::gtest_main tpsc_warnings)
gtest_discover_tests(tpsc_realdata_tests
  PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins")
