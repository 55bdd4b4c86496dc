# client: the gRPC client library (TranslatorClient) and the command-line tools over sim + core.
add_library(vicx_rpc_client
  load_bench.cc
  translator_client.cc
  wire_frames.cc
)
target_link_libraries(vicx_rpc_client PUBLIC vicx_proto vicx_core vicx_ann gRPC::grpc++)

add_library(vicx_client
  cli.cc
  closed_loop.cc
  collect.cc
  demo.cc
  eval_metrics.cc
  eval_translation.cc
  expert_rollout.cc
  oracle_planner.cc
  rpc_commands.cc
)
target_link_libraries(vicx_client
  PUBLIC vicx_sim vicx_core vicx_ann vicx_rpc_client
  PRIVATE nlohmann_json::nlohmann_json)

add_executable(vicx vicx_main.cc)
target_link_libraries(vicx PRIVATE vicx_client spdlog::spdlog)
# User-facing programs go to build/bin.
set_target_properties(vicx PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
