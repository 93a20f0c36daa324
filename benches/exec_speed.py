#!/usr/bin/env python3
"""Execution speed of two amrlab builds, timed in turn (A B A B ...) on the same machine.

Each build runs each experiment file of its own checkout (`amrlab run FILE --format json
--threads 1`), and the figure read from its results is `execution_time_per_wall_time`:
simulated seconds of execution over wall seconds of execution, summed over every run
(the executor's own clocks; planning is not in it). Beside it, the process's CPU seconds
(user + sys, from the kernel's accounting of the finished child) and its wall seconds.

Usage (from the repository's root; the old build in a worktree of its own):

    python3 benches/exec_speed.py --old /path/to/old/target/release/amrlab \
        --old-root /path/to/old/checkout --new target/release/amrlab --new-root . \
        -n 7 experiments/paper-static.toml experiments/paper-dynamic.toml

An experiment is named by its path relative to each root, so each build reads its own
copy (the file format may differ between the two). Prints one line per run on stderr and
a Markdown table on stdout: the medians of old and new, the ratio new / old of the
medians, and the median of the pair-by-pair ratios with its range. Needs only Python 3.
"""

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time


def run_once(binary, root, experiment, runs, threads):
    """One whole `amrlab run`: (sim s / wall s of execution, process wall s)."""
    cmd = [binary, "run", experiment, "--format", "json", "--threads", str(threads)]
    if runs is not None:
        cmd += ["--runs", str(runs)]
    start = time.monotonic()
    proc = subprocess.Popen(
        cmd, cwd=root, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    out, err = proc.communicate()
    wall = time.monotonic() - start
    if proc.returncode != 0:
        sys.exit(f"{' '.join(cmd)} (in {root}) exited {proc.returncode}:\n{err}")
    try:
        results = json.loads(out)
    except json.JSONDecodeError as e:
        sys.exit(f"{' '.join(cmd)} (in {root}) printed no JSON results: {e}")
    speed = results.get("execution_time_per_wall_time")
    if speed is None:
        sys.exit(f"{experiment}: no execution_time_per_wall_time in the results (no execution?)")
    return speed, wall


def child_cpu():
    """CPU seconds of the reaped children so far (the kernel's accounting)."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--old", required=True, help="the old build's amrlab binary")
    ap.add_argument("--old-root", required=True, help="the old checkout (its experiment files)")
    ap.add_argument("--new", required=True, help="the new build's amrlab binary")
    ap.add_argument("--new-root", default=".", help="the new checkout (default: .)")
    ap.add_argument("-n", type=int, default=7, help="pairs per experiment (default 7)")
    ap.add_argument("--runs", type=int, help="runs per planner (default: the file's)")
    ap.add_argument("--threads", type=int, default=1, help="worker threads (default 1)")
    ap.add_argument("--warmup", type=int, default=1, help="uncounted pairs first (default 1)")
    ap.add_argument("experiments", nargs="+", help="experiment files, relative to each root")
    a = ap.parse_args()
    if a.n < 1:
        sys.exit("-n must be at least 1")
    builds = [
        ("old", os.path.abspath(a.old), os.path.abspath(a.old_root)),
        ("new", os.path.abspath(a.new), os.path.abspath(a.new_root)),
    ]
    rows = []
    for exp in a.experiments:
        samples = {"old": [], "new": []}
        for i in range(a.warmup + a.n):
            for name, binary, root in builds:
                cpu0 = child_cpu()
                speed, wall = run_once(binary, root, exp, a.runs, a.threads)
                cpu = child_cpu() - cpu0
                counted = i >= a.warmup
                if counted:
                    samples[name].append((speed, cpu, wall))
                tag = f"pair {i - a.warmup + 1}" if counted else "warm-up"
                print(
                    f"{exp} {tag} {name}: {speed:.0f} sim s / wall s, "
                    f"cpu {cpu:.3f} s, wall {wall:.3f} s",
                    file=sys.stderr,
                )
        rows.append((exp, samples))
    load = os.getloadavg()
    print(f"{a.n} pairs an experiment (old, new in turn), --threads {a.threads}; "
          f"load average at the end {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}\n")
    print("| experiment | figure | old, median | new, median | new / old (medians) "
          "| new / old pair by pair, median (min - max) |")
    print("|---|---|---|---|---|---|")
    figures = [("sim s / wall s of execution", 0, "{:.0f}"),
               ("process CPU s", 1, "{:.3f}"),
               ("process wall s", 2, "{:.3f}")]
    for exp, s in rows:
        for label, k, fmt in figures:
            old = [x[k] for x in s["old"]]
            new = [x[k] for x in s["new"]]
            pairs = [n / o for o, n in zip(old, new) if o > 0]
            mo, mn = statistics.median(old), statistics.median(new)
            ratio = mn / mo if mo > 0 else float("nan")
            print(f"| {os.path.basename(exp)} | {label} | {fmt.format(mo)} | {fmt.format(mn)} "
                  f"| {ratio:.2f} | {statistics.median(pairs):.2f} "
                  f"({min(pairs):.2f} - {max(pairs):.2f}) |")


if __name__ == "__main__":
    main()
