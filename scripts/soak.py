#!/usr/bin/env python3
"""Soak: one long `tpsc run`, sampled while it runs (docs/reliability.md, "Soak").

  scripts/soak.py --tpsc build/apps/tpsc/tpsc --frames 10000 --out DIR PIPELINE [--set k=v]...

Every --every seconds: the frames done (the rows of <out>/<eval>/errors.csv, which the
evaluation sink flushes every frame) and the process' resident memory (VmRSS, /proc). At the
end: least-squares slopes of RSS against frames (bytes per frame) and of the per-interval
ms/frame against frames (drift: the slope times the frames run, in % of the mean), the first
and last 10 % of the run apart, written to <out>/soak.json and printed. Exit 1 when the run
failed or a goal was missed (RSS slope >= 1 kB/frame, |ms/frame drift| >= 1 %), unless
--no-goals. The first --warmup frames (default 500) are left out of the fits: allocator pools
and caches fill there.
"""
import argparse
import json
import os
import subprocess
import sys
import time


def rss_kb(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return None


def frames_done(csv):
    try:
        with open(csv, "rb") as f:
            return max(0, f.read().count(b"\n") - 1)
    except OSError:
        return 0


def fit(xs, ys):
    n = len(xs)
    if n < 2:
        return 0.0, ys[0] if ys else 0.0
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    sxy = sum((x - mx) * (y - my) for x, y in zip(xs, ys))
    b = sxy / sxx if sxx else 0.0
    return b, my - b * mx


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("pipeline")
    ap.add_argument("--tpsc", default="build/apps/tpsc/tpsc")
    ap.add_argument("--frames", type=int, default=10000)
    ap.add_argument("--out", required=True)
    ap.add_argument("--eval-node", default="evaluation")
    ap.add_argument("--every", type=float, default=2.0, help="seconds between samples")
    ap.add_argument("--warmup", type=int, default=500)
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--plugin-path", action="append", default=[])
    ap.add_argument("--no-goals", action="store_true")
    a = ap.parse_args()

    os.makedirs(a.out, exist_ok=True)
    cmd = [a.tpsc]
    for p in a.plugin_path:
        cmd += ["--plugin-path", p]
    cmd += ["run", a.pipeline, "--frames", str(a.frames), "--out", a.out, "-q",
            "--set", f"{a.eval_node}.plots=false"]
    for s in a.set:
        cmd += ["--set", s]
    csv = os.path.join(a.out, a.eval_node, "errors.csv")
    log = open(os.path.join(a.out, "soak.log"), "w")
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
    samples = []  # (seconds, frames, rss kB)
    while proc.poll() is None:
        time.sleep(a.every)
        r = rss_kb(proc.pid)
        if r is not None:
            samples.append((time.monotonic() - t0, frames_done(csv), r))
    rc = proc.returncode
    wall = time.monotonic() - t0

    used = [s for s in samples if s[1] >= a.warmup]
    frames = [s[1] for s in used]
    rss_slope_b = fit(frames, [s[2] * 1024.0 for s in used])[0] if used else 0.0
    # ms/frame per interval between samples (intervals with at least one frame).
    mid, msf = [], []
    for p, q in zip(used, used[1:]):
        if q[1] > p[1]:
            mid.append(0.5 * (p[1] + q[1]))
            msf.append(1e3 * (q[0] - p[0]) / (q[1] - p[1]))
    ms_slope, _ = fit(mid, msf) if msf else (0.0, 0.0)
    ms_mean = sum(msf) / len(msf) if msf else 0.0
    span = (frames[-1] - frames[0]) if frames else 0
    drift_pct = 100.0 * ms_slope * span / ms_mean if ms_mean else 0.0
    k = max(1, len(msf) // 10)
    report = {
        "pipeline": a.pipeline, "sets": a.set, "frames_requested": a.frames,
        "frames_done": samples[-1][1] if samples else 0, "exit_code": rc, "wall_s": wall,
        "samples": len(samples), "warmup_frames": a.warmup,
        "rss_mb": {"first": used[0][2] / 1024 if used else None,
                   "last": used[-1][2] / 1024 if used else None,
                   "max": max(s[2] for s in samples) / 1024 if samples else None},
        "rss_slope_bytes_per_frame": rss_slope_b,
        "ms_per_frame": {"mean": ms_mean,
                         "first_10pct": sum(msf[:k]) / k if msf else None,
                         "last_10pct": sum(msf[-k:]) / k if msf else None,
                         "slope_ms_per_1000_frames": 1000 * ms_slope},
        "ms_drift_pct_over_run": drift_pct,
        "goals": {"rss_slope_lt_1kB_per_frame": rss_slope_b < 1024,
                  "drift_lt_1pct": abs(drift_pct) < 1.0},
        "trace": [{"s": round(s[0], 2), "frames": s[1], "rss_kb": s[2]} for s in samples],
    }
    with open(os.path.join(a.out, "soak.json"), "w") as f:
        json.dump(report, f, indent=1)
    short = {k2: v for k2, v in report.items() if k2 != "trace"}
    print(json.dumps(short, indent=1))
    if rc != 0:
        print(f"soak: tpsc exited {rc}; see {a.out}/soak.log", file=sys.stderr)
        return 1
    if not a.no_goals and not all(report["goals"].values()):
        print("soak: a goal was missed", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
