# Fault injection (docs/reliability.md): the tpsc_faults test plugin (never installed) in real
# pipelines with the real plugins through the real `tpsc`; crash-safe output (a run killed with
# SIGKILL); plugin trust (real temp dirs and chmod).
set(TPSC_FAULT_PLUGIN_DIR ${CMAKE_CURRENT_BINARY_DIR}/plugins)
tpsc_add_plugin(tpsc_faults SOURCES faults.cpp NO_INSTALL OUTPUT_DIR ${TPSC_FAULT_PLUGIN_DIR})

add_executable(tpsc_fault_tests test_faults.cpp test_crash_safe.cpp test_trust.cpp)
target_include_directories(tpsc_fault_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/framework)
target_link_libraries(tpsc_fault_tests PRIVATE tpsc_framework tpsc_warnings GTest::gtest_main
  nlohmann_json::nlohmann_json Boost::filesystem)
target_compile_definitions(tpsc_fault_tests PRIVATE
  TPSC_EXE="$<TARGET_FILE:tpsc>"
  TPSC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  TPSC_BUILD_PLUGIN_DIR="${TPSC_BUILD_PLUGIN_DIR}"
  TPSC_TEST_PLUGIN_DIR="${TPSC_FAULT_PLUGIN_DIR}"
  TPSC_FAULT_PLUGIN_FILE="$<TARGET_FILE:tpsc_faults>"
  TPSC_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_dependencies(tpsc_fault_tests tpsc tpsc_faults tpsc_basic tpsc_synthetic tpsc_preprocess
  tpsc_filter tpsc_likelihood tpsc_evaluation tpsc_primitives tpsc_constraints)
gtest_discover_tests(tpsc_fault_tests TEST_PREFIX "faults." DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${TPSC_BUILD_PLUGIN_DIR};OMP_NUM_THREADS=2")
