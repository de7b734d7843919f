#!/usr/bin/env python3
"""Independent re-simulation of `regionmap solve --optimal`: each bang-bang optimum's
relay control (switching instants from the JSON) integrated by this script's own RK4,
exactly piecewise between switchings, from rest at the start; prints the end-condition
error per target and the largest.

Model (1.1) in the dimensionless form of NOTES.md, written here from the equations (as in
direct_transcription.py), sharing no code with regionmap. Optima with a singular arc are
listed but not re-simulated here (tests/optimal_trajectory.rs does those).

    scripts/compare/resimulate.py [--binary B] [--random 0.5=100 0.2=50] [--seed 1]
        [--targets L:PHI1,PHI2 ...] [--grid N] [--steps 4000]

Standard library only.
"""
import argparse
import json
import math
import subprocess
import sys

from targets import cases as cases_of

I1, I2, M1MAX = 1.0 / 3.0, 1.0 / 3.0, 2.0
J1 = I1 + 1.0


def rhs(l, x, u):
    p1, w1, p2, w2 = x
    c, s = math.cos(p1 - p2), math.sin(p1 - p2)
    b1 = u[0] - u[1] - l * s * w2 ** 2
    b2 = u[1] + l * s * w1 ** 2
    det = J1 * I2 - (l * c) ** 2
    return [w1, (I2 * b1 - l * c * b2) / det, w2, (J1 * b2 - l * c * b1) / det]


def rk4(l, x, u, h):
    k1 = rhs(l, x, u)
    k2 = rhs(l, [x[i] + h / 2 * k1[i] for i in range(4)], u)
    k3 = rhs(l, [x[i] + h / 2 * k2[i] for i in range(4)], u)
    k4 = rhs(l, [x[i] + h * k3[i] for i in range(4)], u)
    return [x[i] + h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]) for i in range(4)]


def end_error(l, target, opt, steps):
    """max |x(T) − x_target| of the relay control in `opt` (start at rest at 0)."""
    t_final = opt["T"]
    sw = [opt["M1_switches"], opt["M2_switches"]]
    first = [opt["M1_first_sign"], opt["M2_first_sign"]]
    lims = [M1MAX, 1.0]
    cuts = sorted(set([0.0, t_final] + sw[0] + sw[1]))
    x = [0.0, 0.0, 0.0, 0.0]
    for a, b in zip(cuts, cuts[1:]):
        mid = 0.5 * (a + b)
        u = [first[d] * lims[d] * (-1) ** sum(1 for s in sw[d] if s <= mid) for d in range(2)]
        h = (b - a) / steps
        for _ in range(steps):
            x = rk4(l, x, u, h)
    goal = [target[0], 0.0, target[1], 0.0]
    return max(abs(x[i] - goal[i]) for i in range(4))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--binary", default="target/release/regionmap")
    ap.add_argument("--random", nargs="*", default=[])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--targets", nargs="*", default=[])
    ap.add_argument("--grid", type=int, help="solve on this lattice (as `sweep --grid`)")
    ap.add_argument("--steps", type=int, default=4000, help="RK4 steps per arc")
    a = ap.parse_args()
    cases = cases_of(a.random, a.targets, a.seed)
    worst, singular, failed = 0.0, [], []
    for l, tg in cases:
        grid = ["--grid", str(a.grid)] if a.grid else []
        out = subprocess.run([a.binary, "solve", "--l", str(l), "--target", f"{tg[0]},{tg[1]}",
                              "--optimal", "--json"] + grid, capture_output=True, text=True)
        opt = json.loads(out.stdout).get("optimal") if out.returncode == 0 else None
        if opt is None:
            failed.append((l, tg))
            continue
        if opt.get("singular_arcs"):
            singular.append((l, tg))
            continue
        err = end_error(l, tg, opt, a.steps)
        worst = max(worst, err)
        print(f"l = {l}, target {tg}: T_opt {opt['T']:.9f} {opt['pmp_status']:<12} end error {err:.1e}")
    n = len(cases) - len(singular) - len(failed)
    print(f"\n{n} bang-bang optima re-simulated: largest end-condition error {worst:.1e}; "
          f"with a singular arc (not re-simulated here) {len(singular)}: {singular}; "
          f"no optimum {len(failed)}: {failed}")
    return 0 if worst <= 1e-9 and not failed else 1


if __name__ == "__main__":
    sys.exit(main())
