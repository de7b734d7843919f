#!/usr/bin/env python3
"""Independent baseline: the paper's example (4.2)-(4.4) solved the classical way.

Shooting on the four unknowns t1, t2, t3, T of mode (3.1)(1), alpha = beta = 0, with
scipy's solve_ivp (DOP853, rtol = atol = 1e-12, arc by arc) and fsolve (MINPACK hybrd,
finite-difference Jacobian), started from the l = 0 solution (4.5) as the paper does.
Written from the equations of NOTES.md, sharing no code with regionmap.

Prints the solution, its residual, and the median wall time per solve over --repeat
runs (--json for one JSON object).
"""
import argparse
import json
import statistics
import time

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

I1, I2, L, M1MAX = 1.0 / 3.0, 1.0 / 3.0, 0.2, 2.0
J1 = I1 + 1.0
TARGET = (1.0, 2.0)


def rhs(_t, x, m1, m2):
    p1, w1, p2, w2 = x
    c, s = np.cos(p1 - p2), np.sin(p1 - p2)
    b1 = m1 - m2 - L * s * w2 * w2
    b2 = m2 + L * s * w1 * w1
    det = J1 * I2 - (L * c) ** 2
    return [w1, (I2 * b1 - L * c * b2) / det, w2, (J1 * b2 - L * c * b1) / det]


def controls(t, t1, t2, t3):
    """M1 = +M1max before t1, -M1max after; M2 = +1, -1 on [t2, t3), +1 after."""
    m1 = M1MAX if t < t1 else -M1MAX
    m2 = -1.0 if t2 <= t < t3 else 1.0
    return m1, m2


def simulate(t1, t2, t3, big_t):
    x = np.zeros(4)
    cuts = sorted({0.0, big_t} | {v for v in (t1, t2, t3) if 0.0 < v < big_t})
    for a, b in zip(cuts[:-1], cuts[1:]):
        m1, m2 = controls(0.5 * (a + b), t1, t2, t3)
        sol = solve_ivp(rhs, (a, b), x, method="DOP853", rtol=1e-12, atol=1e-12, args=(m1, m2))
        x = sol.y[:, -1]
    return x


def residual(p):
    x = simulate(*p)
    return [x[0] - TARGET[0], x[1], x[2] - TARGET[1], x[3]]


def solve():
    guess = [1.0, 5.0 / 6.0, 11.0 / 6.0, 2.0]  # (4.5)
    return fsolve(residual, guess, xtol=1e-13, full_output=False)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    times, p = [], None
    for _ in range(a.repeat):
        t0 = time.perf_counter()
        p = solve()
        times.append(time.perf_counter() - t0)
    res = max(abs(v) for v in residual(p))
    out = {
        "t1": p[0], "t2": p[1], "t3": p[2], "T": p[3], "residual": res,
        "median_seconds": statistics.median(times), "repeat": a.repeat,
    }
    if a.json:
        print(json.dumps(out))
    else:
        print(f"scipy solve_ivp(DOP853) + fsolve: t1={p[0]:.6f} t2={p[1]:.6f} t3={p[2]:.6f} "
              f"T={p[3]:.6f}, max|(3.2)| = {res:.1e}, median {1e3 * out['median_seconds']:.1f} ms/solve")


if __name__ == "__main__":
    main()
