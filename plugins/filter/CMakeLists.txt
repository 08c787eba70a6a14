# Particle filter: core (unit-tested) + the thin plugin module tpsc_filter.
add_library(tpsc_filter_core STATIC src/particle_filter.cpp src/track_bookkeeping.cpp
            src/node_support.cpp)
target_include_directories(tpsc_filter_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tpsc_filter_core PUBLIC tpsc_sdk Eigen3::Eigen OpenMP::OpenMP_CXX
                      PRIVATE tpsc_warnings)

tpsc_add_plugin(tpsc_filter SOURCES src/plugin.cpp LIBRARIES tpsc_filter_core)
