# Unit and end-to-end tests of the trainer.
add_executable(vicx_train_test
  model_test.cc
  optim_test.cc
  trainer_test.cc
)
target_link_libraries(vicx_train_test PRIVATE vicx_train vicx_testing GTest::gtest_main)
# The shipped model in models/ is read from the source tree.
target_compile_definitions(vicx_train_test PRIVATE VICX_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_precompile_headers(vicx_train_test REUSE_FROM vicx_train)
set_source_files_properties(trainer_test.cc PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
gtest_discover_tests(vicx_train_test PROPERTIES ENVIRONMENT "VICX_TEST_TMP=${VICX_TEST_TMP}"
                     DISCOVERY_TIMEOUT 60)
