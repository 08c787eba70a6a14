# A third-party tpsc plugin, built against the *installed* SDK:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=<tpsc install prefix> && cmake --build build
#   tpsc plugins --plugin-path build
#   tpsc run example.yaml --plugin-path build --out /tmp/example
#   tpsc run track_ball.yaml --plugin-path build --out /tmp/ball       # the sphere detector, tracking
cmake_minimum_required(VERSION 3.22)
project(tpsc_example_plugin LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(tpsc REQUIRED)  # tpsc::sdk and tpsc_add_plugin()

# The module must be named tpsc_<something>.so to be found; it lands in this build folder.
tpsc_add_plugin(tpsc_example SOURCES cloud_stats.cpp)
target_compile_options(tpsc_example PRIVATE -Wall -Wextra -Wpedantic)

# A second module: example.sphere_detector (a PrimitiveDetector for the primitive the core lacks).
tpsc_add_plugin(tpsc_example_sphere SOURCES sphere_detector.cpp)
target_compile_options(tpsc_example_sphere PRIVATE -Wall -Wextra -Wpedantic)
