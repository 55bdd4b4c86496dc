# core/image: RGB images and PNG files, video files (OpenCV's reader and ffmpeg), full-scene ->
# arm-only segmentation, and the pinhole camera that projects the world into a frame.
vicx_core_library(vicx_image
  camera.cc
  image.cc
  segment.cc
  video.cc
)
target_link_libraries(vicx_image
  PUBLIC vicx_base
  PRIVATE opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
