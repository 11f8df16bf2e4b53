#!/usr/bin/env bash
# The README's test command: installs what is missing, builds (Release,
# warnings as errors) and runs every test with ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
bash tools/build.sh
ctest --test-dir "${BUILD_DIR:-build}" --output-on-failure -j2
