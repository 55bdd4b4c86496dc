# client/data: expert datasets: `vicx collect` (resumable, parallel workers) and `vicx demo`.
add_library(vicx_data_tools collect.cc demo.cc)
target_link_libraries(vicx_data_tools
  PUBLIC vicx_sim vicx_data
  PRIVATE nlohmann_json::nlohmann_json)

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
