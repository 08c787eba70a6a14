# Live over Cyclone DDS (docs/live.md): the plugins with real participants in-process
# (live.dds.*), and the multi-process loopback runs (live.loopback_*: three `tpsc publish`
# cameras and `tpsc run pipelines/live.yaml`, in a network namespace where possible).
if(NOT TARGET tpsc_dds)
  message(STATUS "tests/live: no tpsc_dds (Cyclone DDS not found): live tests skipped")
  return()
endif()
set(_live_tmp ${CMAKE_CURRENT_BINARY_DIR}/tmp)
file(MAKE_DIRECTORY ${_live_tmp})
add_executable(tpsc_live_tests test_dds.cpp)
# tpsc_ros2_msgs and ddsc: the tests' own readers and writers (plain Cyclone C API); the imported
# target is scoped to the directory that finds the package.
find_package(CycloneDDS REQUIRED)
target_link_libraries(tpsc_live_tests PRIVATE tpsc_dds_core tpsc_ros2_msgs CycloneDDS::ddsc
  tpsc_framework tpsc_warnings GTest::gtest_main)
target_compile_definitions(tpsc_live_tests PRIVATE
  TPSC_EXE="$<TARGET_FILE:tpsc>"
  TPSC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  TPSC_BUILD_PLUGIN_DIR="${TPSC_BUILD_PLUGIN_DIR}"
  TPSC_TEST_TMP="${_live_tmp}")
add_dependencies(tpsc_live_tests tpsc tpsc_dds tpsc_model tpsc_preprocess tpsc_filter)
gtest_discover_tests(tpsc_live_tests TEST_PREFIX "live." DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${TPSC_BUILD_PLUGIN_DIR}" RUN_SERIAL TRUE)

# Not a test: the loopback transport numbers of docs/live.md.
add_executable(tpsc_live_bench bench_transport.cpp)
target_link_libraries(tpsc_live_bench PRIVATE tpsc_dds_core tpsc_framework tpsc_warnings)
target_compile_definitions(tpsc_live_bench PRIVATE
  TPSC_BUILD_PLUGIN_DIR="${TPSC_BUILD_PLUGIN_DIR}")
add_dependencies(tpsc_live_bench tpsc_dds)

find_program(_live_jq jq)
find_package(Python3 COMPONENTS Interpreter QUIET)
if(NOT _live_jq OR NOT Python3_Interpreter_FOUND)
  message(STATUS "tests/live: jq or python3 missing: the multi-process loopback tests are skipped")
  return()
endif()
foreach(_mode accuracy restart)
  add_test(NAME live.loopback_${_mode}
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/live_loopback.sh $<TARGET_FILE:tpsc>
      ${PROJECT_SOURCE_DIR} ${_live_tmp}/${_mode} ${_mode})
  # Alone: four processes and real-time pacing on a 2-core machine.
  set_tests_properties(live.loopback_${_mode} PROPERTIES
    ENVIRONMENT "TPSC_PLUGIN_PATH=${TPSC_BUILD_PLUGIN_DIR}" SKIP_RETURN_CODE 77
    RUN_SERIAL TRUE TIMEOUT 180)
endforeach()
