#!/usr/bin/env python3
"""Fault injection on every r2d writer, with the real programs.

For each writer (replay output, synthetic and simulator logs, kernel file,
model directory, report directory, PNG / mesh / OctoMap / colour PNG exports):
  kill    SIGKILL injected by strace at the k-th write() for several k and at
          the first rename: afterwards the output a reader would open is the
          previous one, whole, and nothing but TARGET.partial.PID is left;
          the next run removes those and writes a whole output.
  full    the output directory is a tmpfs too small for the new file: a
          non-zero exit, an error naming the output and "No space left on
          device", the previous output intact, no temporary left.
  ro      the output directory is mounted read-only: the same, with
          "Read-only file system".
The filesystem cases need a private mount namespace (root, or unshare -rm);
without one they are reported as skipped and the script exits 77 after the
kill cases, so ctest shows SKIPPED rather than a pass.

  fault_injection.py --build BUILD_DIR --tiny TINY.LOG [--only NAME] [--quick]
(--quick: the kill at the first rename only, for the sanitized build.)
Prints a table of every fault and its outcome; exits 1 on any wrong outcome.
"""
import argparse
import hashlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

SKIP = 77


def sh(cmd, timeout=600, **kw):
    return subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          errors="replace", timeout=timeout, **kw)


def traced(cmd, timeout=600):
    """cmd under strace; LeakSanitizer cannot run under ptrace, so a
    sanitized build's leak check is off there (the other runs keep it)."""
    env = dict(os.environ)
    env["ASAN_OPTIONS"] = (env.get("ASAN_OPTIONS", "") + ":detect_leaks=0").lstrip(":")
    return sh(["strace", "-f", "-qq"] + cmd, timeout=timeout, env=env)


def digest(path):
    """Hash of a file, or of a directory's file names and contents."""
    h = hashlib.sha256()
    if os.path.isdir(path):
        for name in sorted(os.listdir(path)):
            h.update(name.encode())
            h.update(digest(os.path.join(path, name)).encode())
    else:
        with open(path, "rb") as f:
            h.update(f.read())
    return h.hexdigest()


def partials(target):
    d, base = os.path.split(target)
    return sorted(n for n in os.listdir(d or ".") if n.startswith(base + ".partial."))


def leftovers(target, expected):
    """Entries beside target other than target, its expected companions and
    their partial temporaries: what a reader globbing the directory could take."""
    d, base = os.path.split(target)
    allowed = {base} | set(expected)
    return sorted(n for n in os.listdir(d) if n not in allowed and
                  not any(n.startswith(a + ".partial.") for a in allowed))


class Writer:
    def __init__(self, name, make_cmd, companions=(), deterministic=True, validate=None):
        self.name = name
        self.make_cmd = make_cmd          # out path -> argv (always with --force)
        self.companions = companions      # suffixes of files written beside the output
        self.deterministic = deterministic
        self.validate = validate          # out path -> None or a problem


def writers(b, tiny, synth, model, work):
    tcfg = tiny + ".config.yaml"
    onboard, train = f"{b}/onboard/r2d-onboard", f"{b}/trainer/r2d-train"
    logtool, sim = f"{b}/tools/r2d-logtool", f"{b}/tools/r2d-sim"
    short = os.path.join(work, "short.scenario.yaml")
    fit_small = ["--inducing", "12", "--opt-points", "100", "--restarts", "1", "--max-evals", "10",
                 "--threads", "1", "--quiet"]

    def loads_model(out):
        r = sh([train, "eval", "--model", out, "--log", tiny, "--config", tcfg])
        return None if r.returncode == 0 else "eval refused it: " + r.stdout[-300:]

    def loads_kernel(out):
        r = sh([train, "rigid-eval", "--kernel", out, "--log", tiny, "--config", tcfg, "--quiet"])
        return None if r.returncode == 0 else "rigid-eval refused it: " + r.stdout[-300:]

    def whole_report(out):
        names = sorted(os.listdir(out))
        return None if "report.md" in names and len(names) >= 3 else "report holds " + ", ".join(names)

    def complete_log(out):
        r = sh([logtool, "summary", "--config", tcfg, out])
        return None if r.returncode == 0 else "summary: " + r.stdout[-300:]

    return [
        Writer("replay output", lambda o: [onboard, "--config", tcfg, "--replay", synth, "--out", o,
                                           "--force", "--quiet"]),
        Writer("synthetic log", lambda o: [logtool, "synth", "--config", tcfg, "--out", o,
                                           "--duration", "6", "--png", "--force"]),
        Writer("simulator log", lambda o: [sim, "--scenario", short, "--config", tcfg, "--out", o,
                                           "--threads", "1", "--quiet", "--force"],
               companions=(".before.r2dterrain", ".after.r2dterrain", ".scenario.yaml",
                           ".config.yaml")),
        Writer("kernel file", lambda o: [train, "kernel", "--log", tiny, "--config", tcfg, "--out", o,
                                         "--force", "--quiet"], deterministic=False,
               validate=loads_kernel),
        Writer("model directory", lambda o: [train, "fit", "--log", tiny, "--config", tcfg, "--out", o,
                                             "--force"] + fit_small,
               deterministic=False, validate=loads_model),
        Writer("report directory", lambda o: [train, "report", "--model", model, "--log", tiny,
                                              "--config", tcfg, "--out", o, "--force", "--quiet"],
               deterministic=False, validate=whole_report),
        Writer("PNG export", lambda o: [logtool, "export", "--config", tcfg, synth, "--png", o,
                                        "--force"]),
        Writer("mesh export", lambda o: [logtool, "export", "--config", tcfg, synth, "--mesh", o,
                                         "--force"]),
        Writer("OctoMap export", lambda o: [logtool, "export", "--config", tcfg, synth, "--octomap",
                                            o, "--force"]),
        Writer("colour PNG export", lambda o: [logtool, "export", "--config", tcfg,
                                               synth + ".color", "--color-png", o, "--force"]),
    ], short, complete_log


EXT = {"replay output": ".log", "synthetic log": ".log", "simulator log": ".log",
       "kernel file": ".yaml", "model directory": "", "report directory": "", "PNG export": ".png",
       "mesh export": ".ply", "OctoMap export": ".bt", "colour PNG export": ".png"}


def write_writes_count(cmd, work):
    out = os.path.join(work, "count.txt")
    r = traced(["-c", "-U", "calls,name", "-e", "trace=write,pwrite64,writev", "-o", out] + cmd)
    if r.returncode != 0:
        raise RuntimeError("counting run failed: " + r.stdout[-500:])
    n = 0
    for line in open(out):
        m = re.match(r"\s*(\d+)\s+(write|pwrite64|writev)\s*$", line)
        if m:
            n += int(m.group(1))
    return n


class Table:
    def __init__(self):
        self.rows, self.bad = [], 0

    def add(self, writer, fault, outcome, ok):
        self.rows.append((writer, fault, outcome, "ok" if ok else "WRONG"))
        self.bad += 0 if ok else 1
        print(f"  {writer:<17} {fault:<34} {'ok   ' if ok else 'WRONG'} {outcome}", flush=True)


def kill_cases(w, work, table, quick):
    d = os.path.join(work, "kill-" + w.name.replace(" ", "-"))
    os.makedirs(d)
    out = os.path.join(d, "out" + EXT[w.name])
    r = sh(w.make_cmd(out))
    if r.returncode != 0:
        table.add(w.name, "clean run", "failed: " + r.stdout[-300:], False)
        return
    before = current = digest(out)
    # Quick (the sanitized build): the kill at the first rename only. A
    # killed process runs nothing after the kill for a sanitizer to check;
    # what does run (the clean run, the next run's clean-up of a temporary,
    # the full and read-only cases) still runs sanitized.
    faults = []
    if not quick:
        writes = write_writes_count(w.make_cmd(os.path.join(d, "count" + EXT[w.name])), work)
        for extra in os.listdir(d):
            if extra.startswith("count"):
                p = os.path.join(d, extra)
                shutil.rmtree(p) if os.path.isdir(p) else os.remove(p)
        points = sorted({1, max(1, writes // 4), max(1, writes // 2), max(1, writes - 2), writes})
        faults = [(f"SIGKILL at write {k} of {writes}", ["-e", f"inject=write:signal=KILL:when={k}"])
                  for k in points]
    faults.append(("SIGKILL at the first rename", ["-e", "inject=rename,renameat2:signal=KILL:when=1"]))
    companions = [os.path.basename(out) + c for c in w.companions]
    for label, inject in faults:
        r = traced(["-o", "/dev/null"] + inject + w.make_cmd(out))
        killed = r.returncode in (-9, 137)
        now = digest(out) if os.path.exists(out) else None
        problems = []
        state = "previous output intact"
        if not killed:
            problems.append("strace did not kill it")
        if now is None:
            problems.append("the output is gone")
        elif w.deterministic and now != before:
            problems.append("the output differs from the previous one")
        elif now != current:
            # A writer whose output differs run to run (timings in it) may
            # have been killed after its commit: then the new one is whole.
            state = "new output whole (killed after its commit)"
            current = now
        if w.validate and now is not None:
            v = w.validate(out)
            if v:
                problems.append(v)
        stray = leftovers(out, companions)
        if stray:
            problems.append("left " + ", ".join(stray))
        left = partials(out)
        outcome = ("killed" if killed else f"not killed (exit {r.returncode})") + \
            (f"; {state}; {len(left)} temporary left" if not problems else "; " + "; ".join(problems))
        table.add(w.name, label, outcome, not problems)
    # The next run cleans up after the killed ones.
    r = sh(w.make_cmd(out))
    left = partials(out)
    ok = r.returncode == 0 and not left and (not w.deterministic or digest(out) == before)
    table.add(w.name, "next run after the kills", "exit %d, %d temporaries left" % (r.returncode, len(left)), ok)


def mount_tmpfs(path, size_kb, ro=False):
    os.makedirs(path, exist_ok=True)
    r = sh(["mount", "-t", "tmpfs", "-o", f"size={size_kb}k" + (",ro" if ro else ""), "tmpfs", path])
    return r.returncode == 0


def fs_cases(w, work, table):
    base = os.path.join(work, "fs-" + w.name.replace(" ", "-"))
    os.makedirs(base)
    ref = os.path.join(base, "ref" + EXT[w.name])
    r = sh(w.make_cmd(ref))
    if r.returncode != 0:
        table.add(w.name, "reference run", "failed: " + r.stdout[-300:], False)
        return
    for fault in ("full", "ro"):
        mnt = os.path.join(base, fault)
        # Room for the previous output and half of its largest file (tmpfs
        # counts whole pages): the new output runs out of space part way.
        files = [os.path.join(dp, f) for dp, _, fs in os.walk(ref) for f in fs] \
            if os.path.isdir(ref) else [ref]
        files += [ref + c for c in w.companions]
        pages = [(os.path.getsize(f) + 4095) // 4096 for f in files]
        kb = 4 * (sum(pages) + max(pages) // 2)
        if not mount_tmpfs(mnt, kb):
            table.add(w.name, "disk full" if fault == "full" else "read-only directory",
                      "skipped: cannot mount a tmpfs here", True)
            return SKIP
        out = os.path.join(mnt, "out" + EXT[w.name])
        if os.path.isdir(ref):
            shutil.copytree(ref, out)
        else:
            shutil.copy(ref, out)
        for c in w.companions:
            if os.path.exists(ref + c):
                shutil.copy(ref + c, out + c)
        before = digest(out)
        if fault == "ro":
            sh(["mount", "-o", "remount,ro", mnt])
        r = sh(w.make_cmd(out))
        want = "No space left on device" if fault == "full" else "Read-only file system"
        problems = []
        if r.returncode == 0:
            problems.append("exit 0")
        if want not in r.stdout:
            problems.append(f"no '{want}' in: " + r.stdout.strip()[-200:])
        elif mnt not in r.stdout:
            problems.append("the error does not name the output: " + r.stdout.strip()[-200:])
        if not os.path.exists(out) or digest(out) != before:
            problems.append("the previous output was changed")
        if partials(out):
            problems.append("left " + ", ".join(partials(out)))
        msg = next((l for l in r.stdout.splitlines() if want in l), r.stdout.strip()[-120:])
        table.add(w.name, "disk full" if fault == "full" else "read-only directory",
                  f"exit {r.returncode}: {msg.strip()[:150]}" if not problems else "; ".join(problems),
                  not problems)
        sh(["umount", mnt])
    return 0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", required=True)
    ap.add_argument("--tiny", required=True)
    ap.add_argument("--only", default="")
    ap.add_argument("--quick", action="store_true", help="the kill at the first rename only")
    ap.add_argument("--in-namespace", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if shutil.which("strace") is None:
        print("fault_injection: strace is needed (tools/setup.sh installs it)")
        return 1
    if not a.in_namespace:
        # A private mount namespace for the tmpfs cases; our own mounts vanish with it.
        for pre in (["unshare", "-m", "--propagation", "private"], ["unshare", "-rm"]):
            probe = sh(pre + ["true"])
            if probe.returncode == 0:
                return subprocess.call(pre + [sys.executable] + sys.argv + ["--in-namespace"])
    work = tempfile.mkdtemp(prefix="r2d-faults-")
    try:
        b, tiny = os.path.abspath(a.build), os.path.abspath(a.tiny)
        synth = os.path.join(work, "synth.log")
        model = os.path.join(work, "model")
        ws, short, _ = writers(b, tiny, synth, model, work)
        r = sh([f"{b}/tools/r2d-logtool", "synth", "--config", tiny + ".config.yaml", "--out", synth,
                "--duration", "6", "--png"])
        assert r.returncode == 0, r.stdout
        # Colour's own, short: a colour frame is 1.5 depth frames of bytes.
        r = sh([f"{b}/tools/r2d-logtool", "synth", "--config", tiny + ".config.yaml", "--out",
                synth + ".color", "--duration", "1", "--png", "--color"])
        assert r.returncode == 0, r.stdout
        r = sh([f"{b}/trainer/r2d-train", "fit", "--log", tiny, "--config", tiny + ".config.yaml",
                "--out", model, "--inducing", "12", "--opt-points", "100", "--restarts", "1",
                "--max-evals", "10", "--threads", "1", "--quiet"])
        assert r.returncode == 0, r.stdout
        # A short drive for the simulator: its tiny preset, 0.3 m straight
        # ahead of the start (the route is most of the simulator's time).
        spec = os.path.join(work, "tiny.scenario.yaml")
        r = sh([f"{b}/tools/r2d-sim", "--scenario", "tiny", "--dump-scenario", spec])
        assert r.returncode == 0, r.stdout
        text = open(spec).read()
        x0 = float(re.search(r"^start_x: (\S+)", text, re.M).group(1))
        y0 = float(re.search(r"^start_y: (\S+)", text, re.M).group(1))
        assert re.search(r"^start_heading: 0\.?$", text, re.M), "tiny no longer starts facing +x"
        text = re.sub(r"route:.*", f"route:\n   -\n      goto: [ {x0 + 0.3}, {y0} ]\n", text,
                      flags=re.S)
        open(short, "w").write(text)
        table = Table()
        skipped = False
        print(f"  {'writer':<17} {'fault':<34} verdict outcome")
        for w in ws:
            if a.only and a.only != w.name:
                continue
            t0 = time.monotonic()
            kill_cases(w, work, table, a.quick)
            if fs_cases(w, work, table) == SKIP:
                skipped = True
            print(f"  {w.name}: {time.monotonic() - t0:.1f} s", flush=True)
        print(f"fault_injection: {len(table.rows)} cases, {table.bad} wrong")
        if table.bad:
            return 1
        return SKIP if skipped else 0
    finally:
        for dp in sorted({os.path.join(work, d) for d in os.listdir(work)}):
            for fault in ("full", "ro"):
                sh(["umount", os.path.join(dp, fault)])
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
