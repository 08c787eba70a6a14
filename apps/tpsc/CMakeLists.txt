# The `tpsc` command line. Every cmd_<name>.cpp registers one subcommand (command.h).
file(GLOB _tpsc_cmd_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
list(SORT _tpsc_cmd_sources)
# Helpers of several commands: running a pipeline in-process (compare, eval --corpus), the corpus
# evaluation (eval --corpus) and its metrics, the report page (report, run --report).
add_executable(tpsc main.cpp ${_tpsc_cmd_sources} run_util.cpp corpus_eval.cpp corpus_metrics.cpp
  report_page.cpp)
target_include_directories(tpsc PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tpsc PRIVATE tpsc_framework tpsc_warnings CLI11::CLI11 spdlog::spdlog
  fmt::fmt nlohmann_json::nlohmann_json yaml-cpp)
include(report/report.cmake)
target_compile_definitions(tpsc PRIVATE TPSC_VERSION="${PROJECT_VERSION}"
  TPSC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Commands of other areas (score, eval, bench, model) use these libraries when they exist.
foreach(_lib tpsc_model_core tpsc_eval_core)
  if(TARGET ${_lib})
    target_link_libraries(tpsc PRIVATE ${_lib})
  endif()
endforeach()
if(TARGET tpsc_sequence_core)
  target_link_libraries(tpsc PRIVATE tpsc_sequence_core)  # model fit, make-sequence, compare
endif()
# Any other library a command needs: from a plugins/ folder (added before apps/), write
#   set_property(GLOBAL APPEND PROPERTY TPSC_CLI_LIBRARIES tpsc_<name>_core)
get_property(_tpsc_cli_libs GLOBAL PROPERTY TPSC_CLI_LIBRARIES)
if(_tpsc_cli_libs)
  target_link_libraries(tpsc PRIVATE ${_tpsc_cli_libs})
endif()
target_link_libraries(tpsc PRIVATE tpsc_pcl)
install(TARGETS tpsc RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
