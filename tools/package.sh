#!/usr/bin/env bash
# Debian packages of r2d, and their install test on a clean Debian root.
#
#   bash tools/package.sh            r2d-onboard, r2d-ground, r2d-dev .deb files
#                                    from the build in ${BUILD_DIR:-build}
#                                    into BUILD/packages
#   bash tools/package.sh --test     also: make a clean Debian bookworm root with
#                                    debootstrap (minbase) in BUILD/deb-root,
#                                    install the packages there with apt-get, run
#                                    the installed programs, and build the planner
#                                    example against the installed r2d-dev
#
# The install test needs root (chroot) and Debian's package mirror.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
build=$(realpath "${BUILD_DIR:-build}")
test=0
case "${1:-}" in
  "") ;;
  --test) test=1 ;;
  *) echo "package.sh: unknown option $1 (use --test)" >&2; exit 1 ;;
esac
[ -f "$build/CPackConfig.cmake" ] || { echo "package.sh: no configured build in $build (bash tools/build.sh)" >&2; exit 1; }

echo "== packages from $build"
cmake --build "$build"
rm -rf "$build/packages"
(cd "$build" && cpack -G DEB -B "$build/packages" > "$build/packages.txt") ||
  { cat "$build/packages.txt"; exit 1; }
rm -rf "$build/packages/_CPack_Packages"
debs=("$build"/packages/*.deb)
[ ${#debs[@]} = 3 ] || { echo "package.sh: expected 3 packages, got ${#debs[@]}" >&2; exit 1; }
for d in "${debs[@]}"; do
  echo "-- $(basename "$d") ($(du -k "$d" | cut -f1) kB)"
  dpkg-deb -f "$d" Depends | sed 's/^/   Depends: /'
done
[ $test = 1 ] || exit 0

bash tools/setup.sh debootstrap
chroot_dir="$build/deb-root"
mirror=${R2D_DEBIAN_MIRROR:-http://deb.debian.org/debian}
start=$(date +%s)
echo "== a clean Debian bookworm root: debootstrap --variant=minbase into $chroot_dir"
umount -R "$chroot_dir/proc" 2>/dev/null || true
rm -rf "$chroot_dir"
debootstrap --variant=minbase bookworm "$chroot_dir" "$mirror" > "$build/debootstrap.txt" 2>&1 ||
  { tail -20 "$build/debootstrap.txt"; exit 1; }
mount -t proc proc "$chroot_dir/proc"
trap 'umount "$chroot_dir/proc" 2>/dev/null || true' EXIT
mkdir -p "$chroot_dir/debs"
cp "${debs[@]}" "$chroot_dir/debs/"
cp "$root/tools/examples/planner_stub/CMakeLists.txt" "$root/tools/examples/planner_stub/planner_stub.cpp" \
  "$chroot_dir/debs/"
in_root() { chroot "$chroot_dir" /usr/bin/env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin HOME=/root \
  DEBIAN_FRONTEND=noninteractive "$@"; }
# No pseudo-terminal in the root: apt must not ask dpkg for one.
apt=(apt-get -o Dpkg::Use-Pty=0)
echo "   $(( $(date +%s) - start )) s; $(in_root dpkg-query -W -f='.\n' | wc -l) packages in the root"

echo "== apt-get install ./r2d-onboard_*.deb (alone: its dependencies come from the mirror)"
in_root "${apt[@]}" update -qq
in_root sh -c 'cd /debs && apt-get -o Dpkg::Use-Pty=0 install -y -qq ./r2d-onboard_*.deb' > "$build/apt-onboard.txt" ||
  { tail -20 "$build/apt-onboard.txt"; exit 1; }
echo "   $(grep -c '^Setting up' "$build/apt-onboard.txt") packages set up"
in_root r2d-onboard --help > "$build/onboard-help.txt"
head -1 "$build/onboard-help.txt"
# The installed program is the release its package says it is.
version=$(in_root dpkg-query -W -f='${Version}' r2d-onboard)
in_root r2d-onboard --version | tee "$build/onboard-version.txt" | sed 's/^/   /'
grep -q "^r2d-onboard ${version%-*} " "$build/onboard-version.txt"
in_root dpkg-query -W -f='   conffiles: ${Conffiles}\n' r2d-onboard
in_root test -f /usr/lib/systemd/system/r2d-onboard.service
# A replay from the installed paths, of a log made by the build's r2d-logtool.
"$build/tools/r2d-logtool" synth --config "$root/config/r2d-default.yaml" --out "$chroot_dir/tmp/synth.log" \
  --duration 6 --png --force
in_root r2d-onboard --config /etc/r2d/r2d.yaml --replay /tmp/synth.log --out /tmp/replay.log

echo "== apt-get install ./r2d-ground_*.deb ./r2d-dev_*.deb, and cmake and g++ for the example"
in_root sh -c 'cd /debs && apt-get -o Dpkg::Use-Pty=0 install -y -qq ./r2d-ground_*.deb ./r2d-dev_*.deb \
  cmake g++ make' \
  > "$build/apt-rest.txt" || { tail -20 "$build/apt-rest.txt"; exit 1; }
echo "   $(grep -c '^Setting up' "$build/apt-rest.txt") packages set up"
in_root r2d-logtool summary --config /etc/r2d/r2d.yaml /tmp/replay.log > "$build/replay-summary.txt"
sed -n 2,5p "$build/replay-summary.txt"
grep -q "^R2D_TRAVERSABILITY " "$build/replay-summary.txt"
in_root r2d-logtool synth --config /etc/r2d/r2d.yaml --out /tmp/synth2.log --duration 2 --force
in_root r2d-train --help > /dev/null
in_root r2d-sim --help > /dev/null
# The planner example, built against /usr (r2d-dev) and answered live by the
# installed r2d-onboard (lcm-logplayer comes with liblcm-dev).
in_root cmake -S /debs -B /tmp/stub > /dev/null
in_root cmake --build /tmp/stub > /dev/null
in_root sh -c 'url="udpm://239.255.76.67:7685?ttl=0&recv_buf_size=4194304"
  r2d-onboard --config /etc/r2d/r2d.yaml --lcm-url "$url" --quiet & onboard=$!
  /tmp/stub/planner_stub --config /etc/r2d/r2d.yaml --lcm-url "$url" --timeout 30 > /tmp/stub.txt 2>&1 & stub=$!
  sleep 0.5; lcm-logplayer --lcm-url="$url" /tmp/synth.log > /dev/null & player=$!
  wait $stub; rc=$?; kill $player 2>/dev/null; kill -TERM $onboard; wait $onboard; cat /tmp/stub.txt; exit $rc' |
  sed 's/^/   /'
if in_root test -x /usr/bin/python3; then  # not in minbase; the example's dependencies bring it
  in_root python3 -c 'import r2d; print("   python bindings:", r2d.traversability_map_t.__module__)'
fi

echo "== apt-get remove r2d-onboard: its configuration stays until purged"
in_root "${apt[@]}" remove -y -qq r2d-onboard > /dev/null
in_root test -f /etc/r2d/r2d.yaml
in_root "${apt[@]}" purge -y -qq r2d-onboard > /dev/null
in_root test ! -e /etc/r2d/r2d.yaml
echo "== packages installed and ran on a clean Debian root in $(( $(date +%s) - start )) s"
