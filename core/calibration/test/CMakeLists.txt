vicx_core_test(vicx_calibration_test
  SOURCES calibration_test.cc gripper_head_test.cc rerank_test.cc
  LIBS vicx_calibration nlohmann_json::nlohmann_json)
