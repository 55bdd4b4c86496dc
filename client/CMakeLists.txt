# client: command-line tools over sim + core (later also the gRPC client, planners, evaluation).
add_library(vicx_client
  collect.cc
  demo.cc
  eval_translation.cc
  expert_rollout.cc
)
target_link_libraries(vicx_client
  PUBLIC vicx_sim vicx_core
  PRIVATE nlohmann_json::nlohmann_json)

add_executable(vicx vicx_main.cc)
target_link_libraries(vicx PRIVATE vicx_client spdlog::spdlog)
# User-facing programs go to build/bin.
set_target_properties(vicx PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
