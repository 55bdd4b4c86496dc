# core/v2t: the V2T-ICON network: model.json and its weights, and the Eigen inference engine
# (its layers run on the packed kernels of core/linalg).
vicx_core_library(vicx_v2t
  engine.cc
  model.cc
)
target_link_libraries(vicx_v2t
  PUBLIC vicx_data vicx_linalg
  PRIVATE nlohmann_json::nlohmann_json ${OPENBLAS_LIBRARY})

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
