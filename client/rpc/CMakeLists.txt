# client/rpc: the libraries another program links to call VICX's services.
# TranslatorClient on its own: what the server's tests need, without the simulator.
add_library(vicx_translator_client translator_client.cc trajectory_text.cc)
target_link_libraries(vicx_translator_client
  PUBLIC vicx_proto vicx_wire vicx_data gRPC::grpc++)

# The HTTP planner's wire format, apart from the sockets (the fuzzers link only this).
add_library(vicx_http_wire http_wire.cc)
target_link_libraries(vicx_http_wire PUBLIC vicx_image PRIVATE nlohmann_json::nlohmann_json)

# The video planner contract (video_planner.h) and its clients: any vicx.v1.VideoPlanner
# endpoint over gRPC, a JSON-over-HTTP endpoint, and the one codec of plans on the wire.
add_library(vicx_planner_client grpc_planner.cc http_planner.cc planner_wire.cc)
target_link_libraries(vicx_planner_client
  PUBLIC vicx_translator_client vicx_http_wire vicx_sim vicx_proto vicx_wire gRPC::grpc++)

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
