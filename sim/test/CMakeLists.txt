# Unit tests of the simulator.
add_executable(vicx_sim_test
  embodiment_test.cc
  env_test.cc
  metaworld_scenes_test.cc
  render_test.cc
  snapshot_codec_test.cc
  state_tracker_test.cc
  tasks_test.cc
)
target_link_libraries(vicx_sim_test PRIVATE vicx_sim vicx_testing GTest::gtest_main)
gtest_discover_tests(vicx_sim_test DISCOVERY_TIMEOUT 30)
