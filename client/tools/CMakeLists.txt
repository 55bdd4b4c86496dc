# client/tools: the `vicx` program. Each verb parses its flags and calls a library of the
# folders above; cli.h is the one error and flag style they share.
add_library(vicx_cli cli.cc)
target_link_libraries(vicx_cli PUBLIC vicx_base)

add_executable(vicx
  vicx_main.cc
  data_verbs.cc
  eval_verbs.cc
  index_verbs.cc
  model_verbs.cc
  service_verbs.cc
)
target_link_libraries(vicx
  PRIVATE vicx_cli vicx_data_tools vicx_eval vicx_model_tools vicx_ann spdlog::spdlog)
# User-facing programs go to build/bin.
set_target_properties(vicx PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
