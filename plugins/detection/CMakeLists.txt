# Global pose detection (docs/detection.md): tpsc_detection_core (the shared hypothesis verifier,
# the primitive-matching detector; other detector plugins link it) + plugin tpsc_detection.
add_library(tpsc_detection_core STATIC src/verify.cpp src/primitive_matcher.cpp)
target_include_directories(tpsc_detection_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tpsc_detection_core PUBLIC tpsc_sdk PRIVATE tpsc_primitives_core Eigen3::Eigen OpenMP::OpenMP_CXX tpsc_warnings)
target_compile_options(tpsc_detection_core PRIVATE -O3 -fno-math-errno)
set_target_properties(tpsc_detection_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
tpsc_add_plugin(tpsc_detection SOURCES src/plugin.cpp LIBRARIES tpsc_detection_core)
