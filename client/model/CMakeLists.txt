# client/model: the tools that write and measure model files: `vicx calibrate-gate`,
# `vicx calibrate-agreement`, `vicx fit-gripper`, `vicx eval-translation`,
# `vicx eval-segmentation`, `vicx calibrate-segmenter`, `vicx model upgrade`;
# the LibTorch trainers are in train/ (V2T-ICON), train_encoder/ (the pose encoder) and
# train_segmenter/ (the arm segmenter).
add_library(vicx_model_tools calibrate_agreement.cc calibrate_gate.cc episode_video.cc
            calibrate_segmenter.cc eval_segmentation.cc eval_translation.cc fit_gripper.cc
            upgrade_model.cc)
target_link_libraries(vicx_model_tools
  PUBLIC vicx_translator vicx_segmenter vicx_sim
  PRIVATE vicx_loop nlohmann_json::nlohmann_json)

# The trainer is optional so that everything else builds without LibTorch.
if(VICX_WITH_TRAINER)
  add_subdirectory(train)
  add_subdirectory(train_encoder)
  add_subdirectory(train_segmenter)
endif()

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
