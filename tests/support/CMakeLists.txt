# Test support shared by several test folders: the analytic box-on-a-table scene (box_scene.h),
# the build's plugins loaded once per process (plugins.h) and per-process test files (files.h).
# Not a plugin's and not installed.
add_library(tpsc_test_support STATIC src/box_scene.cpp)
target_include_directories(tpsc_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tpsc_test_support PUBLIC tpsc_sdk PRIVATE Eigen3::Eigen tpsc_warnings)
