#!/usr/bin/env bash
# Builds and runs the example consumers against an *installed* r2d:
#
#   bash tools/examples/check.sh PREFIX [WORKDIR]
#
# 1. planner_stub (C++, find_package(r2d) from PREFIX) against the installed
#    r2d-onboard, live over UDP multicast with ttl=0 on a port of its own:
#    r2d-logtool synth -> lcm-logplayer -> r2d-onboard -> planner_stub;
# 2. map_to_png.py with the installed Python bindings and PyPI's lcm and
#    numpy (in a virtual environment): a traversability map from a replay
#    log of the installed r2d-onboard into numpy, and a PNG.
# Nothing from the source or build tree is used but the examples' sources.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
prefix="$(realpath "${1:?usage: check.sh PREFIX [WORKDIR]}")"
work="$(realpath -m "${2:-$prefix/../examples-check}")"
rm -rf "$work"
mkdir -p "$work"
cfg="$prefix/etc/r2d/r2d.yaml"
for f in "$prefix/bin/r2d-onboard" "$prefix/bin/r2d-logtool" "$cfg" "$prefix/lib/cmake/r2d/r2dConfig.cmake"; do
  [ -e "$f" ] || { echo "check.sh: $f is not installed" >&2; exit 1; }
done

unit="$prefix/lib/systemd/system/r2d-onboard.service"
if command -v systemd-analyze > /dev/null; then
  echo "== systemd-analyze verify $unit"
  # Unknown keys are only warned about: any output at all fails.
  msgs=$(systemd-analyze verify "$unit" 2>&1) || { echo "$msgs" >&2; exit 1; }
  [ -z "$msgs" ] || { echo "$msgs" >&2; exit 1; }
fi

echo "== planner_stub: configure and build against $prefix"
cmake -S "$here/planner_stub" -B "$work/planner_stub" -G Ninja -DCMAKE_PREFIX_PATH="$prefix" \
  -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF > "$work/configure.txt"
found=$(sed -n 's/^r2d_DIR:PATH=//p' "$work/planner_stub/CMakeCache.txt")
[ "$found" = "$prefix/lib/cmake/r2d" ] ||
  { echo "check.sh: find_package(r2d) found $found, not $prefix/lib/cmake/r2d" >&2; exit 1; }
cmake --build "$work/planner_stub"
# The include path must come from the install tree, not the source or build tree.
if grep -E -- "(-I|-isystem )[^ ]*/(onboard|lcmtypes/cpp)( |$)" "$work/planner_stub/build.ninja"; then
  echo "check.sh: planner_stub was built with r2d's source or build tree on its include path" >&2
  exit 1
fi

echo "== planner_stub against the installed r2d-onboard (live, ttl=0)"
"$prefix/bin/r2d-logtool" synth --config "$cfg" --out "$work/synth.log" --duration 8 --png
url="udpm://239.255.76.67:7683?ttl=0&recv_buf_size=4194304"
"$prefix/bin/r2d-onboard" --config "$cfg" --lcm-url "$url" --quiet &
onboard=$!
rm -f "$work/plans.csv"
"$work/planner_stub/planner_stub" --config "$cfg" --lcm-url "$url" --timeout 30 --maps 100 \
  --idle 4 --plans-out "$work/plans.csv" > "$work/stub.txt" 2>&1 &
stub=$!
trap 'kill $onboard $stub 2>/dev/null || true' EXIT
sleep 0.5
lcm-logplayer --lcm-url="$url" "$work/synth.log" > /dev/null &
player=$!
stub_rc=0
wait $stub || stub_rc=$?
kill $player 2>/dev/null || true
wait $player 2>/dev/null || true
kill -TERM $onboard
wait $onboard
trap - EXIT
cat "$work/stub.txt"
[ $stub_rc = 0 ] || { echo "check.sh: planner_stub exited $stub_rc" >&2; exit 1; }
# Three answers: two at the map's centre, one far outside it (unknown).
grep -Eq "^ +[0-9.-]+ +[0-9.-]+ +0\.0  (ok|rigid-only) " "$work/stub.txt"
grep -Eq "^ +1[0-9]{3}\.[0-9]+ .* unknown " "$work/stub.txt"
# A plan on each map as it arrived (at least four of the 8 s at 1 Hz), and a
# path found on the flat yard once the map reaches past the rover's own unseen
# ground (how soon depends on when the first map came: timing).
grep -Eq "^re-planned ([3-9]|[1-9][0-9]+) times on [0-9]+ maps, [1-9][0-9]* paths found" \
  "$work/stub.txt"
grep -Eq "^paths checked pose by pose with r2d's exact-at-pose verdicts: [1-9][0-9]* safe, 0 unsafe" \
  "$work/stub.txt"
# The paths it found, written for r2d-train report --plans: the format line,
# the columns, and a pose of a plan per row.
head -1 "$work/plans.csv" | grep -q "^# r2d planned paths, format 1"
sed -n 2p "$work/plans.csv" | grep -qx "plan,map_utime,x,y,heading"
grep -Eq "^[1-9][0-9]*,[0-9]+,-?[0-9.]+,-?[0-9.]+,-?[0-9.]+$" "$work/plans.csv"

echo "== map_to_png.py with the installed Python bindings and PyPI's lcm"
python3 -m venv "$work/venv"
"$work/venv/bin/pip" install --quiet --disable-pip-version-check lcm numpy
"$prefix/bin/r2d-onboard" --config "$cfg" --replay "$work/synth.log" --out "$work/replay.log" --quiet
PYTHONPATH="$prefix/lib/python3/dist-packages" "$work/venv/bin/python" "$here/map_to_png.py" \
  "$work/replay.log" "$work/map.png"
# A real PNG of the size the map gives (three panels of 4 px per node).
"$work/venv/bin/python" - "$work/map.png" <<'EOF'
import struct, sys
data = open(sys.argv[1], "rb").read()
assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
w, h = struct.unpack(">II", data[16:24])
assert w > h > 0, (w, h)
print(f"check: {sys.argv[1]} is a {w} x {h} PNG")
EOF
echo "== example consumers passed"
