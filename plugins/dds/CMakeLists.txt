# tpsc_dds: ROS 2-compatible live streams over Cyclone DDS (docs/live.md): the source
# tpsc.dds.source.pointcloud, the sink tpsc.dds.sink.pose, and the publishers of `tpsc publish`. Skipped,
# with a message, where Cyclone DDS (cyclonedds-dev, idlc) is not installed.
find_package(CycloneDDS QUIET)
if(NOT CycloneDDS_FOUND OR NOT COMMAND idlc_generate)
  message(STATUS "tpsc_dds: Cyclone DDS not found (apt-get install cyclonedds-dev "
                 "cyclonedds-tools): the DDS plugins and `tpsc publish` are not built")
  return()
endif()
# The ROS 2 messages as C types; `final`, as rosidl's types are (plain XCDR1 on the wire).
idlc_generate(TARGET tpsc_ros2_msgs FILES ${CMAKE_CURRENT_SOURCE_DIR}/idl/ros2_msgs.idl
  DEFAULT_EXTENSIBILITY final)
add_library(tpsc_dds_core STATIC src/common.cpp src/cloud.cpp src/source.cpp src/sink.cpp
  src/tf.cpp)
target_include_directories(tpsc_dds_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(tpsc_dds_core PUBLIC tpsc_sdk PRIVATE tpsc_ros2_msgs CycloneDDS::ddsc
  yaml-cpp tpsc_warnings)
target_compile_definitions(tpsc_dds_core PUBLIC TPSC_HAVE_DDS=1)
set_target_properties(tpsc_dds_core PROPERTIES CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON POSITION_INDEPENDENT_CODE ON)
tpsc_add_plugin(tpsc_dds SOURCES src/plugin.cpp LIBRARIES tpsc_dds_core)
set_property(GLOBAL APPEND PROPERTY TPSC_CLI_LIBRARIES tpsc_dds_core)  # tpsc publish
