vicx_core_test(vicx_segmenter_test
  SOURCES arm_segmenter_test.cc
  LIBS vicx_segmenter vicx_base)
