# Unit tests of core/ann.
add_executable(vicx_ann_test ann_index_test.cc)
target_link_libraries(vicx_ann_test PRIVATE vicx_ann vicx_core GTest::gtest_main OpenMP::OpenMP_CXX)
gtest_discover_tests(vicx_ann_test PROPERTIES ENVIRONMENT "VICX_TEST_TMP=${VICX_TEST_TMP}")
