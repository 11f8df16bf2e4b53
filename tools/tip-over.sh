#!/usr/bin/env bash
# The tip-over scenario's figures (README "The tip-over scenario"): the
# flank of tools/sim/scenarios/tip-over.yaml simulated at seeds 1-3, a model
# fitted on the train preset (seed 1) with fit's defaults and again with
# --no-fallback, and r2d-logtool hazard-check on each flank log rigid only
# and with each model. About 25 minutes on 2 cores; logs and models are
# reused when they exist. Usage: tools/tip-over.sh [--bin DIR] [--data DIR] [--out DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
bin="" data=out/sim out=out/tip-over
. tools/study-presets.sh
study_setup tip-over.sh "$@"
mkdir -p "$data" "$out"

say "simulate train and the flank at seeds 1-3"
sim train 1 "$data/train.log"
for s in 1 2 3; do sim tools/sim/scenarios/tip-over.yaml "$s" "$data/tip-over-$s.log"; done
say "fit on train: defaults, and without the fallback"
for v in model model-nofb; do
  [ -d "$out/$v" ] && { echo "-- $out/$v exists, reused"; continue; }
  extra=()
  [ $v = model-nofb ] && extra=(--no-fallback)
  "$bin/trainer/r2d-train" fit --log "$data/train.log" --config "$data/train.log.config.yaml" \
    --out "$out/$v" --threads 2 "${extra[@]}" > "$out/$v.fit.txt" 2>&1
done
for s in 1 2 3; do
  log="$data/tip-over-$s.log"
  for v in rigid model model-nofb; do
    say "hazard-check: seed $s, $v"
    model=()
    [ $v = rigid ] || model=(--model "$out/$v")
    "$bin/tools/r2d-logtool" hazard-check --horizon 6 --config "$log.config.yaml" "${model[@]}" \
      "$log" | tee "$out/seed$s-$v.txt"
  done
done
say "done: $out/seed*-*.txt"
