#!/usr/bin/env bash
# The main job: closed-loop VICX evaluated end to end on the embedded default, printing the
# paper-style tables. Sets up a fresh Debian bookworm machine, builds vicx, vicx-server and
# vicx-videogen, builds the reference pool (the default dataset of expert episodes, resumable;
# rebuilt when that dataset changes), then runs `vicx eval`, which starts vicx-server and
# vicx-videogen locally and talks to them over loopback gRPC. Results: out/eval/ (runs.jsonl,
# tables, charts).
#   bash deploy/eval.sh --quick          a few minutes: 3 tasks, 2 seeds, canonical
#   bash deploy/eval.sh                  the full default grid (1,600 runs: 21 min on 2 cores)
# Extra flags go to `vicx eval` (e.g. --server HOST:PORT, --planner grpc://HOST:PORT).
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo
cmake --build build -j "$(nproc)" --target vicx vicx-server vicx-videogen
workers=$(( $(nproc) < 8 ? $(nproc) : 8 ))
# The pool is the default dataset: collecting again only adds what the current default lacks
# (seconds when complete), and the store is rebuilt whenever the dataset it was built from is
# not the one on disk (a pool from an older default would lack tasks the model trained on).
build/bin/vicx collect --out out/train-canonical --workers "$workers"
source_sha=$(sha256sum out/train-canonical/manifest.json | cut -d' ' -f1)
stamp=out/store-canonical.dataset-sha256
if [ ! -f out/store-canonical/manifest.json ] || [ "$(cat "$stamp" 2>/dev/null)" != "$source_sha" ]; then
  rm -rf out/store-canonical "$stamp"
  build/bin/vicx index build --dataset out/train-canonical --out out/store-canonical --shards 4
  echo "$source_sha" > "$stamp.tmp" && mv "$stamp.tmp" "$stamp"
fi
out=out/eval
for a in "$@"; do [ "$a" = "--quick" ] && out=out/eval-quick; done
build/bin/vicx eval --store out/store-canonical --out "$out" --workers "$workers" "$@"
