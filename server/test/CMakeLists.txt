# Tests of the server: unit tests of its parts and integration tests that start the real
# server on an ephemeral loopback port with a tiny model and store generated on disk.
add_library(vicx_server_testing tiny_bundle.cc)
target_link_libraries(vicx_server_testing PUBLIC vicx_translator vicx_testing PRIVATE opencv_core opencv_imgproc)

add_executable(make_tiny_bundle make_tiny_bundle.cc)
target_link_libraries(make_tiny_bundle PRIVATE vicx_server_testing)

add_executable(vicx_server_test
  auth_test.cc
  decode_budget_test.cc
  frame_codec_test.cc
  server_test.cc
  stream_workers_test.cc
  window_batcher_test.cc
)
target_link_libraries(vicx_server_test PRIVATE vicx_server vicx_server_testing vicx_translator_client
                      GTest::gtest_main)
target_compile_definitions(vicx_server_test PRIVATE OPENSSL_BIN="/usr/bin/openssl")
gtest_discover_tests(vicx_server_test PROPERTIES ENVIRONMENT "VICX_TEST_TMP=${VICX_TEST_TMP}"
                     DISCOVERY_TIMEOUT 60)
