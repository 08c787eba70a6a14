# tpsc.source.synthetic: the built-in tabletop scene. The core (ray casting, noise, trajectory, scene,
# writer) is a static library that the tests and other tools link.
add_library(tpsc_synthetic_core STATIC
  src/render.cpp
  src/scene.cpp
  src/writer.cpp)
target_include_directories(tpsc_synthetic_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tpsc_synthetic_core PUBLIC tpsc_sdk tpsc_model_core OpenMP::OpenMP_CXX
  PRIVATE tpsc_pcl tpsc_warnings)
set_target_properties(tpsc_synthetic_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

tpsc_add_plugin(tpsc_synthetic SOURCES src/plugin.cpp LIBRARIES tpsc_synthetic_core)
