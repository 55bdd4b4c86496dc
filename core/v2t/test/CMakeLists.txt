vicx_core_test(vicx_v2t_test
  SOURCES engine_test.cc
  LIBS vicx_v2t nlohmann_json::nlohmann_json opencv_core opencv_imgproc)
