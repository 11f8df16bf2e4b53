#!/usr/bin/env bash
# The appearance study with the colour's confounders switched off: the
# presets (train; held out: validate, harsh, slope, newsite) simulated again
# with `appearance: {confounders: 0}` - the same terrain, seeds, depth,
# poses and noise, only the colour without patch spread, dust, cast shadows
# and exposure / white-balance error - then `r2d-train study` with the
# appearance rows. Beside the study with the confounders on (tools/study.sh),
# it says how much of what colour could tell the confounders take away.
# About 50 minutes on 2 cores (most of it simulation); logs are reused when
# they exist. Usage: tools/study-confounders.sh [--bin DIR] [--data DIR] [--out DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
bin="" data=out/sim-noconf out=out/study-noconf
. tools/study-presets.sh
study_setup study-confounders.sh "$@"
mkdir -p "$data"

say "simulate the presets with the confounders off"
for s in train validate harsh slope newsite; do
  f="$data/$s-noconf.yaml"
  [ -f "$data/$s-noconf.log" ] || variant "$s" "s/confounders: .*/confounders: 0/" "$f"
  sim "$f" "$(seed_of $s)" "$data/$s-noconf.log"
done
say "colour separability of the training log"
"$bin/tools/r2d-logtool" color-separability --config "$data/train-noconf.log.config.yaml" \
  "$data/train-noconf.log" | tail -1
say "r2d-train study"
paper_in=roll+roll_curv+pitch+pitch_curv+bogie_left+bogie_left_curv+bogie_right+bogie_right_curv
"$bin/trainer/r2d-train" study --train "$data/train-noconf.log" \
  --eval "$data/validate-noconf.log" --eval "$data/harsh-noconf.log" \
  --eval "$data/slope-noconf.log" --eval "$data/newsite-noconf.log" \
  --config "$data/train-noconf.log.config.yaml" --out "$out" --force --exact-subset 0 \
  --row "appearance-only:inputs=appearance,drop=$paper_in"
say "done: $out/study.md"
