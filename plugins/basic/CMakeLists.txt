# tpsc_basic: the framework's own plugin: a synthetic source, a box pass-through and a PCD writer.
add_library(tpsc_basic_core STATIC basic.cpp)
target_include_directories(tpsc_basic_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tpsc_basic_core PUBLIC tpsc_sdk PRIVATE tpsc_pcl tpsc_warnings)
set_target_properties(tpsc_basic_core PROPERTIES CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
tpsc_add_plugin(tpsc_basic SOURCES plugin.cpp LIBRARIES tpsc_basic_core)
