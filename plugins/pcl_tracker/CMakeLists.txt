# tpsc.filter.pcl_tracker: PCL's KLD-adaptive particle filter tracker with tpsc.filter.particle's ports.
add_library(tpsc_pcl_tracker_core STATIC src/pcl_tracker.cpp)
target_include_directories(tpsc_pcl_tracker_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tpsc_pcl_tracker_core PUBLIC tpsc_sdk PRIVATE tpsc_pcl OpenMP::OpenMP_CXX
  tpsc_warnings)

# tpsc_filter_core (static) for the shared start-pose parameters of filter nodes.
tpsc_add_plugin(tpsc_pcl_tracker SOURCES src/plugin.cpp LIBRARIES tpsc_pcl_tracker_core tpsc_filter_core)
