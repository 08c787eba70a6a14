# Local-feature global pose detection (docs/detection.md, "Local features"): core library +
# plugin tpsc_features (component tpsc.pose_detector.features). Ranking: tpsc_detection_core.
# PCL's registration module (SampleConsensusPrerejective) is not among the components the top
# level asks for.
find_library(TPSC_PCL_REGISTRATION_LIBRARY pcl_registration HINTS ${PCL_LIBRARY_DIRS} REQUIRED)
add_library(tpsc_features_core STATIC src/features.cpp)
target_include_directories(tpsc_features_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tpsc_features_core PUBLIC tpsc_sdk
  PRIVATE tpsc_preprocess_core tpsc_pcl ${TPSC_PCL_REGISTRATION_LIBRARY} OpenMP::OpenMP_CXX
  tpsc_warnings)
# -Wno-array-bounds: GCC 12's false positive on Eigen's unaligned SSE loads of Vector3f, raised
# where PCL's registration templates (Umeyama) are instantiated in this library.
target_compile_options(tpsc_features_core PRIVATE -O3 -Wno-array-bounds)

if(TARGET tpsc_detection_core)
  add_library(tpsc_features_detector STATIC src/detector.cpp)
  target_include_directories(tpsc_features_detector PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(tpsc_features_detector PUBLIC tpsc_sdk tpsc_features_core
    tpsc_detection_core PRIVATE tpsc_warnings)
  tpsc_add_plugin(tpsc_features SOURCES src/plugin.cpp LIBRARIES tpsc_features_detector)
endif()
