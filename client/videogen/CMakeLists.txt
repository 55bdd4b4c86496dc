# client/videogen: vicx-videogen, the oracle planner behind vicx.v1.VideoPlanner (a gRPC
# server: the default `vicx eval` starts one in place of a video model).
add_executable(vicx-videogen videogen_main.cc videogen_service.cc)
target_link_libraries(vicx-videogen
  PRIVATE vicx_loop vicx_cli gRPC::grpc++_reflection spdlog::spdlog)
set_target_properties(vicx-videogen PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
