# core: pure C++ building blocks shared by the server, the client and the trainer. No gRPC, no
# MuJoCo. One library per folder, each depending only on those above it:
#   base        files, flags, hashes, random numbers, progress, .npy and safetensors, workers
#   linalg      packed vector kernels: linear layers, GELU (the engine's layers, the store's search)
#   image       images, video files, full-scene -> arm-only segmentation, cameras
#   encoders    the frozen image encoders and arm masks (what the store keeps of a frame)
#   data        the expert dataset, the sharded reference store and its exact search
#   ann         approximate search over a store on FAISS
#   v2t         the V2T-ICON network: model.json, the inference engine
#   calibration what is set after training: the context gate, its re-ranking, the gripper head
#   translator  a whole video -> states: encode, retrieve, windows, blend, gate, gripper head
#   testing     helpers the tests of every folder share (header-only)

# Eigen's large products go to OpenBLAS's sgemm (the same kernel FAISS uses); OpenBLAS threads
# are set by the caller.
find_library(OPENBLAS_LIBRARY NAMES openblas REQUIRED)

# A core library: its sources, the repository root as include root, Eigen on OpenBLAS.
function(vicx_core_library name)
  add_library(${name} ${ARGN})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE EIGEN_USE_BLAS)
endfunction()

# A folder's unit tests: one executable linking `libs`, registered with CTest.
function(vicx_core_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} vicx_testing GTest::gtest_main)
  gtest_discover_tests(${name} PROPERTIES ENVIRONMENT "VICX_TEST_TMP=${VICX_TEST_TMP}")
endfunction()

add_subdirectory(testing)
add_subdirectory(base)
add_subdirectory(linalg)
add_subdirectory(image)
add_subdirectory(encoders)
add_subdirectory(segmenter)
add_subdirectory(data)
add_subdirectory(ann)
add_subdirectory(v2t)
add_subdirectory(calibration)
add_subdirectory(translator)
