# The pose encoder's trainer: parity of the C++ encoder with the LibTorch module, and whole
# training runs on small datasets the simulator renders in two arms.
add_executable(vicx_train_encoder_test encoder_trainer_test.cc)
target_link_libraries(vicx_train_encoder_test
  PRIVATE vicx_train_encoder vicx_data_tools vicx_testing GTest::gtest_main)
target_precompile_headers(vicx_train_encoder_test REUSE_FROM vicx_train)
gtest_discover_tests(vicx_train_encoder_test PROPERTIES ENVIRONMENT "VICX_TEST_TMP=${VICX_TEST_TMP}"
                     DISCOVERY_TIMEOUT 60)
