# Scene primitive detection (method.md §3): core library + plugin tpsc_primitives.
add_library(tpsc_primitives_core STATIC src/detector.cpp)
target_include_directories(tpsc_primitives_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tpsc_primitives_core PUBLIC tpsc_sdk PRIVATE tpsc_pcl tpsc_warnings)
target_compile_options(tpsc_primitives_core PRIVATE -O3)

tpsc_add_plugin(tpsc_primitives SOURCES src/plugin.cpp LIBRARIES tpsc_primitives_core)
