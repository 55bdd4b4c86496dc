# client/model: the tools that write and measure model files: `vicx calibrate-gate`,
# `vicx calibrate-agreement`, `vicx fit-gripper`, `vicx eval-translation`, `vicx model upgrade`;
# the LibTorch trainers are in train/ (V2T-ICON) and train_encoder/ (the pose encoder).
add_library(vicx_model_tools calibrate_agreement.cc calibrate_gate.cc episode_video.cc
            eval_translation.cc fit_gripper.cc upgrade_model.cc)
target_link_libraries(vicx_model_tools
  PUBLIC vicx_translator vicx_sim
  PRIVATE nlohmann_json::nlohmann_json)

# The trainer is optional so that everything else builds without LibTorch.
if(VICX_WITH_TRAINER)
  add_subdirectory(train)
  add_subdirectory(train_encoder)
endif()

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
