# tpsc_add_plugin(<target> SOURCES ... [LIBRARIES ...] [NO_INSTALL])
# Builds a pure plugin: a MODULE library with hidden symbols (only the entry point is exported),
# linked against the SDK only (plus what it names), placed where the host looks for plugins.
# Works in the tpsc tree and, after find_package(tpsc), in third-party projects.
function(tpsc_add_plugin target)
  cmake_parse_arguments(ARG "NO_INSTALL" "OUTPUT_DIR" "SOURCES;LIBRARIES" ${ARGN})
  add_library(${target} MODULE ${ARG_SOURCES})
  if(TARGET tpsc_sdk)
    target_link_libraries(${target} PRIVATE tpsc_sdk)
  else()
    target_link_libraries(${target} PRIVATE tpsc::sdk)
  endif()
  if(TARGET tpsc_warnings)
    target_link_libraries(${target} PRIVATE tpsc_warnings)
  endif()
  target_link_libraries(${target} PRIVATE ${ARG_LIBRARIES})
  set_target_properties(${target} PROPERTIES
    PREFIX "" # tpsc_<name>.so
    CXX_VISIBILITY_PRESET hidden
    CUDA_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON)
  target_link_options(${target} PRIVATE "LINKER:--no-undefined")
  if(ARG_OUTPUT_DIR)
    set_target_properties(${target} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${ARG_OUTPUT_DIR})
  elseif(DEFINED TPSC_BUILD_PLUGIN_DIR)
    set_target_properties(${target} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${TPSC_BUILD_PLUGIN_DIR})
    # Tests over every plugin of the build (tests/framework/test_conformance.cpp) depend on these.
    set_property(GLOBAL APPEND PROPERTY TPSC_BUILD_PLUGIN_TARGETS ${target})
  endif()
  if(NOT ARG_NO_INSTALL)
    if(DEFINED TPSC_INSTALL_PLUGIN_DIR)
      install(TARGETS ${target} LIBRARY DESTINATION ${TPSC_INSTALL_PLUGIN_DIR})
    elseif(DEFINED TPSC_PLUGIN_INSTALL_DIR)
      install(TARGETS ${target} LIBRARY DESTINATION ${TPSC_PLUGIN_INSTALL_DIR})
    endif()
  endif()
endfunction()
