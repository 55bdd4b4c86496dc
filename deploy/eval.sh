#!/usr/bin/env bash
# The main job: closed-loop VICX evaluated end to end on the embedded default, printing the
# paper-style tables. Sets up a fresh Debian bookworm machine, builds vicx, vicx-server and
# vicx-videogen, builds the reference pool once (the paper's training split of expert episodes,
# resumable), then runs `vicx eval`, which starts vicx-server and vicx-videogen locally and
# talks to them over loopback gRPC. Results: out/eval/ (runs.jsonl, tables, charts).
#   bash deploy/eval.sh --quick          a few minutes: 3 tasks, 2 seeds, canonical
#   bash deploy/eval.sh                  the full default grid (1,600 runs: 21 min on 2 cores)
# Extra flags go to `vicx eval` (e.g. --server HOST:PORT, --planner grpc://HOST:PORT).
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo
cmake --build build -j "$(nproc)" --target vicx vicx-server vicx-videogen
workers=$(( $(nproc) < 8 ? $(nproc) : 8 ))
if [ ! -f out/store-canonical/manifest.json ]; then
  build/bin/vicx collect --out out/train-canonical --workers "$workers"
  build/bin/vicx index build --dataset out/train-canonical --out out/store-canonical
fi
out=out/eval
for a in "$@"; do [ "$a" = "--quick" ] && out=out/eval-quick; done
build/bin/vicx eval --store out/store-canonical --out "$out" --workers "$workers" "$@"
