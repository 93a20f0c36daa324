#!/usr/bin/env python3
"""Whether two amrlab builds give the same results: the check that a speed change is one.

Each build runs each experiment with each seed (`amrlab run FILE --out DIR --seed S
--trace DIR/trace.csv`), and the files are compared: curves.csv, paths.csv and the trace
byte for byte; results.csv and results.json with the measured times taken out (CPU and
wall seconds, and what is computed from them: they differ between two runs of one build)
and the provenance's commit and command line. Prints one line per experiment and seed and
exits 1 when anything differs.

Usage (from the repository's root; both builds read the same experiment files):

    python3 benches/exec_identical.py --old /tmp/amrlab-before --new target/release/amrlab \
        --seeds 1 2 -- experiments/paper-static.toml experiments/paper-dynamic.toml \
        experiments/generalisation/dyn-*.toml

Needs only Python 3.
"""

import argparse
import csv
import io
import json
import os
import subprocess
import sys
import tempfile

EXACT = ["curves.csv", "paths.csv", "trace.csv"]
# Keys (JSON) and columns (CSV) holding measured times, or statistics of them.
TIMED = ("planning_time_s", "decision_time_s", "wall_time", "command_line", "source_commit")


def timed(key):
    return any(t in key for t in TIMED)


def untimed_json(x, path=""):
    """`x` without the measured times (a key whose path names one is dropped)."""
    if isinstance(x, dict):
        return {
            k: untimed_json(v, f"{path}.{k}")
            for k, v in x.items()
            if not timed(f"{path}.{k}")
        }
    if isinstance(x, list):
        return [untimed_json(v, path) for v in x]
    return x


def untimed_csv(text):
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        return rows
    keep = [i for i, name in enumerate(rows[0]) if not timed(name)]
    return [[r[i] for i in keep if i < len(r)] for r in rows]


def run(binary, experiment, seed, out):
    cmd = [binary, "run", experiment, "--out", out, "--seed", str(seed)]
    cmd += ["--trace", os.path.join(out, "trace.csv"), "--format", "json"]
    proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if proc.returncode not in (0, 1):
        sys.exit(f"{' '.join(cmd)} exited {proc.returncode}:\n{proc.stderr}")


def read(path):
    with open(path, encoding="utf-8") as f:
        return f.read()


def differences(a, b):
    """The files of run folders `a` and `b` that differ."""
    found = []
    for name in EXACT:
        if read(os.path.join(a, name)) != read(os.path.join(b, name)):
            found.append(name)
    ja = json.loads(read(os.path.join(a, "results.json")))
    jb = json.loads(read(os.path.join(b, "results.json")))
    if untimed_json(ja) != untimed_json(jb):
        found.append("results.json")
    ca = untimed_csv(read(os.path.join(a, "results.csv")))
    cb = untimed_csv(read(os.path.join(b, "results.csv")))
    if ca != cb:
        found.append("results.csv")
    return found


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--old", required=True, help="the build before the change")
    ap.add_argument("--new", required=True, help="the build after it")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("experiments", nargs="+")
    args = ap.parse_args()
    differ = 0
    with tempfile.TemporaryDirectory(prefix="amrlab-identical-") as tmp:
        for exp in args.experiments:
            for seed in args.seeds:
                dirs = []
                for tag, binary in (("old", args.old), ("new", args.new)):
                    d = os.path.join(tmp, f"{tag}-{os.path.basename(exp)}-{seed}")
                    run(binary, exp, seed, d)
                    dirs.append(d)
                found = differences(*dirs)
                differ += bool(found)
                verdict = "DIFFER: " + ", ".join(found) if found else "identical"
                print(f"{exp} seed {seed}: {verdict}", flush=True)
    print(f"{differ} of {len(args.experiments) * len(args.seeds)} differ")
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
