# core/segmenter: the learned arm segmenter (full-scene RGB frame -> robot mask), run without
# LibTorch on the packed convolutions of core/linalg.
vicx_core_library(vicx_segmenter
  arm_segmenter.cc
)
target_link_libraries(vicx_segmenter PUBLIC vicx_image PRIVATE vicx_linalg vicx_base)

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
