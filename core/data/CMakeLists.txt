# core/data: the expert dataset (docs/dataset-format.md), the sharded reference store, its exact
# search, and building a store from a dataset.
vicx_core_library(vicx_data
  dataset.cc
  store.cc
  store_builder.cc
)
target_link_libraries(vicx_data
  PUBLIC vicx_encoders
  PRIVATE vicx_linalg nlohmann_json::nlohmann_json ${OPENBLAS_LIBRARY})

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
