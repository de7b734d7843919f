#!/usr/bin/env python3
"""Random valid arms × targets through `regionmap solve --json`: outcome counts and the
slowest case.

    scripts/random-arms.py [--cases 300] [--seed 1] [--jobs 2]

Arms are drawn over the whole valid ranges (README, "Limits"): I1 = 0 or log-uniform in
[1e-2, 1e4], I2 log-uniform in [1e-4, 1e4], l uniform below min(100, the mass-matrix
bound), M1⁰/M2⁰ log-uniform in [1e-3, 1e3]; targets uniform in the default box ±2π.
Every `ok` answer's residual must be ≤ 1e-10; every other outcome must be a named status.
"""

import argparse
import json
import math
import os
import random
import subprocess
import sys
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor


def arm(rng):
    i1 = 0.0 if rng.random() < 0.1 else 10 ** rng.uniform(-2, 4)
    i2 = 10 ** rng.uniform(-4, 4)
    l_max = min(100.0, 0.999 * math.sqrt((i1 + 1.0) * i2))
    l = 0.0 if rng.random() < 0.1 else rng.uniform(0.0, l_max)
    m = 10 ** rng.uniform(-3, 3)
    return i1, i2, l, m


def one(binary, case):
    (i1, i2, l, m), (t1, t2) = case
    args = [binary, "solve", "--json", "--i1", repr(i1), "--i2", repr(i2), "--l", repr(l),
            "--m1-max", repr(m), "--target", f"{t1!r},{t2!r}"]
    t0 = time.time()
    p = subprocess.run(args, capture_output=True, timeout=120)
    dt = time.time() - t0
    err = p.stderr.decode(errors="replace")
    if "panicked" in err:
        return "panic", dt, args, err[-200:]
    if p.returncode == 2:
        return "refused (exit 2)", dt, args, err.strip()[-160:]
    if p.stdout:
        v = json.loads(p.stdout)
        if v["status"] == "ok" and v["residual"] > 1e-10:
            return "ok with residual > 1e-10", dt, args, v["residual"]
        return v["status"], dt, args, ""
    if "budget_exhausted" in err:
        return "command budget_exhausted (exit 1)", dt, args, ""
    if p.returncode == 1 and "error: " in err:
        # A named failure of the whole target, e.g. "region map: branches … share no sign index".
        reason = err.split("error: ", 1)[1].split(":", 1)[0]
        return f"{reason} (exit 1)", dt, args, err.strip()[-160:]
    return f"exit {p.returncode}", dt, args, err.strip()[-160:]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", type=int, default=300)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    subprocess.run(["cargo", "build", "--release", "-q"], cwd=root, check=True)
    binary = os.path.join(root, "target", "release", "regionmap")
    rng = random.Random(a.seed)
    cases = [(arm(rng), (rng.uniform(-2 * math.pi, 2 * math.pi),
                         rng.uniform(-2 * math.pi, 2 * math.pi))) for _ in range(a.cases)]
    t0 = time.time()
    with ThreadPoolExecutor(a.jobs) as ex:
        results = list(ex.map(lambda c: one(binary, c), cases))
    counts = Counter(r[0] for r in results)
    print(f"{a.cases} random valid arms × targets (seed {a.seed}, {a.jobs} at a time) in "
          f"{time.time() - t0:.0f} s")
    for k, v in counts.most_common():
        print(f"  {k:40} {v}")
    times = sorted(r[1] for r in results)
    print(f"  wall time per case: median {times[len(times) // 2]:.2f} s, max {times[-1]:.2f} s")
    slow = max(results, key=lambda r: r[1])
    print(f"  slowest: {slow[1]:.2f} s: {' '.join(slow[2][1:])} → {slow[0]}")
    bad = [r for r in results if r[0] in ("panic", "ok with residual > 1e-10")
           or r[0].startswith("exit") or r[0].startswith("refused")]
    for r in bad[:10]:
        print("PROBLEM", r)
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
