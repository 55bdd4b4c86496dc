#!/usr/bin/env bash
# Sets up a fresh Debian bookworm machine, builds the `vicx` tool and runs today's main job:
# one scripted-expert episode per task on both embodiments, written as MP4 videos of the RGB
# frames beside the arm-only frames (out/demo/*.mp4, contact strips out/demo/*.png).
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo
cmake --build build -j "$(nproc)" --target vicx
build/bin/vicx demo --out out/demo --embodiment canonical,industrial "$@"
