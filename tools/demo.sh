#!/usr/bin/env bash
# The README's main command: installs what is missing, builds, then runs r2d
# end to end on the built-in synthetic Mars yard:
#  1. r2d-sim drives three traverses: 'train' (three areas), 'validate' (a
#     held-out area) and 'harsh' (soft sand, loose rock piles), logging depth,
#     pose, encoders and ground truth;
#  2. r2d-train fit learns the Kin-GP-VE kernel and the R2D-TTE model from
#     'train' only (NLopt), into a versioned model directory;
#  3. r2d-onboard loads the model and replays 'validate' and 'harsh'
#     in-process (deterministic): elevation map, DEM-Kin, Kin-GP-VE,
#     curvature and R2D-TTE over the region ahead, published as
#     traversability maps;
#  4. live: lcm-logplayer -> r2d-onboard (with the model) -> lcm-logger over
#     UDP multicast with ttl=0 (this host only); every message accepted; the
#     example planner plans over each map's hazard layer as it arrives and
#     reports the worst tip-over margin the simulator's truth drove;
#  5. a log with deliberately malformed messages: each rejected under its
#     reason, the process keeps going (its flat ground also sends colour,
#     fused beside depth);
#  6. r2d-train report: the RMSE tables (DEM-Kin, Kin-GP-VE, R2D-TTE; rigid
#     vs deformable), figures as PNG and out/demo/report/report.md;
#  7. r2d-train study --quick: the held-out study in short (block-bootstrap
#     intervals, the do-no-harm / calibration / P(deform) checks, the oracle)
#     in out/demo/study/study.md. The full study: tools/study.sh.
#
# Options: --tiny   the reduced demo CI runs (three short 'tiny' traverses,
#                   a small fit);
#          --bin D  use the programs already built in D (no setup, no build);
#          --out D  outputs (default out/demo, or out/demo-tiny with --tiny).
set -euo pipefail
cd "$(dirname "$0")/.."
tiny=0 bin="" out=""
while [ $# -gt 0 ]; do
  case "$1" in
    --tiny) tiny=1 ;;
    --bin) bin="$2"; shift ;;
    --out) out="$2"; shift ;;
    *) echo "demo.sh: unknown option $1 (use --tiny, --bin DIR, --out DIR)" >&2; exit 1 ;;
  esac
  shift
done
. tools/default-bin.sh
[ -n "$bin" ] || r2d_default_bin
if [ -z "$out" ]; then out=out/demo; [ $tiny = 1 ] && out=out/demo-tiny; fi
mkdir -p "$out"
start=$(date +%s)
step() { echo; echo "== [$(( $(date +%s) - start )) s] $*"; }

if [ $tiny = 1 ]; then
  scen=(tiny tiny tiny) seeds=(1 2 3) live_speed=2
  fit_opts=(--inducing 24 --opt-points 200 --restarts 2 --max-evals 40)
  quiet=--quiet
else
  scen=(train validate harsh) seeds=(1 1 1) live_speed=4
  fit_opts=(--inducing 64 --opt-points 2000 --restarts 2 --max-evals 80)
  quiet=""
fi
names=(train validate harsh)

step "1. simulate the Mars yard: ${scen[*]} (progress on stderr)"
for i in 0 1 2; do
  echo "-- ${names[$i]}: scenario ${scen[$i]}, seed ${seeds[$i]}"
  "$bin/tools/r2d-sim" --scenario "${scen[$i]}" --seed "${seeds[$i]}" --out "$out/${names[$i]}.log" \
    --threads 2 --force $quiet
done
# Each log's config is the default at that log's simulated camera rate.
cfg_of() { echo "$out/$1.log.config.yaml"; }

step "2. fit the model on 'train' only: r2d-train fit ${fit_opts[*]}"
"$bin/trainer/r2d-train" fit --log "$out/train.log" --config "$(cfg_of train)" --out "$out/model" \
  "${fit_opts[@]}" --threads 2 --force

step "3. r2d-onboard with the model: in-process replays of 'validate' and 'harsh'"
for n in validate harsh; do
  "$bin/onboard/r2d-onboard" --config "$(cfg_of $n)" --model "$out/model" --replay "$out/$n.log" \
    --out "$out/onboard-$n.log" --force --quiet
  echo "-- $n: $("$bin/tools/r2d-logtool" summary --config "$(cfg_of $n)" "$out/onboard-$n.log" |
    grep -E '^R2D_(TRAVERSABILITY|ELEVATION|STATUS) ' | awk '{printf "%s %s messages; ", $1, $2}')"
done

step "4. live: lcm-logplayer (${live_speed}x) -> r2d-onboard --model -> lcm-logger, on 'harsh'"
url="udpm://239.255.76.67:7671?ttl=0&recv_buf_size=4194304"  # own port: no clash with a rover
rm -f "$out/live-outputs.log"
lcm-logger --lcm-url="$url" -c 'R2D_STATUS|R2D_TRAVERSABILITY' -q -f "$out/live-outputs.log" &
logger=$!
"$bin/onboard/r2d-onboard" --config "$(cfg_of harsh)" --model "$out/model" --lcm-url "$url" --quiet &
onboard=$!
# The planner: a goal 3 m ahead of the rover, re-planned on every map.
rm -f "$out/plans.csv"
"$bin/tools/planner_stub" --config "$(cfg_of harsh)" --lcm-url "$url" --maps 100000 --idle 15 \
  --follow --goal-ahead 3 --plans-out "$out/plans.csv" \
  --timeout 3600 > "$out/planner.txt" 2>&1 &
planner=$!
trap 'kill $logger $onboard $planner 2>/dev/null || true' EXIT
sleep 1
lcm-logplayer --lcm-url="$url" -s "$live_speed" "$out/harsh.log"
sleep 1
wait $planner
kill -TERM $onboard && wait $onboard
sleep 0.3
kill -INT $logger && wait $logger || true
trap - EXIT
"$bin/tools/r2d-logtool" summary --config "$(cfg_of harsh)" "$out/live-outputs.log"
echo "-- the planner over the hazard layer ($out/planner.txt):"
grep -E "^(goal|re-planned|paths checked|the simulator)" "$out/planner.txt"
grep -E "^plan " "$out/planner.txt" | awk '{found += ($5 != "none")} END {print "   paths found on " found " of " NR " maps"}'

step "5. malformed input: 3 s of flat-ground traffic (depth and colour) plus 5 damaged messages"
"$bin/tools/r2d-logtool" synth --config config/r2d-default.yaml --out "$out/faults.log" \
  --duration 3 --png --color --faults --force
"$bin/onboard/r2d-onboard" --config config/r2d-default.yaml --replay "$out/faults.log" \
  --out "$out/faults-status.log" --force

step "6. report: RMSE tables and figures for 'validate' and 'harsh'"
"$bin/trainer/r2d-train" report --model "$out/model" --config "$(cfg_of validate)" \
  --log "$out/validate.log" --onboard "$out/onboard-validate.log" \
  --log "$out/harsh.log" --onboard "$out/onboard-harsh.log" --plans "$out/plans.csv" \
  --out "$out/report" --force | tee "$out/report.txt"

step "7. the held-out study, quick: intervals, do-no-harm and calibration checks, the oracle"
"$bin/trainer/r2d-train" study --quick --train "$out/train.log" --eval "$out/validate.log" \
  --eval "$out/harsh.log" --config "$(cfg_of train)" --out "$out/study" --force $quiet
sed -n '/^## Criteria/,/^## Held out/p' "$out/study/study.md" | grep -v '^## Held out' | cut -c1-160

echo
echo "demo done in $(( $(date +%s) - start )) s: open $out/report/report.md and $out/study/study.md"
