# Likelihood models (method.md §6): core library + plugin tpsc_likelihood.
add_library(tpsc_likelihood_core STATIC src/likelihood.cpp src/neighbours.cpp src/schema.cpp)
target_include_directories(tpsc_likelihood_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tpsc_likelihood_core PUBLIC tpsc_sdk OpenMP::OpenMP_CXX PRIVATE tpsc_warnings)
# -fno-math-errno: sqrt inlines to one instruction (same IEEE result, no errno branch).
target_compile_options(tpsc_likelihood_core PRIVATE -O3 -fno-math-errno)

tpsc_add_plugin(tpsc_likelihood SOURCES src/plugin.cpp LIBRARIES tpsc_likelihood_core)
