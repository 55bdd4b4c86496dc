vicx_core_test(vicx_translator_test
  SOURCES translator_test.cc
  LIBS vicx_translator nlohmann_json::nlohmann_json opencv_core opencv_imgproc)
