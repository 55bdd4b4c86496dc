# client/model/train: the LibTorch V2T-ICON trainer (vicx-train). The only code that links LibTorch.
add_library(vicx_train
  checkpoint_fields.cc
  data.cc
  git_revision.cc
  loss.cc
  model.cc
  module_checkpoint.cc
  small_run.cc
  optim.cc
  trainer.cc
  trainer_cli.cc
  training_arms.cc
)
target_link_libraries(vicx_train
  PUBLIC vicx_translator ${TORCH_LIBRARIES}
  PRIVATE vicx_sim nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs
          ${OPENBLAS_LIBRARY})
# LibTorch's headers cost ~30 s per translation unit; one precompiled header shared by the
# library and its tests brings that to a few seconds.
target_precompile_headers(vicx_train PRIVATE <torch/torch.h>)

# The revision is captured at configure time and compiled into one small file only.
execute_process(COMMAND git -C ${PROJECT_SOURCE_DIR} rev-parse --short HEAD
                OUTPUT_VARIABLE VICX_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET RESULT_VARIABLE vicx_git_rc)
if(NOT vicx_git_rc EQUAL 0 OR VICX_GIT_REVISION STREQUAL "")
  set(VICX_GIT_REVISION "unknown")
endif()
set_source_files_properties(git_revision.cc PROPERTIES
  COMPILE_DEFINITIONS "VICX_GIT_REVISION=\"${VICX_GIT_REVISION}\""
  SKIP_PRECOMPILE_HEADERS ON)
set_source_files_properties(data.cc trainer_cli.cc training_arms.cc PROPERTIES
                            SKIP_PRECOMPILE_HEADERS ON)

add_executable(vicx-train train_main.cc)
target_link_libraries(vicx-train PRIVATE vicx_train spdlog::spdlog)
set_source_files_properties(train_main.cc PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
set_target_properties(vicx-train PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
