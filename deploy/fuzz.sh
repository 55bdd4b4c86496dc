#!/usr/bin/env bash
# Builds the fuzz targets with clang + libFuzzer (+ ASan, UBSan) in build-fuzz/ and fuzzes each
# for a bounded time, starting from the committed corpus (tests/fuzz/corpus/<target>, never
# modified: new inputs go to build-fuzz/corpus/<target>). Exits non-zero on the first crash,
# leak, timeout or out-of-memory; the input that did it is left in build-fuzz/artifacts/.
#   deploy/fuzz.sh                  every target, 30 s each
#   deploy/fuzz.sh --seconds 300    longer
#   deploy/fuzz.sh --target store   one target
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=30
targets=(frames model calibration store http_plan encoder segmenter)
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --target) targets=("$2"); shift 2 ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
    *) echo "fuzz.sh: unknown argument '$1' (try --help)" >&2; exit 2 ;;
  esac
done
case "$seconds" in ''|*[!0-9]*) echo "fuzz.sh: --seconds: not a whole number" >&2; exit 2 ;; esac

build=build-fuzz
mkdir -p "$build"
CC=clang CXX=clang++ cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Debug \
  -DVICX_FUZZ=ON -DVICX_BUILD_BENCHMARKS=OFF -DVICX_WITH_TRAINER=OFF > "$build/cmake.log"
cmake --build "$build" --target fuzzers -j "$(nproc)"

mkdir -p "$build/artifacts"
for t in "${targets[@]}"; do
  seeds="tests/fuzz/corpus/$t"
  [ -d "$seeds" ] || { echo "fuzz.sh: no corpus $seeds" >&2; exit 2; }
  mkdir -p "$build/corpus/$t"
  echo "fuzz.sh: $t for ${seconds} s"
  # -rss_limit_mb bounds one input's memory (decompression bombs); -timeout one input's time.
  log="$build/fuzz-$t.log"
  rc=0
  "$build/tests/fuzz/fuzz_$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
    -max_len=65536 -print_final_stats=1 -artifact_prefix="$build/artifacts/$t-" \
    "$build/corpus/$t" "$seeds" > "$log" 2>&1 || rc=$?
  grep -E "^(Done [0-9]+ runs|stat::number_of_executed_units|stat::peak_rss_mb|#[0-9]+ +INITED)" "$log" || true
  if [ "$rc" -ne 0 ]; then
    tail -n 60 "$log" >&2
    echo "fuzz.sh: $t FAILED (exit $rc); reproduce: $build/tests/fuzz/fuzz_$t $build/artifacts/$t-*" >&2
    exit 1
  fi
done
echo "fuzz.sh: ${#targets[@]} targets, ${seconds} s each, no crash"
