#!/usr/bin/env bash
# r2d-onboard's systemd unit under a live systemd: the r2d-onboard package
# installed with apt into a clean Debian bookworm root (debootstrap, minbase
# plus systemd), the root booted with systemd-nspawn, and the unit driven
# from outside with systemctl through nsenter (this host need not run
# systemd itself: --register=no). Checks, each printed as a table row:
# start, Restart=on-failure after a SIGKILL, no restart after a configuration
# error (RestartPreventExitStatus), the CPU quota the unit is given and
# whether the kernel enforces it in the container, the state directory kept
# across restarts, and a clean stop. A check this machine cannot make (the
# quota's enforcement, on a cgroup v1 host that does not delegate the cpu
# controller) is said in its row and does not fail the run.
#
#   bash tools/systemd-check.sh          from the build in ${BUILD_DIR:-build}
#
# Needs root, Debian's package mirror and systemd-container (installed if
# missing). Takes 3-6 minutes, most of it debootstrap.
set -euo pipefail
cd "$(dirname "$0")/.."
build=$(realpath "${BUILD_DIR:-build}")
mirror=${R2D_DEBIAN_MIRROR:-http://deb.debian.org/debian}
ct="$build/nspawn-root"
command -v systemd-nspawn > /dev/null || {
  apt-get update -qq && apt-get install -y -qq systemd-container > /dev/null
}
command -v debootstrap > /dev/null || bash tools/setup.sh debootstrap

bash tools/package.sh > "$build/systemd-packages.txt"
echo "== a clean Debian bookworm root with systemd: $ct"
rm -rf "$ct"
debootstrap --variant=minbase --include=systemd,systemd-sysv,dbus bookworm "$ct" "$mirror" \
  > "$build/systemd-debootstrap.txt" 2>&1 || { tail -20 "$build/systemd-debootstrap.txt"; exit 1; }
mkdir -p "$ct/debs"
cp "$build"/packages/r2d-onboard_*.deb "$ct/debs/"
mount -t proc proc "$ct/proc"
chroot "$ct" /usr/bin/env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin HOME=/root DEBIAN_FRONTEND=noninteractive \
  sh -c 'apt-get -o Dpkg::Use-Pty=0 update -qq &&
         cd /debs && apt-get -o Dpkg::Use-Pty=0 install -y -qq ./r2d-onboard_*.deb' \
  > "$build/systemd-apt.txt" 2>&1 || { umount "$ct/proc"; tail -20 "$build/systemd-apt.txt"; exit 1; }
umount "$ct/proc"

echo "== boot it: systemd-nspawn --register=no --keep-unit -b"
systemd-nspawn --register=no --keep-unit -D "$ct" -b --console=pipe > "$build/systemd-boot.txt" 2>&1 &
nspawn=$!
leader=""
cleanup() {
  [ -n "$leader" ] && nsenter -t "$leader" -a systemctl poweroff > /dev/null 2>&1 || true
  for _ in $(seq 50); do kill -0 "$nspawn" 2> /dev/null || break; sleep 0.2; done
  kill "$nspawn" 2> /dev/null || true
}
trap cleanup EXIT
for _ in $(seq 100); do
  leader=$(pgrep -P "$nspawn" -x systemd || true)
  [ -n "$leader" ] && break
  sleep 0.1
done
[ -n "$leader" ] || { cat "$build/systemd-boot.txt"; echo "systemd-check: the container did not boot" >&2; exit 1; }
in_ct() { nsenter -t "$leader" -a "$@"; }
state=""
for _ in $(seq 100); do
  state=$(in_ct systemctl is-system-running 2> /dev/null || true)
  case "$state" in running | degraded) break ;; esac
  sleep 0.2
done
echo "   systemd $(in_ct systemctl --version | head -1 | cut -d' ' -f2) in the container: $state"
show() { in_ct systemctl show r2d-onboard -p "$1" --value; }
wait_for() {  # PROPERTY VALUE: up to 10 s
  for _ in $(seq 50); do [ "$(show "$1")" = "$2" ] && return 0; sleep 0.2; done
  return 1
}
fails=0
row() {  # check, what was seen, pass/FAIL
  printf '| %s | %s | %s |\n' "$1" "$2" "$3"
  case "$3" in pass | "not here"*) ;; *) fails=$((fails + 1)) ;; esac
}
verdict() { if "$@"; then echo pass; else echo FAIL; fi; }
echo
echo "| check | seen | |"
echo "|---|---|---|"

in_ct systemctl start r2d-onboard
wait_for SubState running || true
pid0=$(show MainPID)
row "start" "$(show ActiveState)/$(show SubState), MainPID $pid0, uid $(in_ct stat -c %u "/proc/$pid0") (DynamicUser)" \
  "$(verdict test "$(show SubState)" = running -a "$(in_ct stat -c %u "/proc/$pid0")" != 0)"

in_ct sh -c 'date +%s > /var/lib/r2d/kept-by-systemd-check'
in_ct sh -c "kill -9 $pid0"
seen_restart=""
for _ in $(seq 50); do
  s=$(show SubState)
  case "$s" in auto-restart) seen_restart=yes ;; esac
  [ "$s" = running ] && [ "$(show MainPID)" != "$pid0" ] && break
  sleep 0.1
done
pid1=$(show MainPID)
row "SIGKILL, Restart=on-failure" "auto-restart${seen_restart:+ seen}, MainPID $pid0 -> $pid1, NRestarts $(show NRestarts), $(show SubState)" \
  "$(verdict test "$pid1" != "$pid0" -a "$(show NRestarts)" = 1 -a "$(show SubState)" = running)"

kept=$(in_ct sh -c 'test -f /var/lib/r2d/kept-by-systemd-check && echo kept || echo lost')
row "StateDirectory across the restart" "/var/lib/r2d -> $(in_ct readlink /var/lib/r2d), owned by uid $(in_ct stat -c %u /var/lib/private/r2d), a file written before the kill: $kept" \
  "$(verdict test "$kept" = kept)"

quota=$(show CPUQuotaPerSecUSec)
cpu_cg=$(in_ct sh -c "grep -E '^[0-9]+:cpu[,:]' /proc/$pid1/cgroup | head -1 | cut -d: -f3")
# Whether the kernel enforces a quota here: a spinning transient unit of 20 %.
in_ct systemd-run --quiet --unit=r2d-quota-probe -p CPUQuota=20% /bin/sh -c 'while :; do :; done'
sleep 0.5
probe=$(pgrep -f 'while :; do :; done' | head -1)
t0=$(awk '{print $14 + $15}' "/proc/$probe/stat")
sleep 4
t1=$(awk '{print $14 + $15}' "/proc/$probe/stat")
in_ct systemctl stop r2d-quota-probe
share=$(( (t1 - t0) * 100 / (4 * $(getconf CLK_TCK)) ))
# Enforced only where the container's systemd holds the cpu controller (a
# cgroup v2 host, or v1 with it delegated); otherwise said, not failed.
if [ "$quota" != 800ms ]; then
  quota_verdict=FAIL
elif [ "$share" -le 30 ]; then
  quota_verdict=pass
else
  quota_verdict="not here: the kernel does not enforce it in this container"
fi
row "CPUQuota=80%" "unit: CPUQuotaPerSecUSec=$quota; its cpu cgroup: ${cpu_cg:-none}; a CPUQuota=20% spinner used ${share}% of a core" \
  "$quota_verdict"

in_ct mkdir -p /etc/systemd/system/r2d-onboard.service.d
in_ct sh -c 'printf "[Service]\nExecStart=\nExecStart=/usr/bin/r2d-onboard --config /etc/r2d/missing.yaml --quiet\n" \
  > /etc/systemd/system/r2d-onboard.service.d/broken.conf'
in_ct systemctl daemon-reload
in_ct systemctl restart r2d-onboard || true
wait_for ActiveState failed || true
row "configuration error (exit 2): RestartPreventExitStatus" "$(show ActiveState), exit status $(show ExecMainStatus), NRestarts $(show NRestarts)" \
  "$(verdict test "$(show ActiveState)" = failed -a "$(show ExecMainStatus)" = 2)"
in_ct rm /etc/systemd/system/r2d-onboard.service.d/broken.conf
in_ct systemctl daemon-reload
in_ct systemctl reset-failed r2d-onboard
in_ct systemctl start r2d-onboard
wait_for SubState running || true

t0=$(date +%s%N)
in_ct systemctl stop r2d-onboard
ms=$(( ($(date +%s%N) - t0) / 1000000 ))
kept=$(in_ct sh -c 'test -f /var/lib/r2d/kept-by-systemd-check && echo kept || echo lost')
row "systemctl stop (SIGTERM)" "$(show ActiveState) in $ms ms (TimeoutStopSec 5 s), exit status $(show ExecMainStatus); state directory $kept" \
  "$(verdict test "$(show ActiveState)" = inactive -a "$(show ExecMainStatus)" = 0 -a "$kept" = kept -a "$ms" -lt 5000)"

echo
if [ "$fails" -gt 0 ]; then
  echo "systemd-check: $fails check(s) failed" >&2
  exit 1
fi
echo "== systemd check passed"
