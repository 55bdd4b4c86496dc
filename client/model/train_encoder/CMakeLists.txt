# client/model/train_encoder: the LibTorch trainer of the pose encoder (vicx-train-encoder).
add_library(vicx_train_encoder
  encoder_trainer.cc
  pair_data.cc
  pose_cnn_module.cc
)
target_link_libraries(vicx_train_encoder
  PUBLIC vicx_train vicx_encoders vicx_data ${TORCH_LIBRARIES}
  PRIVATE vicx_sim nlohmann_json::nlohmann_json)
target_precompile_headers(vicx_train_encoder REUSE_FROM vicx_train)
set_source_files_properties(pair_data.cc PROPERTIES SKIP_PRECOMPILE_HEADERS ON)

add_executable(vicx-train-encoder train_encoder_main.cc)
target_link_libraries(vicx-train-encoder PRIVATE vicx_train_encoder)
set_target_properties(vicx-train-encoder PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)


if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
