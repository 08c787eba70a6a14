# Preprocessing (method.md §8): core library + plugin tpsc_preprocess.
add_library(tpsc_preprocess_core STATIC src/preprocess.cpp src/pcl_ops.cpp src/occlusion.cpp)
target_include_directories(tpsc_preprocess_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tpsc_preprocess_core PUBLIC tpsc_sdk OpenMP::OpenMP_CXX
  PRIVATE tpsc_pcl tpsc_warnings)
target_compile_options(tpsc_preprocess_core PRIVATE -O3)

tpsc_add_plugin(tpsc_preprocess SOURCES src/plugin.cpp LIBRARIES tpsc_preprocess_core)
