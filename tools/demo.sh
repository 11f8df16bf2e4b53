#!/usr/bin/env bash
# The README's main command: installs what is missing, builds, then runs r2d
# end to end on a synthetic traverse - a log of depth frames, poses and
# chassis encoders (with a few malformed messages mixed in) goes through
# r2d-onboard, first replayed in-process, then live over LCM with the real
# lcm-logplayer and lcm-logger. Outputs land in out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
bash tools/build.sh
bin=build
out=out/demo
cfg=config/r2d-default.yaml
mkdir -p "$out"

echo
echo "== 1. synthetic traverse: 10 s over flat ground, PNG depth, 5 malformed messages"
"$bin/tools/r2d-logtool" synth --config "$cfg" --out "$out/traverse.log" --duration 10 \
  --png --faults --seed 1 --force

echo
echo "== 2. deterministic in-process replay through r2d-onboard"
"$bin/onboard/r2d-onboard" --config "$cfg" --replay "$out/traverse.log" \
  --out "$out/replay-status.log" --force

echo
echo "== 3. live: lcm-logplayer -> r2d-onboard -> lcm-logger (UDP multicast, ttl=0)"
url="udpm://239.255.76.67:7671?ttl=0&recv_buf_size=4194304"  # own port: no clash with a rover
rm -f "$out/live-status.log"
lcm-logger --lcm-url="$url" -c R2D_STATUS -q -f "$out/live-status.log" &
logger=$!
"$bin/onboard/r2d-onboard" --config "$cfg" --lcm-url "$url" --quiet &
onboard=$!
trap 'kill $logger $onboard 2>/dev/null || true' EXIT
sleep 1
lcm-logplayer --lcm-url="$url" "$out/traverse.log"
sleep 0.5
kill -TERM $onboard && wait $onboard
sleep 0.3
kill -INT $logger && wait $logger || true
trap - EXIT
"$bin/tools/r2d-logtool" summary --config "$cfg" "$out/live-status.log"

echo
echo "demo done: logs in $out/ (inspect with: $bin/tools/r2d-logtool summary --config $cfg LOG)"
