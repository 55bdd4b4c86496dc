# core: pure C++ building blocks shared by the server, the client and the trainer.
# No gRPC, no MuJoCo here.
add_library(vicx_core
  arm_mask.cc
  camera.cc
  dataset.cc
  encoder.cc
  encoders/hog.cc
  encoders/mask.cc
  encoders/silhouette.cc
  encoders/skeleton.cc
  file_util.cc
  flags.cc
  image.cc
  math_threads.cc
  npy.cc
  progress.cc
  rng.cc
  safetensors.cc
  segment.cc
  sha256.cc
  stats.cc
  store.cc
  store_builder.cc
  translator.cc
  video.cc
  v2t/engine.cc
  v2t/gripper_head.cc
  v2t/kernels.cc
  v2t/model.cc
)
target_include_directories(vicx_core PUBLIC ${PROJECT_SOURCE_DIR})
# Eigen's large products go to OpenBLAS's sgemm (the same kernel FAISS uses), so the exact
# search is compared with FAISS on equal GEMM footing; OpenBLAS threads are set by the caller.
find_library(OPENBLAS_LIBRARY NAMES openblas REQUIRED)
target_compile_definitions(vicx_core PRIVATE EIGEN_USE_BLAS)
target_link_libraries(vicx_core
  PUBLIC absl::status absl::statusor absl::strings absl::str_format spdlog::spdlog Eigen3::Eigen Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio
          ${OPENBLAS_LIBRARY})

if(VICX_SANITIZE)
  target_sources(vicx_core INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/lsan_suppressions.cc)
endif()

add_subdirectory(ann)

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()

if(VICX_WITH_TRAINER)
  add_subdirectory(train)
endif()
