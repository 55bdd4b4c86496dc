cmake_minimum_required(VERSION 3.25)
project(vicx VERSION 0.1.0 LANGUAGES C CXX)

# VICX: generated robot videos -> executable robot trajectories.
# Folders are libraries; dependencies point one way:
#   proto <- server, client;  core <- server, client;  sim <- client (the trainer is
#   client/model/train/). core/CMakeLists.txt and client/CMakeLists.txt list their folders.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_C_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

option(VICX_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(VICX_BUILD_TESTS "Build the tests" ON)
option(VICX_BUILD_BENCHMARKS "Build the benchmark programs" ON)

add_compile_options(-Wall -Wextra)
if(VICX_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
# ThreadSanitizer builds (deploy/test.sh --tsan) run the server's concurrency tests only.
option(VICX_TSAN "Build with ThreadSanitizer" OFF)
if(VICX_TSAN)
  if(VICX_SANITIZE)
    message(FATAL_ERROR "VICX_TSAN and VICX_SANITIZE cannot be combined")
  endif()
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer -O1)
  add_link_options(-fsanitize=thread)
endif()

# libFuzzer builds (deploy/fuzz.sh): clang, every object instrumented for coverage and ASan +
# UBSan; only the fuzz targets (`fuzzers`) are meant to be built in such a tree.
option(VICX_FUZZ "Build the fuzz targets with libFuzzer (needs clang)" OFF)
if(VICX_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "VICX_FUZZ needs clang: CC=clang CXX=clang++ cmake ...")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined -O1)
  add_link_options(-fsanitize=address,undefined)
endif()

# The LibTorch trainer is optional so that everything else builds without LibTorch.
find_package(Torch QUIET)
if(Torch_FOUND)
  option(VICX_WITH_TRAINER "Build the LibTorch trainer (vicx-train)" ON)
else()
  option(VICX_WITH_TRAINER "Build the LibTorch trainer (vicx-train)" OFF)
endif()

find_package(absl REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
# Debian's FAISS config needs OpenMP found first (see the spec's packaging pitfalls).
find_package(OpenMP REQUIRED)
find_package(faiss REQUIRED)

# Debian's mujoco config needs qhull's headers installed (see deploy/install-deps.sh).
find_package(mujoco REQUIRED)
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_library(OSMESA_LIBRARY OSMesa REQUIRED)

# The service: gRPC + protobuf for the wire, prometheus-cpp for /metrics.
find_package(Protobuf REQUIRED)
find_package(gRPC REQUIRED)
find_package(prometheus-cpp REQUIRED)

if(VICX_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
endif()
if(VICX_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# Generated and runtime data the tests need (scratch datasets) live under the build tree.
set(VICX_TEST_TMP "${CMAKE_BINARY_DIR}/test-tmp")

add_subdirectory(proto)
add_subdirectory(core)
add_subdirectory(sim)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(tests)
