# client/eval: `vicx eval` (the grid of closed-loop runs over local or remote services, its run
# log, metrics, tables, charts and videos) and `vicx bench` (load on running servers).
add_library(vicx_eval
  eval_grid.cc
  eval_metrics.cc
  eval_report.cc
  eval_run.cc
  load_bench.cc
  run_log.cc
  run_video.cc
  service_process.cc
)
target_link_libraries(vicx_eval
  PUBLIC vicx_loop vicx_ann nlohmann_json::nlohmann_json
  PRIVATE vicx_cli opencv_core opencv_imgproc spdlog::spdlog absl::str_format)

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
