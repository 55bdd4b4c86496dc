vicx_core_test(vicx_encoders_test SOURCES arm_mask_test.cc pose_cnn_test.cc LIBS vicx_encoders)
