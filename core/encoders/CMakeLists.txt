# core/encoders: the frozen image encoders (arm-only frame -> patch grid + global feature) and
# arm masks, the bit-packed silhouettes a store keeps beside each entry's features.
vicx_core_library(vicx_encoders
  arm_mask.cc
  encoder.cc
  hog.cc
  pixel_grids.cc
  pose_cnn.cc
  silhouette.cc
  skeleton.cc
)
target_link_libraries(vicx_encoders PUBLIC vicx_image PRIVATE vicx_linalg ${OPENBLAS_LIBRARY})

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
