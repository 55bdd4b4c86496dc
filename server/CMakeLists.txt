# server: gRPC services over core (vicx-server). core never sees gRPC; this folder adapts.
add_library(vicx_server
  auth.cc
  decode_budget.cc
  metrics.cc
  metrics_http.cc
  segmenter.cc
  service_call.cc
  serving_bundle.cc
  stream_workers.cc
  translate_stream.cc
  translator_service.cc
  vicx_server.cc
  window_batcher.cc
)
target_compile_definitions(vicx_server PRIVATE VICX_VERSION="${PROJECT_VERSION}")
target_link_libraries(vicx_server
  PUBLIC vicx_proto vicx_wire vicx_translator vicx_ann vicx_segmenter gRPC::grpc++ absl::status absl::statusor
  PRIVATE gRPC::grpc++_reflection prometheus-cpp::core spdlog::spdlog)

add_executable(vicx-server server_main.cc)
target_link_libraries(vicx-server PRIVATE vicx_server spdlog::spdlog)
set_target_properties(vicx-server PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
