# client/model/train_segmenter: the LibTorch trainer of the arm segmenter (vicx-train-segmenter).
add_library(vicx_train_segmenter
  segment_data.cc
  segmenter_module.cc
  segmenter_trainer.cc
)
target_link_libraries(vicx_train_segmenter
  PUBLIC vicx_train vicx_segmenter vicx_loop vicx_data ${TORCH_LIBRARIES}
  PRIVATE nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs)
target_precompile_headers(vicx_train_segmenter REUSE_FROM vicx_train)
set_source_files_properties(segment_data.cc PROPERTIES SKIP_PRECOMPILE_HEADERS ON)

add_executable(vicx-train-segmenter train_segmenter_main.cc)
target_link_libraries(vicx-train-segmenter PRIVATE vicx_train_segmenter)
set_target_properties(vicx-train-segmenter PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
