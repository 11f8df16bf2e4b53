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
# A cross build (BUILD_DIR=build-arm64, tools/cross-arm64.sh) gives arm64
# packages: their Depends are the native packages' (${NATIVE_BUILD_DIR:-build}/
# packages, made first), once every program and library is shown to need the
# same shared libraries in both builds. --test then makes an arm64 root with
# mmdebstrap and runs the same test in it under qemu-user-static (registered
# with binfmt_misc while the test runs).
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

host_arch=$(dpkg --print-architecture)
cross=0
grep -q '^CMAKE_TOOLCHAIN_FILE:' "$build/CMakeCache.txt" && cross=1
if [ $cross = 1 ]; then
  native=$(realpath "${NATIVE_BUILD_DIR:-build}")
  native_debs=("$native"/packages/*.deb)
  [ -f "${native_debs[0]}" ] ||
    { echo "package.sh: a cross build's packages take their Depends from the native ones: make those first (BUILD_DIR=$native bash tools/package.sh)" >&2; exit 1; }
  export R2D_DEB_DEPENDS_DIR="$build/cross-depends"
  rm -rf "$R2D_DEB_DEPENDS_DIR"
  mkdir -p "$R2D_DEB_DEPENDS_DIR"
  for d in "${native_debs[@]}"; do
    dpkg-deb -f "$d" Depends > "$R2D_DEB_DEPENDS_DIR/$(dpkg-deb -f "$d" Package).depends"
  done
fi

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
arch=$(dpkg-deb -f "${debs[0]}" Architecture)

if [ $cross = 1 ]; then
  # The Depends borrowed from the native packages hold only if each ELF file
  # needs the same libraries (by soname) as its native twin.
  echo "== $arch against $host_arch: the shared libraries each program and library needs"
  cmp_dir="$build/cross-compare"
  rm -rf "$cmp_dir"
  for d in "${debs[@]}"; do
    pkg=$(dpkg-deb -f "$d" Package)
    twin=$(ls "$native"/packages/"${pkg}"_*.deb)
    [ "$(dpkg-deb -f "$d" Version)" = "$(dpkg-deb -f "$twin" Version)" ] ||
      { echo "package.sh: $pkg: version $(dpkg-deb -f "$d" Version) here, $(dpkg-deb -f "$twin" Version) natively" >&2; exit 1; }
    mkdir -p "$cmp_dir/$pkg/cross" "$cmp_dir/$pkg/native"
    dpkg-deb -x "$d" "$cmp_dir/$pkg/cross"
    dpkg-deb -x "$twin" "$cmp_dir/$pkg/native"
    elves=0
    while IFS= read -r -d '' f; do
      readelf -h "$f" > /dev/null 2>&1 || continue
      rel=${f#"$cmp_dir/$pkg/cross"}
      needed() { readelf -d "$1" 2>/dev/null | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p' | sort; }
      [ -f "$cmp_dir/$pkg/native$rel" ] || { echo "package.sh: $pkg: $rel has no native twin" >&2; exit 1; }
      if ! diff <(needed "$f") <(needed "$cmp_dir/$pkg/native$rel") > "$cmp_dir/diff.txt"; then
        echo "package.sh: $pkg: $rel needs other libraries than natively (< $arch, > $host_arch):" >&2
        cat "$cmp_dir/diff.txt" >&2
        exit 1
      fi
      elves=$((elves + 1))
    done < <(find "$cmp_dir/$pkg/cross" -type f -print0)
    echo "   $pkg: $elves ELF files, each needing the libraries its $host_arch twin needs"
  done
  rm -rf "$cmp_dir"
fi
[ $test = 1 ] || exit 0

# lintian: what it still says is known and explained (README, "Debian
# packages"); anything else fails the test.
bash tools/setup.sh lintian > /dev/null
echo "== lintian"
lintian --tag-display-limit 0 "${debs[@]}" 2>&1 | grep -v 'running with root privileges' > "$build/lintian.txt" || true
sed 's/^/   /' "$build/lintian.txt"
explained='^[EW]: r2d-[a-z]+: (bogus-mail-host|bogus-mail-host-in-debian-changelog|no-manual-page|pkg-config-unavailable-for-cross-compilation) '
if grep -E '^[EW]: ' "$build/lintian.txt" | grep -Ev "$explained"; then
  echo "package.sh: lintian says more than the README explains (above)" >&2
  exit 1
fi

chroot_dir="$build/deb-root"
mirror=${R2D_DEBIAN_MIRROR:-http://deb.debian.org/debian}
start=$(date +%s)
umount -R "$chroot_dir/proc" 2>/dev/null || true
rm -rf "$chroot_dir"
if [ "$arch" = "$host_arch" ]; then
  bash tools/setup.sh debootstrap
  echo "== a clean Debian bookworm root: debootstrap --variant=minbase into $chroot_dir"
  debootstrap --variant=minbase bookworm "$chroot_dir" "$mirror" > "$build/debootstrap.txt" 2>&1 ||
    { tail -20 "$build/debootstrap.txt"; exit 1; }
else
  [ "$arch" = arm64 ] || { echo "package.sh: cannot run $arch packages here" >&2; exit 1; }
  bash tools/setup.sh mmdebstrap arch-test qemu-user-static
  # binfmt_misc: aarch64 ELF files start through the static qemu, which the
  # kernel opens now (flag F), so that it need not be inside the root.
  source "$root/tools/cross/binfmt-aarch64.sh"
  [ -e $binfmt/register ] || mount -t binfmt_misc binfmt_misc $binfmt
  if [ -e $binfmt/qemu-aarch64 ] && ! grep -q '^flags: .*F' $binfmt/qemu-aarch64; then
    echo "package.sh: binfmt_misc's qemu-aarch64 is registered without the F flag (tools/cross-arm64.sh running?)" >&2
    exit 1
  fi
  binfmt_register_aarch64 /usr/bin/qemu-aarch64-static F
  trap binfmt_unregister_aarch64 EXIT
  echo "== a clean Debian bookworm $arch root: mmdebstrap --variant=minbase into $chroot_dir (under qemu)"
  mmdebstrap --quiet --arch="$arch" --variant=minbase --mode=root bookworm "$chroot_dir" "$mirror" \
    > "$build/debootstrap.txt" 2>&1 || { tail -20 "$build/debootstrap.txt"; exit 1; }
  in_arch=$(chroot "$chroot_dir" uname -m)
  echo "   uname -m in the root: $in_arch"
  [ "$in_arch" = aarch64 ]
fi
mount -t proc proc "$chroot_dir/proc"
trap 'umount "$chroot_dir/proc" 2>/dev/null || true; [ "$arch" = "$host_arch" ] || binfmt_unregister_aarch64' EXIT
mkdir -p "$chroot_dir/debs"
cp "${debs[@]}" "$chroot_dir/debs/"
cp "$root/tools/examples/planner_stub/CMakeLists.txt" "$root/tools/examples/planner_stub/planner_stub.cpp" \
  "$root/tools/examples/planner_stub/hazard_planner.hpp" \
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
# A replay from the installed paths, of a log made by the build's r2d-logtool
# (the native build's for a cross build: the log is the same on every
# architecture).
logtool="$build/tools/r2d-logtool"
[ $cross = 0 ] || logtool="$native/tools/r2d-logtool"
"$logtool" synth --config "$root/config/r2d-default.yaml" --out "$chroot_dir/tmp/synth.log" \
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
