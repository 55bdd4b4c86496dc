# Unit tests of core.
add_executable(vicx_core_test
  arm_mask_test.cc
  dataset_test.cc
  file_util_test.cc
  flags_test.cc
  gripper_head_test.cc
  kernels_test.cc
  image_test.cc
  npy_test.cc
  safetensors_test.cc
  segment_test.cc
  sha256_test.cc
  stats_test.cc
  store_test.cc
  translator_test.cc
  v2t_engine_test.cc
)
target_link_libraries(vicx_core_test PRIVATE vicx_core GTest::gtest_main nlohmann_json::nlohmann_json
                      opencv_core opencv_imgproc)
gtest_discover_tests(vicx_core_test PROPERTIES ENVIRONMENT "VICX_TEST_TMP=${VICX_TEST_TMP}")
