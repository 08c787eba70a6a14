# `tpsc report` and `tpsc run --report`: the scene recorder's decimation, the command's errors, and
# the page of a real synthetic run loaded in headless Chromium (skipped when Chromium or node is
# missing; scripts/tpsc-setup.sh test installs Chromium).
add_executable(tpsc_scene_recorder_tests test_scene_recorder.cpp)
target_link_libraries(tpsc_scene_recorder_tests PRIVATE tpsc_scene_recorder_core GTest::gtest_main
  nlohmann_json::nlohmann_json tpsc_warnings)
gtest_discover_tests(tpsc_scene_recorder_tests)

if(TARGET tpsc)
  set(_work ${CMAKE_CURRENT_BINARY_DIR}/work)
  set(_env "TPSC_PLUGIN_PATH=${CMAKE_BINARY_DIR}/plugins;OMP_NUM_THREADS=2")
  macro(_report_test name mode)
    add_test(NAME report.${name}
      COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/report_test.sh ${mode} $<TARGET_FILE:tpsc>
              ${PROJECT_SOURCE_DIR} ${_work})
    set_tests_properties(report.${name} PROPERTIES ENVIRONMENT "${_env}" TIMEOUT 300
      SKIP_RETURN_CODE 77)
  endmacro()
  _report_test(errors_are_one_line_exit_2 errors)
  _report_test(run_report_writes_a_small_page run)
  _report_test(page_in_chromium_draws_and_the_slider_moves_the_3d_view chromium)
  _report_test(page_without_threejs_says_so_and_loads without-three)
  _report_test(partial_run_dir_gives_a_page_with_notes partial)
  set_tests_properties(report.run_report_writes_a_small_page PROPERTIES FIXTURES_SETUP report_run)
  set_tests_properties(report.page_in_chromium_draws_and_the_slider_moves_the_3d_view
    report.page_without_threejs_says_so_and_loads report.partial_run_dir_gives_a_page_with_notes
    PROPERTIES FIXTURES_REQUIRED report_run)
endif()
