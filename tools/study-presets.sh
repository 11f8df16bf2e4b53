# Sourced by the study scripts: their options, the presets' seeds, and
# simulating a preset or scenario file once (a log that exists is reused;
# sim and variant need $bin).
#
# validate, slope and newsite offset their seeds inside the preset, so a
# scenario file dumped from them needs the offset seed to draw the same
# terrain and the same noise.
# --bin DIR, --data DIR, --out DIR into bin, data, out (the caller's
# defaults stand for what is not given); without --bin, set up and build;
# then the clock that say() reports against.
study_setup() {  # script-name args...
  local name=$1
  shift
  while [ $# -gt 0 ]; do
    case "$1" in
      --bin | --data | --out)
        [ $# -ge 2 ] || { echo "$name: $1 needs a directory" >&2; exit 1; }
        case "$1" in --bin) bin="$2" ;; --data) data="$2" ;; --out) out="$2" ;; esac
        shift ;;
      *) echo "$name: unknown option $1 (use --bin DIR, --data DIR, --out DIR)" >&2; exit 1 ;;
    esac
    shift
  done
  . tools/default-bin.sh
  [ -n "$bin" ] || r2d_default_bin
  study_start=$(date +%s)
}
say() { echo "== [$(( $(date +%s) - study_start )) s] $*"; }
seed_of() { case "$1" in validate) echo 1001 ;; slope) echo 2001 ;; newsite) echo 4001 ;; *) echo 1 ;; esac; }
sim() {  # scenario-or-preset seed out
  [ -f "$3" ] && { echo "-- $3 exists, reused"; return; }
  "$bin/tools/r2d-sim" --scenario "$1" --seed "$2" --out "$3" --threads 2 --force --quiet
}
# A preset dumped as a scenario file with one line of it changed by sed.
variant() {  # preset sed-expression out.yaml
  "$bin/tools/r2d-sim" --scenario "$1" --dump-scenario "$3.preset" >/dev/null
  sed "$2" "$3.preset" > "$3"
  if cmp -s "$3.preset" "$3"; then
    echo "variant: '$2' changed nothing in the $1 preset" >&2
    return 1
  fi
}
