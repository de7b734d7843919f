#!/usr/bin/env python3
"""Wall times of the commands whose speed the issues track, medians of repeated runs.

    scripts/timings.py [--bin BIN ...] [--runs N] [--solve-runs M]
    scripts/timings.py --optimal-random 0.5=100 0.2=50 [--seed 1] [--bin BIN ...]

With several `--bin`, runs are interleaved (A, B, A, B, …) so that both binaries see the
same machine load. Defaults: target/release/regionmap, 5 runs of each map, 40 of `solve`.
Prints one line per command and binary: median, min and max in seconds. With
`--optimal-random`, instead times `solve --optimal` once at each random target of
scripts/compare/direct_transcription.py (same generator and seed) and prints the median;
with several `--bin`, target by target in turn, and the paired median difference.
Standard library only.
"""

import argparse
import math
import os
import random
import statistics
import subprocess
import tempfile
import time

COMMANDS = [
    ("sweep 31x31, l = 0.5", ["sweep", "--l", "0.5", "--grid", "31", "--csv", "{d}/s.csv", "--no-progress"]),
    ("sweep --optimal 31x31", ["sweep", "--optimal", "--l", "0.5", "--grid", "31", "--csv", "{d}/o.csv",
                               "--no-progress"]),
    ("default map, l = 0.2", ["--l", "0.2", "--out", "{d}/fig2.svg", "--no-progress"]),
    ("default map, l = 0.5", ["--l", "0.5", "--out", "{d}/fig2.svg", "--no-progress"]),
    ("solve --target 1,2", ["solve", "--target", "1,2"]),
]


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--bin", action="append")
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--solve-runs", type=int, default=40)
    p.add_argument("--optimal-random", nargs="*", default=[])
    p.add_argument("--seed", type=int, default=1)
    a = p.parse_args()
    bins = a.bin or ["target/release/regionmap"]
    if a.optimal_random:
        return optimal_random(bins, a.optimal_random, a.seed)
    with tempfile.TemporaryDirectory() as d:
        for label, args in COMMANDS:
            runs = a.solve_runs if args[0] == "solve" else a.runs
            times = {b: [] for b in bins}
            for _ in range(runs):
                for b in bins:
                    cmd = [b] + [x.format(d=d) for x in args]
                    t = time.perf_counter()
                    out = subprocess.run(cmd, capture_output=True)
                    times[b].append(time.perf_counter() - t)
                    if out.returncode != 0:
                        raise SystemExit(f"{cmd} failed: {out.stderr.decode()}")
            for b in bins:
                ts = times[b]
                print(f"{label:<24} {os.path.relpath(b):<40} median {statistics.median(ts):.4f} s "
                      f"(min {min(ts):.4f}, max {max(ts):.4f}, {len(ts)} runs)")


def optimal_random(bins, specs, seed):
    # With several binaries, each target is run by each binary in turn (A, B, A, B, ...),
    # so that all see the same machine load; the paired median difference is printed too.
    every = {b: [] for b in bins}
    for spec in specs:
        l, count = spec.split("=")
        rng = random.Random(seed)
        e = 2.0 * math.pi
        ts = {b: [] for b in bins}
        for _ in range(int(count)):
            tg = (round(rng.uniform(-e, e), 6), round(rng.uniform(-e, e), 6))
            for b in bins:
                cmd = [b, "solve", "--l", l, "--target", f"{tg[0]},{tg[1]}", "--optimal", "--json"]
                t = time.perf_counter()
                out = subprocess.run(cmd, capture_output=True)
                ts[b].append(time.perf_counter() - t)
                if out.returncode != 0:
                    raise SystemExit(f"{cmd} failed: {out.stderr.decode()}")
        for b in bins:
            every[b] += ts[b]
            print(f"solve --optimal, l = {l}, {count} random targets  {os.path.relpath(b):<30} "
                  f"median {statistics.median(ts[b]):.4f} s (min {min(ts[b]):.4f}, max {max(ts[b]):.4f})")
    for b in bins:
        print(f"solve --optimal, all {len(every[b])} targets  {os.path.relpath(b):<30} "
              f"median {statistics.median(every[b]):.4f} s")
    for b in bins[1:]:
        d = [y - x for x, y in zip(every[bins[0]], every[b])]
        print(f"paired median difference {os.path.relpath(b)} - {os.path.relpath(bins[0])}: "
              f"{statistics.median(d):+.4f} s")


if __name__ == "__main__":
    main()
