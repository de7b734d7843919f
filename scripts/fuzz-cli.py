#!/usr/bin/env python3
"""CLI fuzz suite: generated bad, extreme and interrupted runs of every subcommand.

    scripts/fuzz-cli.py [--cases N] [--seed S] [--bin PATH] [--table]

Each case runs the release binary with a time limit (60 s; a run over 30 s is counted)
in a fresh folder, and is classified by exit status; besides, it checks that nothing
panicked, that a failed run left no file (neither a temporary nor an output it was asked
for), and that no special file or symbolic link given as an output was replaced. It
prints the counts by outcome and exits 1 if any check failed. `--table` also re-runs the
rows of the hardening table of issue 14 and prints their outcomes. CI runs a fast subset
(`--cases 120`). With `--table` it also interrupts 200 map runs near their end and checks
that each set of three files is all new or all old, never mixed.
"""

import argparse
import os
import random
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import time
from collections import Counter

LIMIT = 30.0
HARD_LIMIT = 60.0

NUMBERS = [
    "0", "-0", "1", "-1", "0.5", "2", "1e-3", "1e3", "1e4", "1e5", "1e-308", "1e308",
    "-1e308", "nan", "inf", "-inf", "abc", "", " 0.5", "0.2 ", "1e", "0x10", "1,2",
    "3.3333333333333335", "100", "101", "1e-4", "9e-5",
]
PAIRS = ["1,2", "-1,-2", " 1 , 2 ", "1", "1,2,3", "a,b", "nan,0", "inf,1", "1e308,0",
         "100,100", "12.5,-12.5", "13,0", "6.28,6.28", "0,0", "1,-3", ",", "1e4,0"]
GRIDS = ["2", "3", "5", "11", "0", "1", "2002", "-5", "abc", "1e3", " 5"]
EXTENTS = ["6.283185307179586", "1", "0", "-1", "12.566370614359172", "12.6", "1000",
           "nan", "1e-300"]
TOLS = ["1e-12", "1e-9", "1e-8", "1e-7", "1e-6", "1e-14", "1e-15", "0", "nan"]
PARAMS_TEXTS = [
    "link1_length = 1.0\ncom_distance = 0.2\nmass2 = 10\ninertia1 = 3.3333333333333335\n"
    "inertia2 = 3.3333333333333335\ntorque1_max = 2\ntorque2_max = 1\n",
    "link1_length = 1.0\ncom_distance = 0.2\nmass2 = 1e-300\ninertia1 = 3.3\ninertia2 = 3.3\n"
    "torque1_max = 2\ntorque2_max = 1\n",
    "link1_length = 1.0\ncom_distance = 0.2\nmass2 = 10\nmass2 = 11\n",
    "link1_length = 1.0\ncom_distance = \n",
    "link1_length = \"one\"\n",
    "[section]\nx = 1\n",
    "",
    "link1_length = 1.0\ncom_distance = 5\nmass2 = 10\ninertia1 = 3.3\ninertia2 = 3.3\n"
    "torque1_max = 2\ntorque2_max = 1\n",
]


GOOD = {
    "num": ["0.2", "0.5", "0.35", "1", "2", "0.3333333333333333", "0"],
    "pair": ["1,2", "-1,-2", "1,-3", "3,-2", "0.5,0.5", "-2,4"],
}


def pick(rng, good, bad, p_good=0.85):
    """A good value with probability p_good, else one of the bad or extreme ones."""
    return rng.choice(good) if rng.random() < p_good else rng.choice(bad)


def special_paths(d):
    """Output paths of every kind, created in folder d: name -> path."""
    os.symlink("real.csv", os.path.join(d, "link.csv"))
    with open(os.path.join(d, "real.csv"), "w") as f:
        f.write("old\n")
    os.symlink("nowhere.csv", os.path.join(d, "dangling.csv"))
    os.mkfifo(os.path.join(d, "fifo.csv"))
    os.mkdir(os.path.join(d, "folder"))
    return {
        "plain": os.path.join(d, "out"),
        "missing_dir": os.path.join(d, "no", "out"),
        "dev_null": "/dev/null",
        "dev_full": "/dev/full",
        "link": os.path.join(d, "link.csv"),
        "dangling": os.path.join(d, "dangling.csv"),
        "fifo": os.path.join(d, "fifo.csv"),
        "folder": os.path.join(d, "folder"),
        "long": os.path.join(d, "x" * 246),
        "toolong": os.path.join(d, "x" * 256),
    }


def kinds(paths):
    """The file types of the special paths (to check that none was replaced)."""
    out = {}
    for k in ["dev_null", "dev_full", "link", "fifo", "folder", "dangling"]:
        try:
            out[k] = stat.S_IFMT(os.lstat(paths[k]).st_mode)
        except FileNotFoundError:
            out[k] = None
    return out


def out_path(rng, paths, ext):
    kind = rng.choice(["plain"] * 16 + list(paths.keys()))
    p = paths[kind]
    if kind in ("plain", "missing_dir", "long", "toolong"):
        p = p + rng.choice([ext] * 6 + [".txt", ""])
    return kind, p


def model_args(rng, d):
    args = []
    for flag in ["--l", "--i1", "--i2", "--m1-max"]:
        if rng.random() < 0.35:
            args += [flag, pick(rng, GOOD["num"], NUMBERS)]
    if rng.random() < 0.15:
        args += ["--tol", pick(rng, ["1e-12", "1e-10", "1e-9"], TOLS)]
    if rng.random() < 0.15:
        args += ["--from", pick(rng, GOOD["pair"], PAIRS)]
    if rng.random() < 0.12:
        p = os.path.join(d, "arm.toml")
        choice = rng.randrange(len(PARAMS_TEXTS) + 3)
        if choice < len(PARAMS_TEXTS):
            with open(p, "w") as f:
                f.write(PARAMS_TEXTS[choice])
        elif choice == len(PARAMS_TEXTS):
            os.mkfifo(p)
        elif choice == len(PARAMS_TEXTS) + 1:
            p = "/dev/zero"
        else:
            p = os.path.join(d, "missing.toml")
        args += ["--params", p]
    return args


def grid_args(rng):
    args = []
    if rng.random() < 0.7:
        args += ["--grid", pick(rng, ["3", "5", "11"], GRIDS)]
    else:
        args += ["--grid", "5"]
    if rng.random() < 0.3:
        args += ["--extent", pick(rng, ["1", "3", "6.283185307179586"], EXTENTS)]
    return args


def size_args(rng):
    args = []
    if rng.random() < 0.15:
        args += ["--width", rng.choice(["100", "99", "10001", "640", "0", "-5", "abc", "1600"])]
    if rng.random() < 0.1:
        args += ["--height", rng.choice(["100", "1200", "1201", "5000", "10001", "x"])]
    return args


# --chatter-switchings: valid (0, 14–120) and not.
CHATTER = ["0", "14", "80", "120", "13", "121", "-1", "x"]
# --repair-passes: valid (1, 2) and not.
PASSES = ["1", "2", "0", "3", "-1", "x"]


def case(rng, d, paths):
    """One generated command line and the output paths it names."""
    sub = rng.choice(["map", "map", "solve", "solve", "boundary", "sweep", "trajectory",
                      "arm", "study", "junk"])
    outs = []
    if sub == "map":
        k, p = out_path(rng, paths, rng.choice([".svg", ".png", ".pdf"]))
        args = ["--out", p, "--no-progress"]
        outs.append((k, p))
        if rng.random() < 0.3:
            k2, p2 = out_path(rng, paths, ".csv")
            args += ["--csv", p2]
            outs.append((k2, p2))
        if rng.random() < 0.2:
            args += ["--boundary-csv", rng.choice([p, paths["plain"] + ".csv"])]
        args += grid_args(rng) + size_args(rng)
    elif sub == "solve":
        args = ["solve", "--target", pick(rng, GOOD["pair"], PAIRS)]
        if rng.random() < 0.3:
            args.append("--optimal")
        if rng.random() < 0.3:
            args.append("--json")
        if rng.random() < 0.1:
            args += ["--max-iter", rng.choice(["0", "5", "1000", "1001", "-1", "x"])]
        if rng.random() < 0.1:
            args += ["--chatter-switchings", rng.choice(CHATTER)]
        if rng.random() < 0.05:
            args += ["--repair-passes", rng.choice(PASSES)]
        if rng.random() < 0.3:
            args += grid_args(rng)
    elif sub == "boundary":
        k, p = out_path(rng, paths, ".csv")
        args = ["boundary", "--csv", p, "--no-progress"]
        outs.append((k, p))
        if rng.random() < 0.4:
            args += ["--extent", rng.choice(EXTENTS)]
    elif sub == "sweep":
        k, p = out_path(rng, paths, ".csv")
        args = ["sweep", "--csv", p, "--no-progress"] + grid_args(rng)
        outs.append((k, p))
        if rng.random() < 0.4:
            k2, p2 = out_path(rng, paths, ".png")
            args += ["--out", p2]
            outs.append((k2, p2))
        if rng.random() < 0.3:
            args.append("--optimal")
        if rng.random() < 0.3:
            args += ["--color-by", rng.choice(["T", "gap", "t-opt", "structure", "x"])]
        if rng.random() < 0.1:
            args += ["--chatter-switchings", rng.choice(CHATTER)]
        if rng.random() < 0.05:
            args += ["--repair-passes", rng.choice(PASSES)]
        args += size_args(rng)
    elif sub in ("trajectory", "arm"):
        ext = rng.choice([".svg", ".png", ".pdf"] + ([".gif"] if sub == "arm" else []))
        k, p = out_path(rng, paths, ext)
        args = [sub, "--target", pick(rng, GOOD["pair"], PAIRS), "--out", p]
        outs.append((k, p))
        if rng.random() < 0.4:
            args.append("--optimal")
        if sub == "trajectory":
            if rng.random() < 0.5:
                k2, p2 = out_path(rng, paths, ".csv")
                args += ["--csv", p2]
                outs.append((k2, p2))
            if rng.random() < 0.3:
                args += ["--dt", rng.choice(["0.01", "1e-9", "0", "-1", "nan", "1e308"])]
            if rng.random() < 0.2 and "--optimal" in args:
                args.append("--compare")
        else:
            if rng.random() < 0.3:
                args += ["--l2", rng.choice(["1", "1e308", "0", "1e-4", "100", "x"])]
            if rng.random() < 0.3:
                args += ["--instants", rng.choice(["2", "1", "100", "101", "x"])]
        args += size_args(rng)
    elif sub == "study":
        study = os.path.join(d, "s.toml")
        texts = [
            "[study]\ngrid = 5\n[arms]\nl = [0.0, 0.5]\n",
            "[study]\ngrid = 1\n[arms]\nl = [0.2]\n",
            "[arms]\nlx = [0.2]\n",
            "[arms]\nl = [-1]\n",
            "[study]\nfigure = \"gif\"\n[arms]\nl = [0.2]\n",
            "[study]\ngrid = 3\noptimal = true\n[arms]\nm1_max = [1.0, 1e3]\n",
            "not toml",
        ]
        with open(study, "w") as f:
            f.write(rng.choice(texts))
        if rng.random() < 0.5:
            args = ["study", "run", study, "--out-dir", os.path.join(d, "st")]
            if rng.random() < 0.4:
                args += ["--shard", rng.choice(["1/2", "2/2", "0/2", "3/2", "x"])]
        else:
            args = ["study", "merge", rng.choice([os.path.join(d, "st"), d, "/nonexistent"])]
    else:
        args = rng.choice([["--bogus"], ["solve"], ["solve", "--target"], ["help"],
                           ["arm", "--target", "1,2"], ["sweep"], ["--version"], []])
    model = model_args(rng, d) if sub not in ("study", "junk") else []
    return sub, args + model, outs


def run(binary, args, cwd, kill_after=None):
    t0 = time.time()
    p = subprocess.Popen([binary] + args, cwd=cwd, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, start_new_session=True)
    if kill_after is not None:
        try:
            p.wait(timeout=kill_after)
        except subprocess.TimeoutExpired:
            p.send_signal(random.choice([signal.SIGINT, signal.SIGTERM]))
    try:
        out, err = p.communicate(timeout=HARD_LIMIT)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, err = p.communicate()
        return None, time.time() - t0, out, err
    return p.returncode, time.time() - t0, out, err


def left_files(d, before):
    """Temporaries anywhere under d, and files that were not there before."""
    temps, new = [], []
    for root, _, files in os.walk(d):
        for f in files:
            full = os.path.join(root, f)
            if f.startswith(".regionmap-"):
                temps.append(full)
            elif full not in before:
                new.append(full)
    return temps, new


def snapshot(d):
    out = set()
    for root, _, files in os.walk(d):
        for f in files:
            out.add(os.path.join(root, f))
    return out


TABLE = [
    ("P1", ["solve", "--target", "1,2", "--i2", "1e308"]),
    ("P1", ["solve", "--target", "1,2", "--m1-max", "1e-308"]),
    ("P2", ["boundary", "--i1", "1e155", "--i2", "1e155", "--csv", "{d}/b.csv"]),
    ("P2", ["boundary", "--params", "{d}/m.toml", "--csv", "{d}/b.csv"]),
    ("H1", ["--extent", "1000", "--out", "{d}/f.svg"]),
    ("H1", ["boundary", "--extent", "1000", "--csv", "{d}/b.csv"]),
    ("H1", ["sweep", "--extent", "1000", "--csv", "{d}/s.csv"]),
    ("H2", ["solve", "--target", "100,100"]),
    ("H2", ["solve", "--target", "1e308,0"]),
    ("H2", ["trajectory", "--target", "1e308,0", "--out", "{d}/t.svg"]),
    ("H3", ["solve", "--target", "1,2", "--m1-max", "1e-3"]),
    ("H3", ["solve", "--target", "1,2", "--i2", "1e5"]),
    ("H3", ["solve", "--target", "1,2", "--params", "{d}/t1.toml"]),
    ("H4", ["solve", "--target", "1,2", "--params", "{d}/fifo.toml"]),
    ("H5", ["solve", "--target", "1,2", "--params", "/dev/zero"]),
    ("H6", ["arm", "--target", "1,2", "--l2", "1e308", "--out", "{d}/a.svg"]),
    ("O1", ["trajectory", "--target", "1,2", "--out", "{d}/t.svg", "--csv", "/dev/full"]),
    ("O4", ["boundary", "--csv", "{d}/" + "y" * 250 + ".csv"]),
    ("O4", ["--grid", "5", "--out", "{d}/" + "x" * 245 + ".svg"]),
    ("O5", ["boundary", "--csv", "/dev/null"]),
    ("O5", ["boundary", "--csv", "{d}/link.csv"]),
    ("O6", ["--grid", "5", "--out", "{d}/a.svg", "--csv", "{d}/a.svg"]),
    ("O6", ["--grid", "5", "--out", "{d}/a.svg", "--csv", "{d}/b.csv", "--boundary-csv", "{d}/b.csv"]),
    ("V1", ["--tol", "1e-7", "--grid", "21", "--out", "{d}/v.svg"]),
    ("V1", ["solve", "--target", "1,2", "--tol", "1e-6"]),
    ("V2", ["solve", "--target", "1,2", "--params", "{d}/dup.toml"]),
    ("V2", ["solve", "--target", "1,2", "--params", "{d}/syn.toml"]),
    ("V3", ["solve", "--target", "1,2", "--l", " 0.5"]),
]


def table(binary):
    print("\nhardening table (issue 14), re-run:")
    print(f"{'row':4} {'exit':>4} {'time':>7}  command → last line of stderr")
    for row, args in TABLE:
        d = tempfile.mkdtemp(prefix="regionmap-table-")
        try:
            with open(os.path.join(d, "m.toml"), "w") as f:
                f.write(PARAMS_TEXTS[1])
            with open(os.path.join(d, "t1.toml"), "w") as f:
                f.write(PARAMS_TEXTS[0].replace("torque1_max = 2", "torque1_max = 1e-300"))
            with open(os.path.join(d, "dup.toml"), "w") as f:
                f.write(PARAMS_TEXTS[2])
            with open(os.path.join(d, "syn.toml"), "w") as f:
                f.write(PARAMS_TEXTS[3])
            os.mkfifo(os.path.join(d, "fifo.toml"))
            with open(os.path.join(d, "real.csv"), "w") as f:
                f.write("old\n")
            os.symlink("real.csv", os.path.join(d, "link.csv"))
            a = [x.replace("{d}", d) for x in args]
            rc, dt, out, err = run(binary, a, d)
            lines = [l for l in err.decode(errors="replace").splitlines() if l.strip()]
            last = lines[-1] if lines else out.decode(errors="replace").splitlines()[-1]
            shown = " ".join(x if len(x) < 40 else x[:12] + "…" for x in args)
            print(f"{row:4} {str(rc):>4} {dt:6.2f}s  {shown} → {last[:110]}")
            if row == "O5":
                print(f"{'':4} {'':>4} {'':>7}  /dev/null still a device: "
                      f"{stat.S_ISCHR(os.stat('/dev/null').st_mode)}; link.csv still a link: "
                      f"{os.path.islink(os.path.join(d, 'link.csv'))}")
        finally:
            shutil.rmtree(d, ignore_errors=True)


def interrupted_sets(binary, n, rng):
    """O2: SIGINT/SIGTERM at random times around the end of a map run (which writes three
    files): afterwards each set must be all there (with the old files replaced) or all old,
    never mixed, and no temporary may be left."""
    states = Counter()
    for i in range(n):
        d = tempfile.mkdtemp(prefix="regionmap-o2-")
        try:
            names = ["m.svg", "m.csv", "m-boundary.csv"]
            for f in names:
                with open(os.path.join(d, f), "w") as fh:
                    fh.write("old\n")
            p = subprocess.Popen([binary, "--grid", "21", "--out", os.path.join(d, "m.svg"),
                                  "--no-progress"], stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
            time.sleep(rng.uniform(0.0, 0.35))
            p.send_signal(rng.choice([signal.SIGINT, signal.SIGTERM]))
            p.wait()
            new = [open(os.path.join(d, f), "rb").read() != b"old\n" for f in names]
            temps = [f for f in os.listdir(d) if f.startswith(".regionmap-")]
            key = "all new" if all(new) else "all old" if not any(new) else "MIXED"
            states[key + (" + temporaries" if temps else "")] += 1
        finally:
            shutil.rmtree(d, ignore_errors=True)
    print(f"\nO2: {n} map runs (3 files each) interrupted at random times: "
          + ", ".join(f"{k} {v}" for k, v in sorted(states.items())))
    return all(k in ("all new", "all old") for k in states)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=600)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--bin", default=None)
    ap.add_argument("--table", action="store_true")
    a = ap.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    binary = os.path.abspath(a.bin) if a.bin else os.path.join(root, "target", "release", "regionmap")
    if a.bin is None:
        subprocess.run(["cargo", "build", "--release", "-q"], cwd=root, check=True)
    rng = random.Random(a.seed)
    random.seed(a.seed)
    counts = Counter()
    by_sub = Counter()
    problems = []
    slowest = (0.0, None)
    t_all = time.time()
    for i in range(a.cases):
        d = tempfile.mkdtemp(prefix="regionmap-fuzz-")
        try:
            paths = special_paths(d)
            sub, args, outs = case(rng, d, paths)
            kill_after = rng.uniform(0.05, 1.5) if rng.random() < 0.08 else None
            before = snapshot(d)
            k0 = kinds(paths)
            null0 = os.stat("/dev/null").st_mode
            rc, dt, out, err = run(binary, args, d, kill_after)
            errs = err.decode(errors="replace")
            by_sub[sub] += 1
            key = "timeout" if rc is None else f"exit {rc}"
            counts[key] += 1
            if dt > slowest[0]:
                slowest = (dt, args)
            if "panicked" in errs or (rc is not None and rc not in (0, 1, 2, 130, 143)):
                counts["panic"] += 1
                problems.append(("panic", args, errs[-300:]))
            if rc is None or dt > LIMIT:
                counts["over 30 s"] += 1
                problems.append(("over 30 s", args, f"{dt:.1f} s"))
            temps, new = left_files(d, before)
            if temps:
                counts["temporaries left"] += 1
                problems.append(("temporaries left", args, temps))
            if sub == "study" and args[1] == "run":
                # A study keeps the jobs it completed (each one all or none, with its
                # entry), so that a rerun does only the rest: a job folder without its
                # manifest is what must not be left.
                new = [f for f in new if "/jobs/" in f and not os.path.exists(
                    os.path.join(os.path.dirname(f), "manifest.json"))]
            if rc not in (0, None) and new:
                counts["files left after a failure"] += 1
                problems.append(("files left after a failure", args, new))
            if kinds(paths) != k0 or os.stat("/dev/null").st_mode != null0:
                counts["special files replaced"] += 1
                problems.append(("special file replaced", args, (k0, kinds(paths))))
            if kill_after is not None:
                counts["interrupted"] += 1
        finally:
            shutil.rmtree(d, ignore_errors=True)
    total = time.time() - t_all
    print(f"{a.cases} cases (seed {a.seed}) in {total:.0f} s; by subcommand: "
          + ", ".join(f"{k} {v}" for k, v in sorted(by_sub.items())))
    print(f"{'outcome':32} count")
    for k in ["exit 0", "exit 1", "exit 2", "exit 130", "exit 143", "timeout", "interrupted",
              "panic", "over 30 s", "temporaries left", "files left after a failure",
              "special files replaced"]:
        print(f"{k:32} {counts.get(k, 0)}")
    others = {k: v for k, v in counts.items() if k.startswith("exit ") and k not in
              ("exit 0", "exit 1", "exit 2", "exit 130", "exit 143")}
    for k, v in others.items():
        print(f"{k:32} {v}")
    print(f"slowest case: {slowest[0]:.2f} s: {' '.join(slowest[1] or [])[:160]}")
    for kind, args, detail in problems[:20]:
        print(f"PROBLEM {kind}: {args}: {detail}")
    ok_sets = True
    if a.table:
        table(binary)
        ok_sets = interrupted_sets(binary, 200, rng)
    sys.exit(1 if problems or not ok_sets else 0)


if __name__ == "__main__":
    main()
