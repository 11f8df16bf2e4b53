#!/usr/bin/env bash
# The README's main command: installs what is missing, builds, then runs r2d
# end to end on the built-in synthetic Mars yard:
#  1. r2d-sim drives the rover over the 'harsh' area (soft sand, loose rock
#     piles) and logs depth, pose, encoders and ground truth;
#  2. r2d-onboard replays that log in-process (deterministic);
#  3. the same log goes live over LCM: lcm-logplayer -> r2d-onboard ->
#     lcm-logger (UDP multicast, ttl=0: this host only);
#  4. a log with deliberately malformed messages shows each one rejected
#     under its reason;
#  5. the rigid-terrain stage: r2d-train learns the Kin-GP-VE kernel from a
#     second, held-out drive ('validate') and scores DEM-Kin and Kin-GP-VE
#     against what the rover experienced on the harsh area.
# Everything lands in out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
bash tools/build.sh
bin=build
out=out/demo
mkdir -p "$out"

echo
echo "== 1. simulate the Mars yard (scenario 'harsh', seed 1)"
"$bin/tools/r2d-sim" --scenario harsh --seed 1 --out "$out/marsyard.log" --force
cfg="$out/marsyard.log.config.yaml"   # the default config at the simulated camera rate

echo
echo "== 2. deterministic in-process replay through r2d-onboard"
"$bin/onboard/r2d-onboard" --config "$cfg" --replay "$out/marsyard.log" \
  --out "$out/replay-status.log" --force --quiet
"$bin/tools/r2d-logtool" summary --config "$cfg" "$out/replay-status.log"

echo
echo "== 3. live: lcm-logplayer (4x speed) -> r2d-onboard -> lcm-logger"
url="udpm://239.255.76.67:7671?ttl=0&recv_buf_size=4194304"  # own port: no clash with a rover
rm -f "$out/live-status.log"
lcm-logger --lcm-url="$url" -c R2D_STATUS -q -f "$out/live-status.log" &
logger=$!
"$bin/onboard/r2d-onboard" --config "$cfg" --lcm-url "$url" --quiet &
onboard=$!
trap 'kill $logger $onboard 2>/dev/null || true' EXIT
sleep 1
lcm-logplayer --lcm-url="$url" -s 4 "$out/marsyard.log"
sleep 0.5
kill -TERM $onboard && wait $onboard
sleep 0.3
kill -INT $logger && wait $logger || true
trap - EXIT
"$bin/tools/r2d-logtool" summary --config "$cfg" "$out/live-status.log"

echo
echo "== 4. malformed input: 3 s of flat-ground traffic plus 5 damaged messages"
"$bin/tools/r2d-logtool" synth --config config/r2d-default.yaml --out "$out/faults.log" \
  --duration 3 --png --faults --force
"$bin/onboard/r2d-onboard" --config config/r2d-default.yaml --replay "$out/faults.log" \
  --out "$out/faults-status.log" --force

echo
echo "== 5. rigid-terrain prediction: kernel learnt on 'validate', scored on 'harsh'"
"$bin/tools/r2d-sim" --scenario validate --seed 1 --out "$out/validate.log" --force --quiet
"$bin/trainer/r2d-train" kernel --log "$out/validate.log" --config "$out/validate.log.config.yaml" \
  --out "$out/kin_gp_ve.yaml" --force --quiet
"$bin/trainer/r2d-train" rigid-eval --kernel "$out/kin_gp_ve.yaml" --log "$out/marsyard.log" \
  --config "$cfg" --quiet | tee "$out/rigid-eval.txt"

echo
echo "demo done: outputs in $out/ (true terrain before/after: $out/marsyard.log.*.r2dterrain)"
