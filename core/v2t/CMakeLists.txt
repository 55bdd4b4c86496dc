# core/v2t: the V2T-ICON network: model.json and its weights, the Eigen inference engine and
# its packed matrix kernels.
vicx_core_library(vicx_v2t
  engine.cc
  kernels.cc
  model.cc
)
target_link_libraries(vicx_v2t
  PUBLIC vicx_data
  PRIVATE nlohmann_json::nlohmann_json ${OPENBLAS_LIBRARY})

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
