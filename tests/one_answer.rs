//! One answer, whichever way it is asked: the library and the command line, `solve` and
//! the sweep, a target and its mirror image.

mod common;

use std::f64::consts::TAU;
use std::process::Command;

use common::Rng;
use regionmap::io;
use regionmap::model::Arm;
use regionmap::modes::Region;
use regionmap::pipeline::{Problem, Silent};
use regionmap::status::PointStatus;
use regionmap::sweep;

fn cli(args: &[String]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_regionmap"))
        .args(args)
        .output()
        .expect("binary runs")
}

fn json(out: &std::process::Output) -> serde_json::Value {
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&out.stderr)))
}

/// A random arm within the validation rules, a random start and a target up to 4 rad
/// away, for each `l`.
fn random_case(rng: &mut Rng, l: f64) -> (Arm, [f64; 2], [f64; 2]) {
    let arm = Arm::new(
        rng.uniform(0.0, 1.0),
        rng.uniform(0.3, 1.0),
        l,
        rng.uniform(0.5, 3.0),
    )
    .unwrap();
    let start = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
    let target = [
        start[0] + rng.uniform(-4.0, 4.0),
        start[1] + rng.uniform(-4.0, 4.0),
    ];
    (arm, start, target)
}

#[test]
fn library_and_command_line_give_identical_json_at_200_random_targets() {
    let mut rng = Rng::new(2026);
    let mut solved = 0;
    for k in 0..200 {
        let l = [0.0, 0.2, 0.5][k % 3];
        let (arm, start, target) = random_case(&mut rng, l);
        let problem = Problem::builder().arm(arm).start(start).build().unwrap();
        let answer = problem.solve(target);
        // Display prints the shortest representation that reads back to the same f64.
        let args: Vec<String> = [
            "solve".to_string(),
            "--json".into(),
            format!("--target={},{}", target[0], target[1]),
            format!("--from={},{}", start[0], start[1]),
            format!("--l={}", arm.l()),
            format!("--i1={}", arm.i1()),
            format!("--i2={}", arm.i2()),
            format!("--m1-max={}", arm.m1_max()),
        ]
        .into();
        let out = cli(&args);
        let library = match answer {
            Ok(t) => io::answer_json(&problem, &t),
            Err(e) => {
                // Where the regions cannot be built (branches that close a sector), both
                // say so, with the same reason.
                let err = String::from_utf8_lossy(&out.stderr);
                assert_eq!(out.status.code(), Some(1), "case {k}: {err}");
                assert!(err.contains(&e.to_string()), "case {k}: {err} vs {e}");
                continue;
            }
        };
        assert_eq!(library, json(&out), "case {k}: {args:?}");
        solved += usize::from(
            serde_json::from_value::<PointStatus>(library["status"].clone()).unwrap()
                == PointStatus::Ok,
        );
    }
    assert!(solved >= 190, "only {solved} of 200 solved");
}

/// `solve` at grid point `k` of `sweep` (of `problem`, arm `l`) gives the point's answer.
fn assert_solve_gives_the_row(
    problem: &Problem,
    sweep: &regionmap::sweep::Sweep,
    k: usize,
    l: f64,
) {
    let p = &sweep.points[k];
    let t = problem.solve(p.phi).unwrap();
    assert_eq!(
        Some(&t.answer),
        p.answer.as_ref(),
        "l {l}, point {k} at {:?}",
        p.phi
    );
}

#[test]
fn solve_equals_the_sweep_at_grid_points() {
    for (l, start, grid, extent) in [
        (0.5, [0.0, 0.0], 21, 2.0 * std::f64::consts::PI),
        (0.35, [0.4, -0.3], 16, 4.0),
    ] {
        let arm = Arm::paper().with_l(l).unwrap();
        let problem = Problem::builder()
            .arm(arm)
            .start(start)
            .grid(grid)
            .extent(extent)
            .build()
            .unwrap();
        let ms = problem.sweep(&Silent).unwrap();
        let mut rng = Rng::new(5);
        for _ in 0..60 {
            let k = (rng.next_u64() % ms.sweep.points.len() as u64) as usize;
            assert_solve_gives_the_row(&problem, &ms.sweep, k, l);
        }
    }
}

/// Where a sheet chain (a mode of the other kind carried toward Φ0) gave the sweep's
/// answer, `solve` follows the same chain: equal answers at every such node, on the
/// problem's map (the corners at l = 0.5) and on local maps (l = 0.6 over a box of
/// half-width 8, where most such nodes lie inside).
#[test]
fn solve_equals_the_sweep_where_a_sheet_chain_gave_the_answer() {
    for (l, grid, extent, least_local) in [(0.5, 21, std::f64::consts::TAU, 0), (0.6, 61, 8.0, 20)]
    {
        let arm = Arm::paper().with_l(l).unwrap();
        let problem = Problem::builder()
            .arm(arm)
            .grid(grid)
            .extent(extent)
            .build()
            .unwrap();
        let ms = problem.sweep(&Silent).unwrap();
        let sw = &ms.sweep;
        assert!(
            !sw.from_sheets.is_empty(),
            "l {l}: no answer from a sheet chain"
        );
        let mut local = 0;
        for &k in &sw.from_sheets {
            local += usize::from(problem.local_extent(sw.points[k].phi).is_some());
            assert_solve_gives_the_row(&problem, sw, k, l);
        }
        assert!(local >= least_local, "l {l}: {local} on local maps");
    }
}

/// Where a branch of the local boundary comes back into its box, `solve` continues the
/// branches to a larger box until none does: its answers there equal the sweep's (over
/// the whole map) at grid nodes whose local boxes have such a branch.
#[test]
fn solve_on_a_grown_local_map_equals_the_sweep() {
    use regionmap::boundary::{self, TraceOptions};
    let arm = Arm::paper().with_l(0.5).unwrap();
    let problem = Problem::builder().arm(arm).build().unwrap();
    let ms = problem.sweep(&Silent).unwrap();
    let e = problem.options().extent;
    let mut checked = 0;
    for p in ms.sweep.points.iter().step_by(7) {
        // The local box of `solve`.
        let Some(r) = problem.local_extent(p.phi).filter(|_| p.answer.is_some()) else {
            continue;
        };
        let opts = TraceOptions {
            extent: r,
            ..TraceOptions::default()
        };
        let b = boundary::trace(&arm, [0.0, 0.0], &opts);
        if !b
            .branches
            .iter()
            .any(|br| boundary::returns_into(&arm, [0.0, 0.0], br, r, e, &opts))
        {
            continue;
        }
        let t = problem.solve(p.phi).unwrap();
        assert_eq!(Some(&t.answer), p.answer.as_ref(), "at {:?}", p.phi);
        checked += 1;
        if checked == 16 {
            break;
        }
    }
    assert_eq!(checked, 16, "nodes with a returning local branch");
}

/// The optimum of `solve --optimal` equals the optimal sweep's at grid points: a few
/// spread over the grid, every node whose three-switch answer the lateral repair changed
/// (its analysis is of the final answer, its children's of the tree value), every child
/// of one, and every point whose search ended short with a bunch of switchings read.
#[test]
fn solve_optimal_equals_the_optimal_sweep_at_grid_points() {
    let arm = Arm::paper().with_l(0.5).unwrap();
    let problem = Problem::builder().arm(arm).grid(21).build().unwrap();
    let ms = problem.sweep_optimal(&Silent).unwrap();
    let sw = &ms.sweep;
    let regions: Vec<_> = sw.points.iter().map(|p| p.region).collect();
    let parents = sweep::parents(&sw.lattice, &regions);
    let repaired: Vec<usize> = sw.tree_values.keys().copied().collect();
    assert!(
        repaired.len() >= 5,
        "the repair changed {} nodes",
        repaired.len()
    );
    let mut picks = vec![1, 30, 100, 170, 250, 330, 400];
    picks.extend(&repaired);
    picks.extend((0..parents.len()).filter(|&k| parents[k].is_some_and(|p| repaired.contains(&p))));
    // Every point that ends short with a bunch read (what the bunch approaches, e.g. an
    // arc of order 2).
    let read: Vec<usize> = (0..sw.points.len())
        .filter(|&k| {
            sw.points[k]
                .optimal
                .as_ref()
                .and_then(|a| a.optimum.as_ref().ok())
                .is_some_and(|o| o.bunch.is_some())
        })
        .collect();
    assert!(!read.is_empty(), "no bunch read on the grid");
    picks.extend(&read);
    picks.sort_unstable();
    picks.dedup();
    for k in picks {
        assert_solve_optimal_gives_the_point(&problem, sw, k);
    }
}

/// `solve --optimal` at grid point `k` of the optimal sweep `sw` (of `problem`) gives the
/// point's optimum: T, switchings, statuses, bunch, note and the extremals found.
fn assert_solve_optimal_gives_the_point(problem: &Problem, sw: &sweep::Sweep, k: usize) {
    let p = &sw.points[k];
    let t = problem.solve_optimal(p.phi).unwrap();
    let (Some(a), Some(b)) = (t.analysis.as_ref(), p.optimal.as_ref()) else {
        assert!(t.analysis.is_none() && p.optimal.is_none(), "point {k}");
        return;
    };
    let (oa, ob) = (a.optimum.as_ref().unwrap(), b.optimum.as_ref().unwrap());
    assert_eq!(oa.t_final, ob.t_final, "point {k}");
    assert_eq!(oa.switch_counts(), ob.switch_counts());
    assert_eq!(oa.first_sign(), ob.first_sign());
    assert_eq!(oa.certificate.status, ob.certificate.status);
    assert_eq!(
        a.pmp.as_ref().map(|c| c.status),
        b.pmp.as_ref().map(|c| c.status)
    );
    assert_eq!(oa.second_order.status, ob.second_order.status);
    assert_eq!(oa.short, ob.short);
    assert_eq!(oa.bunch, ob.bunch, "point {k}");
    assert_eq!(oa.note, ob.note, "point {k}");
    assert_eq!(a.extremals_found, b.extremals_found);
    assert!(a.extremals_found >= usize::from(oa.certificate.status.is_certified()));
}

/// At l = 0.6 (31×31) the chain runs on a slower structure along a diagonal of nodes and
/// over a band of the right edge, and with two repair passes the optimal sweep's second carries
/// the faster optimum on from the neighbours its first repair changed: `solve --optimal`
/// gives the same there (it runs the first repair at the target's neighbours), and at
/// nodes next to them whose optimum neither pass changed.
#[test]
fn solve_optimal_equals_the_optimal_sweep_where_the_second_repair_changed_it() {
    let arm = Arm::paper().with_l(0.6).unwrap();
    let problem = Problem::builder()
        .arm(arm)
        .grid(31)
        .repair_passes(2)
        .build()
        .unwrap();
    let ms = problem.sweep_optimal(&Silent).unwrap();
    let sw = &ms.sweep;
    // Nodes (i, j) at (i, j)·2π/15 (doubled lattice coordinates 2i, 2j).
    for (i, j) in [
        (10, 9),
        (12, 3),
        (13, 4),
        (7, 5),
        (13, 12),
        (11, 10),
        (12, 2),
    ] {
        let k = sw
            .lattice
            .index(sweep::Node { a: 2 * i, b: 2 * j })
            .unwrap();
        assert_solve_optimal_gives_the_point(&problem, sw, k);
    }
}

#[test]
fn an_odd_grid_has_the_start_at_its_centre_and_nowhere_else() {
    let d = tempfile::tempdir().unwrap();
    let csv = d.path().join("g61.csv");
    let o = Command::new(env!("CARGO_BIN_EXE_regionmap"))
        .args([
            "sweep",
            "--grid",
            "61",
            "--csv",
            csv.to_str().unwrap(),
            "--no-progress",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (mut starts, mut short) = (Vec::new(), Vec::new());
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let region: Region = f[col("region")].parse().unwrap();
        let phi: [f64; 2] = [f[0].parse().unwrap(), f[1].parse().unwrap()];
        if region == Region::Start {
            starts.push(phi);
        } else if f[col("T")].parse::<f64>().unwrap() < 1e-3 {
            short.push(phi);
        }
    }
    assert_eq!(starts, vec![[0.0, 0.0]]);
    assert!(starts[0][0].to_bits() == 0 && starts[0][1].to_bits() == 0);
    assert!(short.is_empty(), "{short:?}");
}

#[test]
fn the_sweep_is_centrally_symmetric_about_the_start() {
    // (φ, M) → (−φ, −M) maps solutions to solutions; with φ1⁰ = φ2⁰ it is the central
    // symmetry about the start (NOTES), and the lattice and its tree are symmetric too.
    // From the origin the mirror is exact in binary64, and so is the answer: every mode
    // tried, in the same place, with the same times or the same failure.
    for (l, start, grid, extent) in [
        (0.5, [0.0, 0.0], 15, 5.0),
        (0.6, [0.0, 0.0], 31, TAU),
        (0.3, [0.7, 0.7], 15, 5.0),
    ] {
        let arm = Arm::paper().with_l(l).unwrap();
        // Every node solved (not half of them mirrored, which would make this a tautology).
        let problem = Problem::builder()
            .arm(arm)
            .start(start)
            .grid(grid)
            .extent(extent)
            .mirror(false)
            .build()
            .unwrap();
        let ms = problem.sweep(&Silent).unwrap();
        let pts = &ms.sweep.points;
        let n = pts.len();
        for k in 0..n {
            let (p, q) = (&pts[k], &pts[n - 1 - k]);
            let off = |x: &[f64; 2]| [x[0] - start[0], x[1] - start[1]];
            if start == [0.0, 0.0] {
                assert_eq!(p.phi[0], -q.phi[0]);
                assert_eq!(p.phi[1], -q.phi[1]);
            } else {
                assert!((off(&p.phi)[0] + off(&q.phi)[0]).abs() < 1e-15);
            }
            assert_eq!(p.region.map(|r| r.mirrored()), q.region, "{:?}", p.phi);
            let (a, b) = (p.answer.as_ref().unwrap(), q.answer.as_ref().unwrap());
            if start == [0.0, 0.0] && p.region != Some(Region::Start) {
                assert_mirrored_answers(a, b, l, p.phi);
            }
            match (a.best(), b.best()) {
                (Some(sa), Some(sb)) => {
                    assert!(
                        (sa.times.t_final - sb.times.t_final).abs() < 1e-9,
                        "l {l} {:?}: {} vs {}",
                        p.phi,
                        sa.times.t_final,
                        sb.times.t_final
                    );
                }
                (None, None) => {}
                _ => panic!("l {l} {:?}: solved on one side only", p.phi),
            }
        }
    }
}

/// `b` is the mirror image of `a` bit for bit: each candidate of `b` is `a`'s of the
/// mirrored mode, with the same times and residual, or the same failure; the same best.
fn assert_mirrored_answers(
    a: &regionmap::three_switch::Answer,
    b: &regionmap::three_switch::Answer,
    l: f64,
    phi: [f64; 2],
) {
    assert_eq!(a.best, b.best, "l {l} {phi:?}: best");
    assert_eq!(a.status(), b.status(), "l {l} {phi:?}: status");
    assert_eq!(a.candidates.len(), b.candidates.len(), "l {l} {phi:?}");
    for (ca, cb) in a.candidates.iter().zip(&b.candidates) {
        assert_eq!(
            ca.mode.mirrored(),
            cb.mode,
            "l {l} {phi:?}: order of the modes"
        );
        match (&ca.outcome, &cb.outcome) {
            (Ok(sa), Ok(sb)) => {
                assert_eq!(sa.times, sb.times, "l {l} {phi:?}: {}", ca.mode);
                assert_eq!(sa.residual, sb.residual, "l {l} {phi:?}: {}", ca.mode);
            }
            (Err(fa), Err(fb)) => assert_eq!(fa, fb, "l {l} {phi:?}: {}", ca.mode),
            _ => panic!("l {l} {phi:?}: {} solved on one side only", ca.mode),
        }
    }
}

/// The optimal sweep from the origin is its own mirror image, column by column of its
/// CSV: at `l = 0.6` near the mass matrix's bound the searches of mirrored targets once
/// parted (a certified 3.153574 at (−2π, −3.770), an uncertified 2.865147 at its mirror),
/// because the order of neighbours and of the modes, and a few finite differences, were
/// not mirrored.
#[test]
fn the_optimal_sweep_is_its_own_mirror_image() {
    let arm = Arm::paper().with_l(0.6).unwrap();
    // Every node solved and analysed (not half of them mirrored).
    let problem = Problem::builder()
        .arm(arm)
        .grid(31)
        .mirror(false)
        .build()
        .unwrap();
    let ms = problem.sweep_optimal(&Silent).unwrap();
    let csv = String::from_utf8(io::csv::grid_csv(&ms.sweep, None)).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|r| r.split(',').collect()).collect();
    let n = rows.len();
    assert_eq!(n, 961);
    let flip_signs = |s: &str| s.replace('+', "p").replace('-', "+").replace('p', "-");
    let mut optima = 0;
    for k in 0..n {
        let (p, q) = (&rows[k], &rows[n - 1 - k]);
        for (c, name) in header.iter().enumerate() {
            let mirrored = match *name {
                "phi1_T" | "phi2_T" => {
                    let (x, y) = (p[c].parse::<f64>().unwrap(), q[c].parse::<f64>().unwrap());
                    assert_eq!(x, -y, "row {k}: {name}");
                    continue;
                }
                "region" => p[c].parse::<Region>().unwrap().mirrored().to_string(),
                "alpha" | "beta" if !p[c].is_empty() => {
                    (1 - p[c].parse::<u8>().unwrap()).to_string()
                }
                "T_opt_structure" => flip_signs(p[c]),
                _ => p[c].to_string(),
            };
            assert_eq!(mirrored, q[c], "row {k} ({}, {}): {name}", p[0], p[1]);
        }
        optima += usize::from(!p[header.iter().position(|h| *h == "T_opt").unwrap()].is_empty());
    }
    // Not vacuous: most targets have an optimum to compare.
    assert!(optima > 9 * n / 10, "{optima} optima");
}

#[test]
fn mirroring_half_the_grid_changes_nothing() {
    // From the origin a map solves the nodes of orientation 1 and mirrors the others
    // (`Options::mirror`). Against every node solved and analysed: the same points, tree
    // values and sheet offers, compared by their `Debug` text (every field, the sign of
    // a zero and the notes' numbers included). l = 0.5 and 0.2 have singular arcs and
    // order-2 bunches (notes with torques), l = 0.6 failures and unsolved targets; the
    // even grid has no node at the start (its first ring are roots, mirrored in pairs).
    for (l, grid) in [(0.5, 31), (0.2, 31), (0.6, 15), (0.5, 20)] {
        let arm = Arm::paper().with_l(l).unwrap();
        let sweep = |mirror: bool| {
            let p = Problem::builder()
                .arm(arm)
                .grid(grid)
                .mirror(mirror)
                .build()
                .unwrap();
            p.sweep_optimal(&Silent).unwrap().sweep
        };
        let (half, all) = (sweep(true), sweep(false));
        assert!(half.mirrored && !all.mirrored, "l {l}");
        for (k, (h, a)) in half.points.iter().zip(&all.points).enumerate() {
            assert_eq!(format!("{h:?}"), format!("{a:?}"), "l {l}, point {k}");
        }
        assert_eq!(
            format!("{:?}", half.tree_values),
            format!("{:?}", all.tree_values)
        );
        assert_eq!(half.from_sheets, all.from_sheets, "l {l}");
        // Not vacuous: notes that write torques, on both sides of the mirror.
        let notes = half
            .points
            .iter()
            .filter_map(|p| p.optimal.as_ref()?.optimum.as_ref().ok()?.note.as_ref())
            .filter(|n| n.contains("torque"))
            .count();
        assert!(
            l == 0.6 || grid == 20 || notes >= 10,
            "l {l}: {notes} notes with torques"
        );
    }
}

/// The optimal sweep and `solve --optimal` at `targets` in a pool of `threads` threads:
/// the `Debug` text of every point, of the tree values and of every answer, and the
/// most switchings of an optimum among them.
fn optimal_on_threads(
    threads: usize,
    problem: &Problem,
    targets: &[[f64; 2]],
) -> (Vec<String>, usize) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let sw = problem.sweep_optimal(&Silent).unwrap().sweep;
        let answers: Vec<_> = targets
            .iter()
            .map(|&t| problem.solve_optimal(t).unwrap())
            .collect();
        let mut text: Vec<String> = sw.points.iter().map(|p| format!("{p:?}")).collect();
        text.push(format!("{:?}", sw.tree_values));
        text.extend(answers.iter().map(|a| format!("{a:?}")));
        let analyses = sw
            .points
            .iter()
            .filter_map(|p| p.optimal.as_deref())
            .chain(answers.iter().filter_map(|a| a.analysis.as_ref()));
        let most = analyses
            .filter_map(|a| a.optimum.as_ref().ok())
            .map(|o| o.switch_counts().iter().sum::<usize>())
            .max()
            .unwrap_or(0);
        (text, most)
    })
}

#[test]
fn the_optimal_answers_do_not_depend_on_the_thread_count() {
    // Every field of every point (its `Debug` text: the sign of a zero and the notes'
    // numbers included) on 1, 2 and 3 threads: the map's branches, the sweep's tree, the
    // analyses and the reduced Hessian's shifted Jacobians all run in parallel, each
    // integration on the step budget its sequential order gives it.
    let arm = Arm::paper().with_l(0.5).unwrap();
    let problem = Problem::builder().arm(arm).grid(21).build().unwrap();
    // Off the grid: the paper's target, and two where the optimum is a relay on an arc
    // of order 2 of M2 (11 and 54 switchings on this 21×21 lattice).
    let targets = [[1.0, 2.0], [-1.884956, -5.026548], [-5.864306, -2.722714]];
    let (one, most) = optimal_on_threads(1, &problem, &targets);
    // Not vacuous: relays of many switchings, whose shifted Jacobians run in parallel.
    assert!(most >= 50, "at most {most} switchings");
    for threads in [2, 3] {
        let (other, _) = optimal_on_threads(threads, &problem, &targets);
        assert_eq!(one.len(), other.len());
        for (k, (a, b)) in one.iter().zip(&other).enumerate() {
            assert_eq!(a, b, "{threads} threads, item {k}");
        }
    }
}
