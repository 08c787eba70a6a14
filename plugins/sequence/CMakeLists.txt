# tpsc.source.sequence: recorded PCD/PLY frames as a source. The core (file reading, timestamps, ground
# truth, the real-data sequence builder, the robustness corpus spec) is a static library shared with `tpsc model fit`,
# `tpsc make-sequence`, `tpsc compare` and the real-data tests.
add_library(tpsc_sequence_core STATIC
  src/cloud_io.cpp
  src/sequence.cpp
  src/fit.cpp
  src/builder.cpp
  src/model_io.cpp
  src/corpus.cpp)
target_include_directories(tpsc_sequence_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tpsc_sequence_core PUBLIC tpsc_sdk tpsc_model_core
  PRIVATE tpsc_pcl yaml-cpp OpenMP::OpenMP_CXX tpsc_warnings)

tpsc_add_plugin(tpsc_sequence SOURCES src/plugin.cpp LIBRARIES tpsc_sequence_core)
