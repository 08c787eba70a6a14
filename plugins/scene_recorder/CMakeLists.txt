# tpsc_scene_recorder: a sink that keeps a small decimated scene cloud per frame, the model's points
# and the poses, for the 3-D view of `tpsc report` (docs/report.md).
add_library(tpsc_scene_recorder_core STATIC recorder.cpp)
target_include_directories(tpsc_scene_recorder_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tpsc_scene_recorder_core PUBLIC tpsc_sdk PRIVATE nlohmann_json::nlohmann_json tpsc_warnings)
set_target_properties(tpsc_scene_recorder_core PROPERTIES CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
tpsc_add_plugin(tpsc_scene_recorder SOURCES plugin.cpp LIBRARIES tpsc_scene_recorder_core)
