# client/loop: the paper's closed loop (Algorithm 2), the oracle planner with its degradation
# profiles, and the translators the loop compares (true states, V2T-ICON, kNN).
add_library(vicx_loop
  closed_loop.cc
  external_plan.cc
  oracle_planner.cc
  plan_degradation.cc
  plan_translators.cc
)
target_link_libraries(vicx_loop
  PUBLIC vicx_planner_client vicx_translator_client vicx_translator vicx_segmenter vicx_sim
  PRIVATE opencv_core opencv_imgproc)

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
