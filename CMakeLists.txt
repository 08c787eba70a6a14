cmake_minimum_required(VERSION 3.22)
# C is declared because Debian's PCL config pulls VTK, whose targets need MPI's C target.
project(tpsc VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TPSC_WARNINGS_AS_ERRORS "Treat warnings as errors (on in CI)" OFF)
option(TPSC_BUILD_TESTS "Build the tests" ON)
option(TPSC_WITH_CUDA "Build the CUDA plugins when nvcc is found" ON)
option(TPSC_SANITIZE "Build everything with ASan + UBSan (LeakSanitizer included); docs/reliability.md" OFF)
option(TPSC_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only; implies the sanitizers)" OFF)
if(DEFINED ENV{CI})
  set(TPSC_WARNINGS_AS_ERRORS ON)
endif()
include(cmake/Sanitizers.cmake)

include(GNUInstallDirs)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/sdk/cmake)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(Boost 1.74 REQUIRED COMPONENTS filesystem)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED CONFIG)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(PCL 1.12 REQUIRED COMPONENTS common io filters features sample_consensus segmentation search kdtree surface tracking)

# CUDA: enabled only when a compiler exists; the CUDA plugins compile without a GPU present.
set(TPSC_CUDA_ENABLED OFF)
if(TPSC_WITH_CUDA)
  include(CheckLanguage)
  if(NOT CMAKE_CUDA_COMPILER AND EXISTS /usr/local/cuda/bin/nvcc)
    set(CMAKE_CUDA_COMPILER /usr/local/cuda/bin/nvcc)
  endif()
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
      # sm_90 machine code for H100/H200, plus PTX so that other GPUs JIT it.
      set(CMAKE_CUDA_ARCHITECTURES "90-real;90-virtual")
    endif()
    enable_language(CUDA)
    set(CMAKE_CUDA_STANDARD 17)
    find_package(CUDAToolkit REQUIRED)
    set(TPSC_CUDA_ENABLED ON)
  endif()
endif()
message(STATUS "tpsc: CUDA plugins ${TPSC_CUDA_ENABLED}")

# Project-wide warning flags, applied to our own targets only (third-party headers are SYSTEM).
add_library(tpsc_warnings INTERFACE)
target_compile_options(tpsc_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wno-unused-parameter>
  $<$<AND:$<COMPILE_LANGUAGE:CXX>,$<BOOL:${TPSC_WARNINGS_AS_ERRORS}>>:-Werror>)

# PCL as SYSTEM headers so that its (and VTK's, Eigen's) warnings do not count.
add_library(tpsc_pcl INTERFACE)
target_include_directories(tpsc_pcl SYSTEM INTERFACE ${PCL_INCLUDE_DIRS})
target_link_libraries(tpsc_pcl INTERFACE ${PCL_LIBRARIES})
target_compile_definitions(tpsc_pcl INTERFACE ${PCL_DEFINITIONS})

# Where the build tree puts plugins, so that `tpsc` finds them without installing.
set(TPSC_BUILD_PLUGIN_DIR ${CMAKE_BINARY_DIR}/plugins)
set(TPSC_INSTALL_PLUGIN_DIR ${CMAKE_INSTALL_LIBDIR}/tpsc/plugins)
set(TPSC_INSTALL_DATA_DIR ${CMAKE_INSTALL_DATADIR}/tpsc)

add_subdirectory(sdk)
include(TpscPlugin)
add_subdirectory(framework)
add_subdirectory(plugins)  # before apps: the CLI links tpsc_model_core/tpsc_eval_core if defined
add_subdirectory(apps)
if(TPSC_CUDA_ENABLED)
  add_subdirectory(cuda)
endif()

install(DIRECTORY pipelines models DESTINATION ${TPSC_INSTALL_DATA_DIR})

if(TPSC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TPSC_SANITIZERS_ON)
  tpsc_sanitizer_relax_modules(${PROJECT_SOURCE_DIR})
endif()
