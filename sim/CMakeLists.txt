# sim: our MuJoCo scenes, the 12 tasks and the calibration sweep with their scripted experts,
# and offscreen rendering.
# No gRPC here.
file(GLOB VICX_TASK_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tasks/*.cc)
add_library(vicx_sim
  embodiment.cc
  env.cc
  expert_rollout.cc
  gl_context.cc
  renderer.cc
  scene_xml.cc
  snapshot_codec.cc
  state_tracker.cc
  task_registry.cc
  ${VICX_TASK_SOURCES}
)
target_link_libraries(vicx_sim
  PUBLIC vicx_data mujoco::mujoco
  PRIVATE absl::str_format ${CMAKE_DL_LIBS})

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()

