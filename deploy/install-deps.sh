#!/usr/bin/env bash
# Installs every Debian (bookworm) package VICX needs to build, test and run.
# Idempotent and non-interactive: packages already present are left alone, and
# `apt-get update` runs at most once per invocation (only when something is missing).
#
#   deploy/install-deps.sh              everything, including the LibTorch trainer
#   deploy/install-deps.sh --no-trainer everything except LibTorch (saves ~1 GB)
set -euo pipefail

with_trainer=1
for arg in "$@"; do
  case "$arg" in
    --no-trainer) with_trainer=0 ;;
    -h|--help) sed -n '2,8p' "$0"; exit 0 ;;
    *) echo "install-deps.sh: unknown argument '$arg' (try --help)" >&2; exit 2 ;;
  esac
done

packages=(
  # toolchain
  build-essential cmake ninja-build ccache pkg-config git clang-format
  # core
  libeigen3-dev libopencv-dev libabsl-dev libspdlog-dev libfmt-dev nlohmann-json3-dev
  libpng-dev zlib1g-dev
  # simulator: MuJoCo (its CMake config needs qhull's headers) and offscreen GL
  libmujoco-dev libqhull-dev libosmesa6-dev libegl-dev libgl-dev libegl-mesa0
  # video files
  ffmpeg
  # retrieval
  libfaiss-dev libopenblas-dev libopenblas0-pthread
  # service
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler prometheus-cpp-dev openssl
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev python3-numpy python3-yaml
  # a gRPC implementation we did not write, for the wire-compatibility test
  python3-grpcio python3-protobuf
)
if [ "$with_trainer" = 1 ]; then
  packages+=(libtorch-dev)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ "${#missing[@]}" -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages already installed"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
echo "install-deps: done"
