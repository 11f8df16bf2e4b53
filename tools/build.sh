#!/usr/bin/env bash
# Configures and builds r2d in BUILD_DIR (default build/): Release, warnings
# as errors. Extra arguments go to cmake's configure step.
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${BUILD_DIR:-build}
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Release -DR2D_WERROR=ON "$@" >/dev/null
cmake --build "$build_dir" -j"$(nproc)"
