# core/base: what every other library uses: files written atomically, flags, sha256, seeded
# random numbers, statistics, the progress bar, .npy and safetensors files, typed JSON fields,
# the math threads, forked worker processes.
vicx_core_library(vicx_base
  file_util.cc
  flags.cc
  forked_workers.cc
  json_fields.cc
  math_threads.cc
  npy.cc
  parallel_runs.cc
  progress.cc
  rng.cc
  safetensors.cc
  sha256.cc
  stats.cc
)
target_link_libraries(vicx_base
  PUBLIC absl::status absl::statusor absl::strings absl::str_format spdlog::spdlog Eigen3::Eigen
         Threads::Threads nlohmann_json::nlohmann_json
  PRIVATE ${OPENBLAS_LIBRARY})
if(VICX_SANITIZE)
  target_sources(vicx_base INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/lsan_suppressions.cc)
endif()

if(VICX_BUILD_TESTS)
  add_subdirectory(test)
endif()
