#!/usr/bin/env python3
"""Independent validation of `regionmap solve --optimal`: the minimum-time problem
solved by direct transcription (multiple shooting, CasADi + IPOPT).

Model (1.1) in the dimensionless form of NOTES.md, written here from the equations and
sharing no code with regionmap. Time is scaled, t = s·T, s in [0, 1], with N control
intervals, piecewise-constant controls |M1| <= M1max, |M2| <= 1, four RK4 substeps per
interval, rest-to-rest boundary conditions, objective T.

IPOPT is started twice: from the section-2 closed form (the paper's own guess, shared
with nothing of regionmap's search), and from regionmap's optimum (a polish, which shows
whether a better optimum lies next to it). The better of the two is compared with
regionmap's T_opt; switchings are counted as sign changes of the saturated controls
(a passage through a singular arc from one sign to the other counts as one, on both
sides), and singular arcs (stretches off the bounds) are compared by drive and ends.
"""
import argparse
import json
import math
import subprocess
import sys
import time

import casadi as ca

I1, I2, M1MAX = 1.0 / 3.0, 1.0 / 3.0, 2.0
J1 = I1 + 1.0


def dynamics(l):
    x = ca.MX.sym("x", 4)
    u = ca.MX.sym("u", 2)
    p1, w1, p2, w2 = x[0], x[1], x[2], x[3]
    c, s = ca.cos(p1 - p2), ca.sin(p1 - p2)
    b1 = u[0] - u[1] - l * s * w2 ** 2
    b2 = u[1] + l * s * w1 ** 2
    det = J1 * I2 - (l * c) ** 2
    a1 = (I2 * b1 - l * c * b2) / det
    a2 = (J1 * b2 - l * c * b1) / det
    return ca.Function("f", [x, u], [ca.vertcat(w1, a1, w2, a2)])


def section2_guess(target, n):
    """Section 2 (l = 0) time-optimal controls for the guess: piecewise-constant values."""
    d1, d2 = target
    psi = J1 * d1 + I2 * d2
    t1s = 2.0 * math.sqrt(abs(psi) / M1MAX)
    t2s = 2.0 * math.sqrt(I2 * abs(d2))
    t = max(t1s, t2s, 1e-3)
    s1 = 1.0 if psi >= 0 else -1.0
    s2 = 1.0 if d2 >= 0 else -1.0
    u = []
    for k in range(n):
        tk = (k + 0.5) / n * t
        u.append([M1MAX * s1 * (1 if tk < t / 2 else -1), s2 * (1 if tk < t / 2 else -1)])
    return t, u


def relay_guess(opt, n):
    """regionmap's optimum sampled on the grid (singular arcs at their mean torque)."""
    t = opt["T"]
    lims = (M1MAX, 1.0)

    def torque(d, tk):
        sw = opt[f"M{d + 1}_switches"]
        for a in opt.get("singular_arcs", []):
            if a["drive"] == d + 1:
                if a["from"] <= tk < a["to"]:
                    return 0.5 * (a["torque_min"] + a["torque_max"])
                if tk >= a["to"]:
                    return a["sign_after"] * lims[d] * (-1) ** sum(1 for s in sw if a["to"] < s <= tk)
        return opt[f"M{d + 1}_first_sign"] * lims[d] * (-1) ** sum(1 for s in sw if s <= tk)

    u = []
    for k in range(n):
        tk = (k + 0.5) / n * t
        u.append([torque(0, tk), torque(1, tk)])
    return t, u


def transcribe(l, target, n, guess):
    f = dynamics(l)
    opti = ca.Opti()
    X = opti.variable(4, n + 1)
    U = opti.variable(2, n)
    T = opti.variable()
    h = T / n
    for k in range(n):
        xk = X[:, k]
        uk = U[:, k]
        sub = 4
        hs = h / sub
        for _ in range(sub):
            k1 = f(xk, uk)
            k2 = f(xk + hs / 2 * k1, uk)
            k3 = f(xk + hs / 2 * k2, uk)
            k4 = f(xk + hs * k3, uk)
            xk = xk + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        opti.subject_to(X[:, k + 1] == xk)
    opti.subject_to(X[:, 0] == ca.DM([0, 0, 0, 0]))
    opti.subject_to(X[:, n] == ca.DM([target[0], 0, target[1], 0]))
    opti.subject_to(opti.bounded(-M1MAX, U[0, :], M1MAX))
    opti.subject_to(opti.bounded(-1.0, U[1, :], 1.0))
    opti.subject_to(opti.bounded(0.05, T, 50.0))
    t0, u0 = guess
    opti.set_initial(T, t0)
    opti.set_initial(U, ca.DM(u0).T)
    for k in range(n + 1):
        s = k / n
        opti.set_initial(X[:, k], ca.DM([s * target[0], 0, s * target[1], 0]))
    opti.minimize(T)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "max_iter": 3000, "tol": 1e-10})
    try:
        sol = opti.solve()
    except RuntimeError:
        return None
    u = sol.value(U)
    t_opt = float(sol.value(T))
    counts, singular = [], []
    for drive, (row, lim) in enumerate(zip(u, (M1MAX, 1.0))):
        signs = [1 if v > 0.5 * lim else -1 if v < -0.5 * lim else 0 for v in row]
        signs = [s for s in signs if s != 0]
        counts.append(sum(1 for a, b in zip(signs, signs[1:]) if a != b))
        # A stretch of at least 5 intervals off the bounds: a singular arc, not a switch.
        run = 0
        for k, v in enumerate(list(row) + [lim]):
            if abs(v) < 0.95 * lim:
                run += 1
            else:
                if run >= 5:
                    singular.append((drive + 1, round((k - run) / n * t_opt, 3), round(k / n * t_opt, 3)))
                run = 0
    return {"T": t_opt, "switches": counts, "singular": singular}


def regionmap(binary, l, target):
    out = subprocess.run(
        [binary, "solve", "--l", str(l), "--target", f"{target[0]},{target[1]}", "--optimal", "--json"],
        capture_output=True, text=True, check=True,
    ).stdout
    return json.loads(out)


TARGETS = [(1.0, 2.0), (2.0, 1.0), (-1.0, 2.0), (3.0, -1.0), (0.5, 3.0), (2.0, 4.0),
           (-2.0, -1.0), (4.0, 2.0), (-3.0, 1.0), (1.0, -3.0), (3.0, 3.0), (-2.0, 4.0),
           (round(math.pi, 6), round(-4.0 * math.pi / 3.0, 6))]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--binary", default="target/release/regionmap")
    ap.add_argument("--intervals", type=int, default=200)
    ap.add_argument("--l", type=float, nargs="*", default=[0.2, 0.5])
    a = ap.parse_args()
    print(f"{'l':>4} {'target':>12} | {'T 3-switch':>10} {'T_opt':>10} {'sw':>5} {'pmp':>12} | "
          f"{'T DT(sec.2)':>11} {'T DT(polish)':>12} {'sw DT':>5} | {'T_opt - T_DT':>12} {'agree':>5}")
    worst = -math.inf
    all_agree = True
    for l in a.l:
        for tg in TARGETS:
            r = regionmap(a.binary, l, tg)
            opt = r["optimal"]
            sw = [len(opt["M1_switches"]), len(opt["M2_switches"])]
            arcs = opt.get("singular_arcs", [])
            for arc in arcs:  # a passage through a singular arc from one sign to the other
                if arc["sign_before"] != arc["sign_after"]:
                    sw[arc["drive"] - 1] += 1
            t0 = time.perf_counter()
            cold = transcribe(l, tg, a.intervals, section2_guess(tg, a.intervals))
            warm = transcribe(l, tg, a.intervals, relay_guess(opt, a.intervals))
            runs = [x for x in (cold, warm) if x]
            dt = min(runs, key=lambda x: x["T"]) if runs else None
            _ = time.perf_counter() - t0
            if dt is None:
                print(f"{l:>4} {str(tg):>12} | IPOPT failed")
                all_agree = False
                continue
            diff = opt["T"] - dt["T"]
            # Singular arcs agree when the drives match and the ends lie within two mesh
            # intervals (the mesh cannot place them closer).
            mesh = 2.0 * dt["T"] / a.intervals
            same_arcs = len(arcs) == len(dt["singular"]) and all(
                d == x["drive"] and abs(f - x["from"]) <= mesh + 1e-3 and abs(t - x["to"]) <= mesh + 1e-3
                for (d, f, t), x in zip(dt["singular"], arcs))
            agree = dt["switches"] == sw and same_arcs
            worst = max(worst, diff)
            all_agree &= agree
            fmt = lambda x: f"{x['T']:.6f}" if x else "failed"
            print(f"{l:>4} {str(tg):>12} | {r['T']:>10.6f} {opt['T']:>10.6f} {str(sw):>5} {opt['pmp_status']:>12} | "
                  f"{fmt(cold):>11} {fmt(warm):>12} {str(dt['switches']):>5} | {diff:>12.2e} {str(agree):>5}"
                  + (f"  singular arc (drive, from, to): DT {dt['singular']}, regionmap "
                     f"{[(x['drive'], round(x['from'], 3), round(x['to'], 3)) for x in arcs]}"
                     if dt["singular"] or arcs else ""))
    print(f"largest T_opt - T_DT: {worst:.2e} (acceptance: <= 1e-4); switching counts agree everywhere: {all_agree}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
