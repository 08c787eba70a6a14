# The host library: plugin loader (Boost.DLL), registry, YAML pipelines + schema checks, graph,
# scheduler, metrics. Static: linked into the `tpsc` executable and the tests.
add_library(tpsc_framework STATIC
  src/registry.cpp
  src/paths.cpp
  src/schema.cpp
  src/pipeline.cpp
  src/pipeline_config.cpp
  src/pipeline_graph.cpp
  src/pipeline_runtime.cpp
  src/process.cpp
  src/reference.cpp)
target_include_directories(tpsc_framework PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
find_package(Threads REQUIRED)  # the prefetch thread of the scheduler
target_link_libraries(tpsc_framework
  PUBLIC tpsc_sdk Threads::Threads
  PRIVATE Boost::filesystem yaml-cpp fmt::fmt spdlog::spdlog nlohmann_json::nlohmann_json
          tpsc_warnings ${CMAKE_DL_LIBS})
if(IS_ABSOLUTE "${TPSC_INSTALL_PLUGIN_DIR}")
  set(_tpsc_abs_plugin_dir "${TPSC_INSTALL_PLUGIN_DIR}")
else()
  set(_tpsc_abs_plugin_dir "${CMAKE_INSTALL_PREFIX}/${TPSC_INSTALL_PLUGIN_DIR}")
endif()
if(IS_ABSOLUTE "${TPSC_INSTALL_DATA_DIR}")
  set(_tpsc_abs_data_dir "${TPSC_INSTALL_DATA_DIR}")
else()
  set(_tpsc_abs_data_dir "${CMAKE_INSTALL_PREFIX}/${TPSC_INSTALL_DATA_DIR}")
endif()
target_compile_definitions(tpsc_framework PRIVATE
  TPSC_BUILD_PLUGIN_DIR="${TPSC_BUILD_PLUGIN_DIR}"
  TPSC_INSTALL_PLUGIN_DIR="${_tpsc_abs_plugin_dir}"
  TPSC_INSTALL_DATA_DIR="${_tpsc_abs_data_dir}"
  # Relative to the executable's directory, so that a relocated install (cmake --install
  # --prefix elsewhere) still finds its plugins and data.
  TPSC_REL_PLUGIN_DIR="../${CMAKE_INSTALL_LIBDIR}/tpsc/plugins"
  TPSC_REL_DATA_DIR="../${CMAKE_INSTALL_DATADIR}/tpsc"
  TPSC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  TPSC_VERSION="${PROJECT_VERSION}")
