#!/usr/bin/env bash
# Sets up a fresh Debian bookworm machine, builds VICX and runs the whole test suite.
#   deploy/test.sh              release build (RelWithDebInfo) in build/
#   deploy/test.sh --sanitize   AddressSanitizer + UndefinedBehaviorSanitizer build in build-asan/
#   deploy/test.sh --tsan       ThreadSanitizer build in build-tsan/ of the server's tests only,
#                               running its concurrency tests (batching, streaming, reload, drain)
set -euo pipefail
cd "$(dirname "$0")/.."

build_dir=build
cmake_args=(-DCMAKE_BUILD_TYPE=RelWithDebInfo)
targets=(all)
tests=()
for arg in "$@"; do
  case "$arg" in
    --sanitize)
      build_dir=build-asan
      cmake_args=(-DCMAKE_BUILD_TYPE=Debug -DVICX_SANITIZE=ON)
      # LeakSanitizer's exit-time tracer has crashed ("Tracer caught signal 11") after a test
      # had passed, on a loaded machine; a test that fails is run once more, and both
      # attempts stay in the log. A real failure fails twice.
      tests=(--repeat until-pass:2)
      ;;
    --tsan)
      build_dir=build-tsan
      cmake_args=(-DCMAKE_BUILD_TYPE=Debug -DVICX_TSAN=ON -DVICX_BUILD_BENCHMARKS=OFF
                  -DVICX_WITH_TRAINER=OFF)
      targets=(vicx_server_test)
      # The deadline and cancel tests are left out: they count on the server seeing a call
      # within 30 ms, which TSan's slowdown does not leave (they run in the other two builds).
      tests=(-R "^(WindowBatcherTest|StreamWorkersTest|ServerTest\\.(Concurrent|Streaming|HotReload|Shutdown|RequestsBeyond|HealthIsServing|ACorrupt|AQuietStream|ABurstOfQuietStreams))")
      # Debian's gRPC, protobuf and Abseil are not instrumented: TSan cannot see their
      # synchronisation, so reports from inside them are suppressed (tests/tsan.supp).
      export TSAN_OPTIONS="suppressions=$PWD/tests/tsan.supp halt_on_error=1 second_deadlock_stack=1"
      ;;
    *) echo "test.sh: unknown argument '$arg'" >&2; exit 2 ;;
  esac
done

bash deploy/install-deps.sh
cmake -S . -B "$build_dir" -G Ninja "${cmake_args[@]}"
cmake --build "$build_dir" -j "$(nproc)" --target "${targets[@]}"
ctest --test-dir "$build_dir" --output-on-failure -j "$(nproc)" "${tests[@]}"
