# core/linalg: packed, run-time dispatched (AVX-512 / AVX2 / Eigen) linear layers and GELU, for
# the engine's layers and the store's search, and the small convolutions of the learned image
# networks on them.
vicx_core_library(vicx_linalg
  conv2d.cc
  kernels.cc
)
target_link_libraries(vicx_linalg
  PUBLIC Eigen3::Eigen
  PRIVATE ${OPENBLAS_LIBRARY})

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
