# Framework tests: schema/graph/scheduler units (linking tpsc_framework), the loader against real
# broken plugin .so fixtures, the bad-pipeline corpus through the real `tpsc validate`, end-to-end
# runs, the installed-SDK example, and the generated YAML reference.
set(_fx ${CMAKE_CURRENT_SOURCE_DIR}/fixtures)
set(TPSC_BAD_PLUGIN_DIR ${CMAKE_CURRENT_BINARY_DIR}/bad_plugins)
set(TPSC_TEST_PLUGIN_DIR ${CMAKE_CURRENT_BINARY_DIR}/test_plugins)

# Broken (and one good) plugins side by side. Files load in name order: a_good before dup.
tpsc_add_plugin(tpsc_fixture_a_good SOURCES ${_fx}/good.cpp NO_INSTALL OUTPUT_DIR ${TPSC_BAD_PLUGIN_DIR})
tpsc_add_plugin(tpsc_fixture_dup SOURCES ${_fx}/dup.cpp NO_INSTALL OUTPUT_DIR ${TPSC_BAD_PLUGIN_DIR})
tpsc_add_plugin(tpsc_fixture_throws SOURCES ${_fx}/throws.cpp NO_INSTALL OUTPUT_DIR ${TPSC_BAD_PLUGIN_DIR})
tpsc_add_plugin(tpsc_fixture_noentry SOURCES ${_fx}/noentry.cpp NO_INSTALL OUTPUT_DIR ${TPSC_BAD_PLUGIN_DIR})
foreach(_v WRONG_ABI FINGERPRINT CUDA_FLAG EMPTY_NAME EMPTY_VERSION)
  string(TOLOWER ${_v} _l)
  tpsc_add_plugin(tpsc_fixture_${_l} SOURCES ${_fx}/manual.cpp NO_INSTALL OUTPUT_DIR ${TPSC_BAD_PLUGIN_DIR})
  set(_name "fixture_${_l}")
  if(_v STREQUAL "EMPTY_NAME")
    set(_name "")
  endif()
  target_compile_definitions(tpsc_fixture_${_l} PRIVATE FIXTURE_${_v} FIXTURE_NAME="${_name}"
    FIXTURE_TYPE="fixture.${_l}")
endforeach()
# A valid plugin whose file name does not match tpsc_*.so: must not be scanned.
tpsc_add_plugin(other_fixture SOURCES ${_fx}/manual.cpp NO_INSTALL OUTPUT_DIR ${TPSC_BAD_PLUGIN_DIR})
target_compile_definitions(other_fixture PRIVATE FIXTURE_NAME="other" FIXTURE_TYPE="fixture.other")
set(_bad_plugins tpsc_fixture_a_good tpsc_fixture_dup tpsc_fixture_throws tpsc_fixture_noentry
  tpsc_fixture_wrong_abi tpsc_fixture_fingerprint tpsc_fixture_cuda_flag tpsc_fixture_empty_name
  tpsc_fixture_empty_version other_fixture)

tpsc_add_plugin(tpsc_fixture_nodes SOURCES ${_fx}/nodes.cpp NO_INSTALL OUTPUT_DIR ${TPSC_TEST_PLUGIN_DIR})

add_executable(tpsc_framework_tests test_schema.cpp test_loader.cpp test_scheduler.cpp test_cli.cpp
  test_host_services.cpp test_stream_stats.cpp)
target_include_directories(tpsc_framework_tests PRIVATE ${PROJECT_SOURCE_DIR}/framework/src)
target_link_libraries(tpsc_framework_tests PRIVATE tpsc_framework tpsc_warnings GTest::gtest_main
  yaml-cpp nlohmann_json::nlohmann_json Boost::filesystem)
target_compile_definitions(tpsc_framework_tests PRIVATE
  TPSC_EXE="$<TARGET_FILE:tpsc>"
  TPSC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  TPSC_BUILD_PLUGIN_DIR="${TPSC_BUILD_PLUGIN_DIR}"
  TPSC_BAD_PLUGIN_DIR="${TPSC_BAD_PLUGIN_DIR}"
  TPSC_TEST_PLUGIN_DIR="${TPSC_TEST_PLUGIN_DIR}"
  TPSC_BAD_PIPELINE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/bad"
  TPSC_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_dependencies(tpsc_framework_tests tpsc tpsc_basic tpsc_fixture_nodes ${_bad_plugins})
gtest_discover_tests(tpsc_framework_tests TEST_PREFIX "framework." DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${TPSC_BUILD_PLUGIN_DIR}")

# docs/yaml-reference.md must match `tpsc inspect --markdown` (sections of types this build does
# not have, e.g. CUDA ones without nvcc, are skipped).
add_test(NAME framework.yaml_reference_up_to_date
  COMMAND ${CMAKE_COMMAND} -DTPSC=$<TARGET_FILE:tpsc> -DDOC=${PROJECT_SOURCE_DIR}/docs/yaml-reference.md
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/yaml-reference.generated.md
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_reference.cmake)

# The third-party example built against the installed tree (examples/third_party_plugin).
add_test(NAME framework.example_third_party_plugin_builds_and_loads
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DWORK=${CMAKE_CURRENT_BINARY_DIR}/example_test -DGENERATOR=${CMAKE_GENERATOR}
          -DCXX=${CMAKE_CXX_COMPILER}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_example.cmake)
set_tests_properties(framework.example_third_party_plugin_builds_and_loads PROPERTIES TIMEOUT 900
  RUN_SERIAL TRUE)

# Prefetch on a real pipeline (only3d: synthetic, preprocess, filter, likelihood, evaluation).
add_executable(tpsc_prefetch_pipeline_tests test_prefetch_pipeline.cpp)
target_link_libraries(tpsc_prefetch_pipeline_tests PRIVATE tpsc_framework tpsc_warnings
  GTest::gtest_main nlohmann_json::nlohmann_json Boost::filesystem)
target_compile_definitions(tpsc_prefetch_pipeline_tests PRIVATE
  TPSC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  TPSC_BUILD_PLUGIN_DIR="${TPSC_BUILD_PLUGIN_DIR}"
  TPSC_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_dependencies(tpsc_prefetch_pipeline_tests tpsc_synthetic tpsc_preprocess tpsc_filter
  tpsc_likelihood tpsc_evaluation)
gtest_discover_tests(tpsc_prefetch_pipeline_tests TEST_PREFIX "framework." DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${TPSC_BUILD_PLUGIN_DIR}")

# Parallel branches on real pipelines (multi_object, tpsc: every plugin of their chains).
add_executable(tpsc_parallel_pipeline_tests test_parallel_pipeline.cpp)
target_link_libraries(tpsc_parallel_pipeline_tests PRIVATE tpsc_framework tpsc_warnings
  GTest::gtest_main nlohmann_json::nlohmann_json Boost::filesystem)
target_compile_definitions(tpsc_parallel_pipeline_tests PRIVATE
  TPSC_EXE="$<TARGET_FILE:tpsc>"
  TPSC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  TPSC_BUILD_PLUGIN_DIR="${TPSC_BUILD_PLUGIN_DIR}"
  TPSC_TEST_PLUGIN_DIR="${TPSC_BUILD_PLUGIN_DIR}"
  TPSC_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_dependencies(tpsc_parallel_pipeline_tests tpsc tpsc_synthetic tpsc_preprocess tpsc_filter
  tpsc_likelihood tpsc_evaluation tpsc_primitives tpsc_constraints)
gtest_discover_tests(tpsc_parallel_pipeline_tests TEST_PREFIX "framework." DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${TPSC_BUILD_PLUGIN_DIR}")

# The source's stamps through the real pipelines (pcd_sequence: a 10 Hz recording; only3d: the
# synthetic source at rate_hz 10), prefetch off and on.
add_executable(tpsc_stamp_tests test_stamps.cpp)
target_link_libraries(tpsc_stamp_tests PRIVATE tpsc_framework tpsc_warnings GTest::gtest_main
  Boost::filesystem)
target_compile_definitions(tpsc_stamp_tests PRIVATE
  TPSC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  TPSC_BUILD_PLUGIN_DIR="${TPSC_BUILD_PLUGIN_DIR}"
  TPSC_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_dependencies(tpsc_stamp_tests tpsc_synthetic tpsc_sequence tpsc_model tpsc_preprocess
  tpsc_primitives tpsc_constraints tpsc_filter tpsc_likelihood tpsc_evaluation)
gtest_discover_tests(tpsc_stamp_tests TEST_PREFIX "framework." DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${TPSC_BUILD_PLUGIN_DIR}")

# Every component type of the build's plugins: reference example, defaults, empty and NaN clouds.
add_executable(tpsc_conformance_tests test_conformance.cpp)
target_link_libraries(tpsc_conformance_tests PRIVATE tpsc_framework tpsc_warnings GTest::gtest_main
  yaml-cpp)
target_compile_definitions(tpsc_conformance_tests PRIVATE
  TPSC_BUILD_PLUGIN_DIR="${TPSC_BUILD_PLUGIN_DIR}")
get_property(_build_plugins GLOBAL PROPERTY TPSC_BUILD_PLUGIN_TARGETS)
add_dependencies(tpsc_conformance_tests ${_build_plugins})
gtest_discover_tests(tpsc_conformance_tests TEST_PREFIX "framework." DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${TPSC_BUILD_PLUGIN_DIR}")

# The `tpsc` executable loads no OpenMP before main (it sets OMP_WAIT_POLICY first and then loads
# libtpsc_cli.so, apps/tpsc/CMakeLists.txt): nothing in its ldd closure is libgomp.
add_test(NAME framework.cli_executable_links_no_openmp
  COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:tpsc> -P ${CMAKE_CURRENT_SOURCE_DIR}/check_no_openmp.cmake)
