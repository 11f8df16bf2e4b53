#!/usr/bin/env bash
# Installs every build and test dependency of r2d from Debian's packages,
# and any further packages named as arguments.
# Idempotent: packages already present are left alone, and apt-get update runs
# only when something is missing.
set -euo pipefail

pkgs=(
  build-essential cmake ninja-build pkg-config
  libglib2.0-dev liblcm-dev liblcm-bin liblcm-java libjchart2d-java default-jdk-headless
  libeigen3-dev
  libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev
  liboctomap-dev libnlopt-cxx-dev libassimp-dev libxgboost-dev
  zlib1g-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  clang-format python3 python3-venv strace util-linux
)

pkgs+=("$@")  # extra packages a caller needs (tools/fuzz.sh: clang and its runtimes)

missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#pkgs[@]} packages already installed"
  exit 0
fi

SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "setup: done"
