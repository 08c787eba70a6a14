# The `tpsc` command line, in two parts:
# - libtpsc_cli.so (target tpsc_cli): global options, exit codes and every subcommand (each
#   cmd_<name>.cpp registers one, command.h), with the framework and the plugin cores they use;
# - the `tpsc` executable (main.cpp): sets the process environment the host owns (OpenMP's wait
#   policy) and then loads libtpsc_cli.so. It links nothing that loads OpenMP (PCL, the cores),
#   so the environment is set before libgomp reads it; no re-exec (docs/architecture.md).
file(GLOB _tpsc_cmd_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
list(SORT _tpsc_cmd_sources)
# Helpers of several commands: running a pipeline in-process (compare, eval --corpus), the corpus
# evaluation (eval --corpus) and its metrics, the report page (report, run --report).
add_library(tpsc_cli MODULE cli_main.cpp ${_tpsc_cmd_sources} run_util.cpp corpus_eval.cpp
  corpus_metrics.cpp report_page.cpp)
target_include_directories(tpsc_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tpsc_cli PRIVATE tpsc_framework tpsc_warnings CLI11::CLI11 spdlog::spdlog
  fmt::fmt nlohmann_json::nlohmann_json yaml-cpp)
include(report/report.cmake)
target_compile_definitions(tpsc_cli PRIVATE TPSC_VERSION="${PROJECT_VERSION}"
  TPSC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Commands of other areas (score, eval, bench, model) use these libraries when they exist.
foreach(_lib tpsc_model_core tpsc_eval_core)
  if(TARGET ${_lib})
    target_link_libraries(tpsc_cli PRIVATE ${_lib})
  endif()
endforeach()
if(TARGET tpsc_sequence_core)
  target_link_libraries(tpsc_cli PRIVATE tpsc_sequence_core)  # model fit, make-sequence, compare
endif()
# Any other library a command needs: from a plugins/ folder (added before apps/), write
#   set_property(GLOBAL APPEND PROPERTY TPSC_CLI_LIBRARIES tpsc_<name>_core)
get_property(_tpsc_cli_libs GLOBAL PROPERTY TPSC_CLI_LIBRARIES)
if(_tpsc_cli_libs)
  target_link_libraries(tpsc_cli PRIVATE ${_tpsc_cli_libs})
endif()
target_link_libraries(tpsc_cli PRIVATE tpsc_pcl)

add_executable(tpsc main.cpp)
target_include_directories(tpsc PRIVATE ${PROJECT_SOURCE_DIR}/framework/include)
target_link_libraries(tpsc PRIVATE tpsc_warnings ${CMAKE_DL_LIBS})
target_compile_definitions(tpsc PRIVATE
  TPSC_REL_CLI_LIBRARY="../${CMAKE_INSTALL_LIBDIR}/tpsc/libtpsc_cli.so")
add_dependencies(tpsc tpsc_cli)  # whoever builds or runs `tpsc` gets its command line too
install(TARGETS tpsc RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS tpsc_cli LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/tpsc)
