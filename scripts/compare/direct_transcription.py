#!/usr/bin/env python3
"""Independent validation of `regionmap solve --optimal`: the minimum-time problem
solved by direct transcription (multiple shooting, CasADi + IPOPT).

Model (1.1) in the dimensionless form of NOTES.md, written here from the equations and
sharing no code with regionmap. Time is scaled, t = s·T, s in [0, 1], with N control
intervals, piecewise-constant controls |M1| <= M1max, |M2| <= 1, four RK4 substeps per
interval, rest-to-rest boundary conditions, objective T.

IPOPT is started from six guesses: the section-2 closed form (the paper's own guess,
shared with nothing of regionmap's search), zero torques for 1.3 times its T (nothing of
regionmap's either), regionmap's three-switch answer, and regionmap's optimum (a polish,
which shows whether a better optimum lies next to it), the states of all four a straight
line from start to target; and regionmap's optimum once more with the states its
controls give on the mesh ("ours+x"), and that start once more as a warm start ("ours+w":
IPOPT's barrier parameter and bound push near zero, so that the bang torques of the guess
are not first pushed off their bounds, which from "ours+x" can lead IPOPT to another local
optimum). The best of them is compared with
regionmap's T_opt; switchings are counted by one rule on both sides, as sign changes of
the torque read as + above half its bound, − below minus half, skipped in between (so a
passage through a singular arc from one sign to the other counts as one, and a singular
torque that swings past half the bound counts its swings, on both sides); singular arcs
(stretches off the bounds) are compared by drive and ends. `--save` keeps every raw
result, and `--load` reports from them again (e.g. after a change of these rules);
`--load FILE --rerun` runs regionmap again at the saved targets and reports the new answers
against the saved DT runs (those seeded from regionmap were seeded from the build that saved
them).
"""
import argparse
import gzip
import json
import math
import multiprocessing
import os
import statistics
import subprocess
import sys
import time

import casadi as ca

from targets import cases as cases_of

I1, I2, M1MAX = 1.0 / 3.0, 1.0 / 3.0, 2.0
LIMS = (M1MAX, 1.0)  # torque bounds of M1, M2


def dt_sign(v, lim):
    """The sign of a torque by the one rule for DT's torques and ours: + above half the
    bound `lim`, − below minus half, 0 (skipped) in between."""
    return 1 if v > 0.5 * lim else -1 if v < -0.5 * lim else 0


def drive_arcs(opt, d):
    """Drive `d`'s arcs of our control (JSON `control`: bang arcs and singular samples), in
    time order."""
    return sorted((a for a in opt["control"] if a["drive"] == d), key=lambda a: a["from"])


def sign_changes(torques, lim):
    """Switchings of one drive, by [`dt_sign`]: the count of sign changes."""
    signs = [dt_sign(v, lim) for v in torques]
    signs = [x for x in signs if x != 0]
    return sum(1 for a, b in zip(signs, signs[1:]) if a != b)


def open_text(path, mode, name=None):
    """`path` opened as text, through gzip if `name` (default: `path`) ends in .gz."""
    return (gzip.open if (name or path).endswith(".gz") else open)(path, mode)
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


def zero_guess(target, n):
    """Zero torques for 1.3 times the section-2 T."""
    t, _ = section2_guess(target, n)
    return 1.3 * t, [[0.0, 0.0] for _ in range(n)]


def three_switch_guess(r, n):
    """regionmap's three-switch answer (mode (3.1)) sampled on the grid; None where the
    target has no three-switch solution (its JSON has no `T`)."""
    if "T" not in r:
        return None
    t = r["T"]
    a, b = (-1) ** r["alpha"], (-1) ** r["beta"]
    once = [a if (k + 0.5) / n * t < r["t1"] else -a for k in range(n)]
    twice = [-b if r["t2"] <= (k + 0.5) / n * t < r["t3"] else b for k in range(n)]
    if r["one_switch_control"] == 1:
        u = [[M1MAX * x, y] for x, y in zip(once, twice)]
    else:
        u = [[M1MAX * y, x] for x, y in zip(once, twice)]
    return t, u


def relay_guess(opt, n):
    """regionmap's optimum sampled on the grid (singular arcs at their mean torque)."""
    t = opt["T"]
    lims = LIMS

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


def simulated_states(l, n, guess):
    """The states of the guess's controls on the mesh, by the transcription's own RK4."""
    f = dynamics(l)
    t0, u0 = guess
    hs = t0 / n / 4
    x = ca.DM.zeros(4)
    xs = [x]
    for k in range(n):
        uk = ca.DM(u0[k])
        for _ in range(4):
            k1 = f(x, uk)
            k2 = f(x + hs / 2 * k1, uk)
            k3 = f(x + hs / 2 * k2, uk)
            k4 = f(x + hs * k3, uk)
            x = x + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        xs.append(x)
    return xs


# IPOPT options of the warm start ("ours+w"): the guess is kept on its bounds.
WARM = {"bound_push": 1e-10, "bound_frac": 1e-10, "mu_init": 1e-9, "warm_start_init_point": "yes"}


def transcribe(l, target, n, guess, states=None, warm=False):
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
        x0 = states[k] if states is not None else ca.DM([s * target[0], 0, s * target[1], 0])
        opti.set_initial(X[:, k], x0)
    opti.minimize(T)
    ipopt = {"print_level": 0, "max_iter": 3000, "tol": 1e-10}
    if warm:
        ipopt.update(WARM)
    opti.solver("ipopt", {"print_time": False}, ipopt)
    try:
        sol = opti.solve()
    except RuntimeError:
        return None
    u = sol.value(U)
    t_opt = float(sol.value(T))
    counts, singular = [], []
    for drive, (row, lim) in enumerate(zip(u, LIMS)):
        counts.append(sign_changes(row, lim))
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


def regionmap(binary, l, target, grid=None):
    """`solve --optimal --json` at `target` (on the lattice of `--grid grid` if given: the
    optimal sweep's T_opt of that grid at its nodes)."""
    t0 = time.perf_counter()
    lattice = ["--grid", str(grid)] if grid else []
    out = subprocess.run(
        [binary, "solve", "--l", str(l), "--target", f"{target[0]},{target[1]}", "--optimal", "--json"]
        + lattice,
        capture_output=True, text=True, check=True,
    ).stdout
    return json.loads(out), time.perf_counter() - t0


TARGETS = [(1.0, 2.0), (2.0, 1.0), (-1.0, 2.0), (3.0, -1.0), (0.5, 3.0), (2.0, 4.0),
           (-2.0, -1.0), (4.0, 2.0), (-3.0, 1.0), (1.0, -3.0), (3.0, 3.0), (-2.0, 4.0),
           (round(math.pi, 6), round(-4.0 * math.pi / 3.0, 6))]


def counts_of(opt):
    """Sign changes of each drive (a passage through a singular arc counts as one): where
    the JSON has no `control` table."""
    sw = [len(opt["M1_switches"]), len(opt["M2_switches"])]
    for arc in opt.get("singular_arcs", []):
        if arc["sign_before"] != arc["sign_after"]:
            sw[arc["drive"] - 1] += 1
    return sw


def counts_like_dt(opt):
    """Sign changes of each drive read off our control (JSON `control`: bang torques and
    singular samples, in time order) by DT's rule, [`sign_changes`] (so a singular arc
    whose torque swings past ±half the bound counts its swings)."""
    out = []
    for d, lim in zip((1, 2), LIMS):
        vals = []
        for a in drive_arcs(opt, d):
            vals += [a["torque"]] if a["kind"] == "bang" else [v for _, v in a["samples"]]
        out.append(sign_changes(vals, lim))
    return out


def shortest_pulse(opt):
    """The shortest run of one sign of a drive's torque by DT's rule ([`dt_sign`]), read off
    our control (JSON `control`): a bang arc, or the part of a singular arc beyond ± half
    the bound. Without a control table, the shortest bang arc ([`shortest_arc`])."""
    if not opt.get("control"):
        return shortest_arc(opt)
    best = math.inf
    for d, lim in zip((1, 2), LIMS):
        pieces = []
        for a in drive_arcs(opt, d):
            if a["kind"] == "bang":
                pieces.append((a["from"], a["to"], dt_sign(a["torque"], lim)))
            else:
                s = a["samples"]
                pieces += [(t0, t1, dt_sign(v0, lim)) for (t0, v0), (t1, _) in zip(s, s[1:])]
        runs = []
        for t0, t1, sg in pieces:
            if sg == 0:
                continue
            if runs and runs[-1][2] == sg:
                runs[-1][1] = t1
            else:
                runs.append([t0, t1, sg])
        best = min([best] + [b - a for a, b, _ in runs])
    return best


def shortest_arc(opt):
    """The shortest bang arc of regionmap's optimum (between switchings, or at 0 or T)."""
    best = math.inf
    for d in (1, 2):
        ts = [0.0] + list(opt[f"M{d}_switches"]) + [opt["T"]]
        best = min([best] + [b - a for a, b in zip(ts, ts[1:])])
    return best


def compare(job):
    """One target: IPOPT from every guess, with regionmap's answer. A row of results."""
    l, tg, n, r, secs = job
    opt = r["optimal"]
    guesses = {"sec2": section2_guess(tg, n), "zero": zero_guess(tg, n),
               "3sw": three_switch_guess(r, n), "ours": relay_guess(opt, n)}
    runs = {k: g and transcribe(l, tg, n, g) for k, g in guesses.items()}
    # Our optimum again, its states simulated rather than a straight line.
    states = simulated_states(l, n, guesses["ours"])
    runs["ours_x"] = transcribe(l, tg, n, guesses["ours"], states)
    runs["ours_w"] = transcribe(l, tg, n, guesses["ours"], states, warm=True)
    print(f"l = {l}, target {tg}: done", file=sys.stderr, flush=True)
    return {"l": l, "target": tg, "r": r, "secs": secs, "runs": runs, "n": n}


def report(rows, tol):
    print(f"{'l':>4} {'target':>22} | {'T 3sw':>9} {'T_opt':>9} {'sw':>6} {'2nd order':>20} {'ms':>5} | "
          f"{'DT sec2':>9} {'DT zero':>9} {'DT 3sw':>9} {'DT ours':>9} {'ours+x':>9} {'ours+w':>9} {'sw DT':>6} | "
          f"{'T_opt-T_DT':>10} counts")
    worst, bad, short, disagree, failed, uncertified = -math.inf, [], [], [], [], []
    order2 = []
    for row in rows:
        r, opt, runs = row["r"], row["r"]["optimal"], row["runs"]
        ok = [x for x in runs.values() if x]
        fmt = lambda x: f"{x['T']:.6f}" if x else "failed"
        if not ok or opt is None:
            failed.append(row["target"])
            print(f"{row['l']:>4} {str(row['target']):>22} | failed")
            continue
        dt = min(ok, key=lambda x: x["T"])
        # Counted by DT's rule where our control is known (JSON `control`), else by passages.
        sw = counts_like_dt(opt) if opt.get("control") else counts_of(opt)
        diff = opt["T"] - dt["T"]
        worst = max(worst, diff)
        if diff > tol:
            bad.append((row["l"], row["target"], diff))
        mesh = dt["T"] / row["n"]
        verdict = "agree"
        if dt["switches"] != sw:
            pulse = shortest_pulse(opt)
            if pulse < mesh:
                verdict = f"pulse {pulse:.1e} < mesh {mesh:.1e}"
                short.append((row["l"], row["target"], sw, dt["switches"], pulse, mesh))
            elif (opt["pmp_status"] == "extremal" and (opt.get("bunch") or {}).get("order") == 2):
                # A certified relay approximating a singular arc of order 2: its pulses stand
                # for the arc's torque, which DT takes off the bounds; compare where.
                b = opt["bunch"]
                verdict = f"ours a relay on an order-2 arc of M{b['drive']}; DT singular {dt['singular']}"
                order2.append((row["l"], row["target"], sw, dt["switches"], (b["drive"], b["from"], b["to"]),
                               dt["singular"]))
            elif opt["pmp_status"] != "extremal":
                # Our search ended short (switchings bunching where a singular arc lies):
                # there is no extremal of ours to compare the counts of.
                verdict = f"ours uncertified ({opt.get('short_reason')}); DT singular {dt['singular']}"
                uncertified.append((row["l"], row["target"], sw, dt["switches"], opt.get("short_reason"),
                                    dt["singular"]))
            else:
                verdict = "DISAGREE"
                disagree.append((row["l"], row["target"], sw, dt["switches"]))
        so = opt.get("second_order", {}).get("status", "?")
        t3, dt3 = (f"{r['T']:.6f}", fmt(runs["3sw"])) if "T" in r else ("-", "-")
        print(f"{row['l']:>4} {str(row['target']):>22} | {t3:>9} {opt['T']:>9.6f} {str(sw):>6} {so:>20} "
              f"{1000 * row['secs']:>5.0f} | {fmt(runs['sec2']):>9} {fmt(runs['zero']):>9} {dt3:>9} "
              f"{fmt(runs['ours']):>9} {fmt(runs['ours_x']):>9} {fmt(runs['ours_w']) if 'ours_w' in runs else '-':>9} "
              f"{str(dt['switches']):>6} | {diff:>10.2e} {verdict}")
    secs = sorted(row["secs"] for row in rows)
    print(f"\n{len(rows)} targets; IPOPT failed from every guess at {len(failed)}: {failed}")
    print(f"largest T_opt - T_DT: {worst:.2e}; above {tol:.0e} at {len(bad)}: {bad}")
    agree = len(rows) - len(failed) - len(short) - len(disagree) - len(uncertified) - len(order2)
    print(f"switching counts agree at {agree}; "
          f"differ where a pulse is shorter than the DT mesh at {len(short)}:")
    for x in short:
        print(f"  l = {x[0]}, target {x[1]}: regionmap {x[2]}, DT {x[3]}, shortest pulse {x[4]:.2e} < mesh {x[5]:.2e}")
    print(f"differ where regionmap's search ended short of an extremal at {len(uncertified)}:")
    for x in uncertified:
        print(f"  l = {x[0]}, target {x[1]}: regionmap {x[2]} ({x[4]}), DT {x[3]}, DT's arcs off the bounds "
              f"(drive, from, to) {x[5]}")
    print(f"differ where regionmap's optimum is a relay approximating a singular arc of order 2 at "
          f"{len(order2)} (its bunch of switchings against DT's arcs off the bounds):")
    for x in order2:
        (d, lo, hi), arcs = x[4], [a for a in x[5] if a[0] == x[4][0]]
        # DT's arcs rounded to 1e-3 and resolved on its mesh: inside the bunch within 0.02.
        inside = bool(arcs) and all(lo - 0.02 <= a <= b <= hi + 0.02 for _, a, b in arcs)
        print(f"  l = {x[0]}, target {x[1]}: regionmap {x[2]}, bunch (drive, from, to) "
              f"({d}, {lo:.3f}, {hi:.3f}), DT {x[3]}, off the bounds {x[5]}"
              f"{', inside the bunch' if inside else ', NOT inside the bunch'}")
    print(f"differ otherwise at {len(disagree)}: {disagree}")
    if secs:
        print(f"solve --optimal wall time: median {1000 * statistics.median(secs):.0f} ms, "
              f"max {1000 * secs[-1]:.0f} ms over {len(secs)} targets")
    return 0 if not bad and not disagree and not failed else 1


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--binary", default="target/release/regionmap")
    ap.add_argument("--intervals", type=int, default=200)
    ap.add_argument("--grid", type=int, default=None,
                    help="solve on this lattice (as `sweep --grid`; default: solve's own)")
    ap.add_argument("--l", type=float, nargs="*", default=[0.2, 0.5])
    ap.add_argument("--random", nargs="*", default=[],
                    help="L=COUNT: COUNT random targets at l = L (instead of the fixed thirteen)")
    ap.add_argument("--targets", nargs="*", default=[],
                    help="L:PHI1,PHI2: these targets (instead of the fixed thirteen), e.g. to "
                         "re-run some of a --random table with more --intervals")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--tol", type=float, default=1e-4)
    ap.add_argument("--save", help="write every target's raw results (ours and each DT run) as "
                                   "JSON (gzipped if the name ends in .gz)")
    ap.add_argument("--load", help="report from a --save file instead of running anything")
    ap.add_argument("--rerun", action="store_true",
                    help="with --load: run regionmap (--binary) again at the saved targets and "
                         "report its answers against the saved DT runs (a new build checked "
                         "against IPOPT in seconds)")
    a = ap.parse_args()
    if a.rerun and not a.load:
        ap.error("--rerun needs --load")
    if a.load:
        with open_text(a.load, "rt") as f:
            rows = json.load(f)
        for row in rows:  # JSON has lists where the run had tuples
            row["target"] = tuple(row["target"])
            for run in filter(None, row["runs"].values()):
                run["singular"] = [tuple(x) for x in run["singular"]]
            if a.rerun:
                row["r"], row["secs"] = regionmap(a.binary, row["l"], row["target"], a.grid)
        return report(rows, a.tol)
    cases = cases_of(a.random, a.targets, a.seed)
    if not cases:
        cases = [(l, tg) for l in a.l for tg in TARGETS]
    # regionmap one target at a time (its wall times are quoted), then IPOPT in parallel.
    jobs = []
    for l, tg in cases:
        r, secs = regionmap(a.binary, l, tg, a.grid)
        jobs.append((l, tg, a.intervals, r, secs))
    with multiprocessing.Pool(a.jobs) as pool:
        rows = pool.map(compare, jobs, chunksize=1)
    if a.save:
        with open_text(a.save + ".tmp", "wt", name=a.save) as f:
            json.dump(rows, f)
        os.replace(a.save + ".tmp", a.save)
    return report(rows, a.tol)


if __name__ == "__main__":
    sys.exit(main())
