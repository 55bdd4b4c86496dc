# client: the gRPC client library (TranslatorClient) and the command-line tools over sim + core.
# TranslatorClient on its own: what the server's tests need, without the simulator.
add_library(vicx_translator_client translator_client.cc)
target_link_libraries(vicx_translator_client PUBLIC vicx_proto vicx_wire vicx_core gRPC::grpc++)

add_library(vicx_rpc_client
  grpc_planner.cc
  load_bench.cc
  planner_wire.cc
)
target_link_libraries(vicx_rpc_client
  PUBLIC vicx_translator_client vicx_proto vicx_wire vicx_core vicx_sim vicx_ann gRPC::grpc++)

# The HTTP planner's wire format, apart from the sockets (the fuzzers link only this).
add_library(vicx_http_wire http_wire.cc)
target_link_libraries(vicx_http_wire PUBLIC vicx_core PRIVATE nlohmann_json::nlohmann_json)

add_library(vicx_client
  cli.cc
  calibrate_gate.cc
  fit_gripper.cc
  closed_loop.cc
  collect.cc
  demo.cc
  eval_command.cc
  eval_grid.cc
  eval_metrics.cc
  eval_report.cc
  eval_run.cc
  eval_translation.cc
  expert_rollout.cc
  http_planner.cc
  forked_workers.cc
  oracle_planner.cc
  plan_degradation.cc
  plan_translators.cc
  rpc_commands.cc
  run_log.cc
  run_video.cc
  service_process.cc
)
target_link_libraries(vicx_client
  PUBLIC vicx_sim vicx_core vicx_ann vicx_rpc_client vicx_http_wire
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE opencv_core opencv_imgproc spdlog::spdlog absl::str_format)

add_executable(vicx vicx_main.cc)
target_link_libraries(vicx PRIVATE vicx_client spdlog::spdlog)
add_executable(vicx-videogen videogen_main.cc videogen_service.cc)
target_link_libraries(vicx-videogen PRIVATE vicx_client gRPC::grpc++_reflection spdlog::spdlog)
# User-facing programs go to build/bin.
set_target_properties(vicx vicx-videogen PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
