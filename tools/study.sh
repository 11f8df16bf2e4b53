#!/usr/bin/env bash
# The held-out study behind the README's accuracy figures, from nothing:
# simulates the Mars yard (train; held out: validate, harsh, slope, revisit, and
# newsite, whose sand is another colour) and the
# same routes with a smaller attitude error (0.25 and 0.5 degrees: the
# sensitivity rows), then runs `r2d-train study` with the ablation rows, and
# the planted-signal studies (a known left-bogie signal; pure noise).
# tools/study-confounders.sh is the appearance study with the colour's
# confounders off. About an hour on 2 cores (most of it simulation); logs are reused when
# they exist. Usage: tools/study.sh [--bin DIR] [--data DIR] [--out DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
bin="" data=out/sim out=out/study
. tools/study-presets.sh
study_setup study.sh "$@"
mkdir -p "$data/sens"

say "simulate the presets"
for s in train validate harsh slope revisit newsite; do sim "$s" 1 "$data/$s.log"; done
say "the same routes with a smaller attitude error"
for deg in 0.25 0.5; do
  rad=$(python3 -c "import math; print(math.radians($deg))")
  for s in train validate harsh slope; do
    f="$data/sens/$s-att$deg.yaml"
    variant "$s" "s/pose_att_sigma: .*/pose_att_sigma: $rad/" "$f"
    sim "$f" "$(seed_of $s)" "$data/sens/$s-att$deg.log"
  done
done

say "r2d-train study"
# Which terrain descriptor carries what: each held constant in turn.
drops=()
for d in plane_residual texture max_step relief log_count disagreement; do
  drops+=(--row "ext-no-$d:inputs=extended,drop=$d")
done
# What the appearance descriptors carry (the rows appearance and
# trees-appearance run by themselves when every log has colour): without the
# geometry, without the grain, without the chassis window; with the truth's
# deformation label.
paper_in=roll+roll_curv+pitch+pitch_curv+bogie_left+bogie_left_curv+bogie_right+bogie_right_curv
app=(
  --row "appearance-only:inputs=appearance,drop=$paper_in"
  --row "appearance-no-texture:inputs=appearance,drop=left_texture_rel+right_texture_rel+chassis_texture_rel"
  --row "appearance-no-chassis:inputs=appearance,drop=chassis_r_rel+chassis_g_rel+chassis_e+chassis_texture_rel"
  --row "appearance-truth-label:inputs=appearance,label=truth"
)
sens=()
for deg in 0.25 0.5; do
  d="$data/sens"
  sens+=(--sensitivity "att$deg:$d/train-att$deg.log:$d/validate-att$deg.log,$d/harsh-att$deg.log,$d/slope-att$deg.log")
done
"$bin/trainer/r2d-train" study --train "$data/train.log" \
  --eval "$data/validate.log" --eval "$data/harsh.log" --eval "$data/slope.log" \
  --eval "$data/revisit.log" --eval "$data/newsite.log" \
  --config "$data/train.log.config.yaml" --out "$out" --force \
  --row "before:scaling=std,opt-spacing=0,min-length=0.05,linear=off,calibration=off,fallback=off" \
  --row "uncalibrated:calibration=off" \
  --row "no-fallback:fallback=off" \
  --row "random-subset:opt-spacing=0" \
  --row "plain-scaling:scaling=std" \
  --row "no-linear:linear=off" \
  --row "N1:latent=1" --row "N3:latent=3" --row "m128:inducing=128" \
  --row "truth-label:label=truth" \
  --row "oracle-no-fallback:inputs=oracle,fallback=off" \
  --row "one-share:share-bins=1" --row "spacing-2s:opt-spacing=2" \
  --row "tied:tie=outputs" \
  "${drops[@]}" "${app[@]}" "${sens[@]}"
# As the rover sees ground it drove before: its map shows the ruts.
say "r2d-train study --no-freeze"
"$bin/trainer/r2d-train" study --train "$data/train.log" \
  --eval "$data/validate.log" --eval "$data/harsh.log" --eval "$data/slope.log" \
  --eval "$data/revisit.log" \
  --config "$data/train.log.config.yaml" --out "$out-nofreeze" --force --no-freeze
# Does the fit find a known signal where one is planted, and nothing in
# pure noise? (README "Study": planted signals.)
for p in bogie noise; do
  say "r2d-train study --plant $p"
  "$bin/trainer/r2d-train" study --train "$data/train.log" \
    --eval "$data/validate.log" --eval "$data/harsh.log" --eval "$data/slope.log" \
    --config "$data/train.log.config.yaml" --out "$out-plant-$p" --force --plant "$p" \
    --no-oracle --exact-subset 0 \
    --row "one-share:share-bins=1" --row "spacing-2s:opt-spacing=2" \
    --row "spacing-2s-seed2:opt-spacing=2,seed=2" --row "spacing-2s-seed3:opt-spacing=2,seed=3" \
    --row "seed2:seed=2" --row "seed3:seed=3" --row "tied:tie=outputs" \
    --row "prior0.5:length-prior=0.5"
done
say "done: $out/study.md, $out-nofreeze/study.md, $out-plant-bogie/study.md, $out-plant-noise/study.md"
