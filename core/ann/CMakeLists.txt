# core/ann: approximate nearest-neighbour search on FAISS (see ann_index.h).
vicx_core_library(vicx_ann ann_index.cc)
target_link_libraries(vicx_ann
  PUBLIC vicx_data
  PRIVATE faiss OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json)

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
