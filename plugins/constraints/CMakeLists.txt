# Constraint detection and the exact solver (method.md §4): core library + plugin tpsc_constraints.
add_library(tpsc_constraints_core STATIC src/solver.cpp src/association.cpp)
target_include_directories(tpsc_constraints_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tpsc_constraints_core PUBLIC tpsc_sdk Eigen3::Eigen PRIVATE tpsc_warnings)

tpsc_add_plugin(tpsc_constraints SOURCES src/plugin.cpp LIBRARIES tpsc_constraints_core
  nlohmann_json::nlohmann_json)
