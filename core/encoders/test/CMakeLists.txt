vicx_core_test(vicx_encoders_test SOURCES arm_mask_test.cc pose_cnn_test.cc LIBS vicx_encoders)
# The shipped pose encoder in models/ is read from the source tree.
target_compile_definitions(vicx_encoders_test PRIVATE VICX_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
