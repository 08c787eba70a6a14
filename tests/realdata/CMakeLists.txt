# Tests on real recordings (tests/data/real); they skip when it is absent.
set(_realdata_dir ${CMAKE_SOURCE_DIR}/tests/data/real)
set(_realdata_sources test_sequence.cpp test_fit.cpp test_builder.cpp test_corpus.cpp)
set(_realdata_libs tpsc_sequence_core tpsc_pcl GTest::gtest_main tpsc_warnings)
# Through the host: the plugins, the model library and the shipped pipelines.
if(TARGET tpsc_framework AND TARGET tpsc_model_core)
  list(APPEND _realdata_sources test_pipeline.cpp)
  list(APPEND _realdata_libs tpsc_framework tpsc_model_core nlohmann_json::nlohmann_json)
endif()
add_executable(tpsc_realdata_tests ${_realdata_sources})
target_compile_definitions(tpsc_realdata_tests PRIVATE TPSC_REALDATA_DIR="${_realdata_dir}"
  TPSC_SOURCE_DIR="${CMAKE_SOURCE_DIR}" TPSC_EXE="$<TARGET_FILE:tpsc>")
add_dependencies(tpsc_realdata_tests tpsc)
target_link_libraries(tpsc_realdata_tests PRIVATE ${_realdata_libs})
foreach(_p tpsc_sequence tpsc_pcl_tracker tpsc_model tpsc_preprocess tpsc_primitives
        tpsc_constraints tpsc_filter tpsc_likelihood tpsc_evaluation tpsc_detection)
  if(TARGET ${_p})
    add_dependencies(tpsc_realdata_tests ${_p})
  endif()
endforeach()
gtest_discover_tests(tpsc_realdata_tests DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins" TIMEOUT 600)
