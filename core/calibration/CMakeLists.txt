# core/calibration: what is set after training, beside the model: the context gate and its
# re-ranking, the window agreement check, the gripper head, and calibration.json that holds them
# (see calibration.h).
vicx_core_library(vicx_calibration
  calibration.cc
  context_gate.cc
  gripper_head.cc
  rerank.cc
  window_agreement.cc
)
target_link_libraries(vicx_calibration PUBLIC vicx_v2t)

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
