vicx_core_test(vicx_linalg_test
  SOURCES kernels_test.cc
  LIBS vicx_linalg vicx_base)
