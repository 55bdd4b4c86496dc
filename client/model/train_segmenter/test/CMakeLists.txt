# The arm segmenter's trainer: parity of the C++ segmenter with the LibTorch module, and whole
# training runs on small full-scene datasets the simulator renders.
add_executable(vicx_train_segmenter_test segmenter_trainer_test.cc)
target_link_libraries(vicx_train_segmenter_test
  PRIVATE vicx_train_segmenter vicx_data_tools vicx_testing GTest::gtest_main)
target_precompile_headers(vicx_train_segmenter_test REUSE_FROM vicx_train)
gtest_discover_tests(vicx_train_segmenter_test PROPERTIES ENVIRONMENT "VICX_TEST_TMP=${VICX_TEST_TMP}"
                     DISCOVERY_TIMEOUT 60)
