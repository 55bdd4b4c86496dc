vicx_core_test(vicx_image_test
  SOURCES image_test.cc segment_test.cc
  LIBS vicx_image opencv_core opencv_imgproc)
