# Tests of the client tools; they run the real simulator, renderer and files on disk.
add_executable(vicx_client_test collect_test.cc index_test.cc eval_translation_test.cc
               closed_loop_test.cc eval_metrics_test.cc eval_test.cc http_planner_test.cc)
target_link_libraries(vicx_client_test PRIVATE vicx_client GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(vicx_client_test PRIVATE VICX_BIN="$<TARGET_FILE:vicx>"
                           VICX_PROMPTS="${PROJECT_SOURCE_DIR}/models/prompts")
add_dependencies(vicx_client_test vicx)
gtest_discover_tests(vicx_client_test PROPERTIES ENVIRONMENT "VICX_TEST_TMP=${VICX_TEST_TMP}")
