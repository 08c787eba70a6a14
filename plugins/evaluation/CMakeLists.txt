# Evaluation: scoring core (also used by `tpsc score` / `tpsc eval`) + the sink plugin.
add_library(tpsc_eval_core STATIC src/score.cpp src/plot.cpp)
target_include_directories(tpsc_eval_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tpsc_eval_core PUBLIC tpsc_sdk Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json
  tpsc_warnings)

tpsc_add_plugin(tpsc_evaluation SOURCES src/plugin.cpp LIBRARIES tpsc_eval_core
  nlohmann_json::nlohmann_json)

# `tpsc score` / `tpsc eval` (apps/tpsc/cmd_score.cpp, cmd_eval.cpp) need the scoring core; apps/
# is configured before plugins/, so its if(TARGET tpsc_eval_core) cannot see it: link from here.
if(TARGET tpsc)
  target_link_libraries(tpsc PRIVATE tpsc_eval_core)
endif()
