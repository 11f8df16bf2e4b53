#!/usr/bin/env bash
# The long soak: the suite's fixed-memory replay (tiny with its colour
# stream, the whole onboard pipeline with a model and the rover's
# experience, a 1 000-pose query every second) for MINUTES of simulated time
# (60 unless given; the suite runs 5). It passes when nothing is allocated
# after the first lap and resident memory stays within 1 MB; the line it
# prints (laps, refreshes, replies, allocations, resident memory) is the
# figure to quote.
# Usage: tools/soak.sh [--bin BUILD_DIR] [MINUTES]
set -euo pipefail
cd "$(dirname "$0")/.."
bin="" minutes=60
while [ $# -gt 0 ]; do
  case "$1" in
    --bin) bin="$2"; shift ;;
    -*) echo "soak.sh: unknown option $1 (use --bin BUILD_DIR, then MINUTES)" >&2; exit 1 ;;
    *) minutes="$1" ;;
  esac
  shift
done
. tools/default-bin.sh
[ -n "$bin" ] || r2d_default_bin
test -x "$bin/tests/test_sim_logs" || { echo "soak.sh: no $bin/tests/test_sim_logs (build first)" >&2; exit 1; }
# The tiny log the suite's fixture writes, if the suite has not run yet.
ctest --test-dir "$bin" -R '^sim_tiny_log$' --output-on-failure > /dev/null
start=$(date +%s)
R2D_SOAK_MINUTES="$minutes" "$bin/tests/test_sim_logs" \
  --gtest_filter='SimLogs.LongReplayAllocatesNothingAndKeepsResidentMemoryFlat'
echo "soak.sh: $minutes simulated minutes in $(( $(date +%s) - start )) s wall"
