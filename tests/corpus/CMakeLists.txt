# `tpsc eval --corpus` (apps/tpsc/corpus_eval.cpp): its metrics on hand-made runs, and the real
# command on the CI slice tests/corpus/ci.yaml with TPSC and PCL's tracker (skips without the
# real data in tests/data/real).
if(NOT TARGET tpsc OR NOT TARGET tpsc_sequence_core)
  return()
endif()
add_executable(tpsc_corpus_tests test_corpus_metrics.cpp test_corpus_eval.cpp
  test_corpus_pipelines.cpp ${PROJECT_SOURCE_DIR}/apps/tpsc/corpus_metrics.cpp)
target_include_directories(tpsc_corpus_tests PRIVATE ${PROJECT_SOURCE_DIR}/apps/tpsc)
target_compile_definitions(tpsc_corpus_tests PRIVATE
  TPSC_REALDATA_DIR="${CMAKE_SOURCE_DIR}/tests/data/real"
  TPSC_SOURCE_DIR="${PROJECT_SOURCE_DIR}" TPSC_BINARY="$<TARGET_FILE:tpsc>")
target_link_libraries(tpsc_corpus_tests PRIVATE tpsc_sequence_core nlohmann_json::nlohmann_json
  yaml-cpp GTest::gtest_main tpsc_warnings)
# The command loads the plugins of both trackers' pipelines.
add_dependencies(tpsc_corpus_tests tpsc)
foreach(_p tpsc_sequence tpsc_pcl_tracker tpsc_model tpsc_preprocess tpsc_primitives
        tpsc_constraints tpsc_filter tpsc_likelihood tpsc_evaluation tpsc_synthetic)
  if(TARGET ${_p})
    add_dependencies(tpsc_corpus_tests ${_p})
  endif()
endforeach()
gtest_discover_tests(tpsc_corpus_tests DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins" TIMEOUT 300)
