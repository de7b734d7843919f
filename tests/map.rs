//! Φ0(l) by the semi-inverse method, classification and the grid sweep.

mod common;

use common::Rng;
use regionmap::boundary::{self, BranchEnd, TraceOptions};
use regionmap::integrate::{self, Tolerance};
use regionmap::linear;
use regionmap::model::{Arm, Endpoints};
use regionmap::modes::{Mode, OneSwitch, OneSwitchMode, Region, SwitchTimes};
use regionmap::pipeline::{Problem, Silent};
use regionmap::region::RegionMap;

fn dist_to_polyline(p: [f64; 2], pts: &[[f64; 2]]) -> f64 {
    pts.windows(2)
        .map(|w| {
            let (a, b) = (w[0], w[1]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len2 = dx * dx + dy * dy;
            let t = if len2 > 0.0 {
                (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
        })
        .fold(f64::INFINITY, f64::min)
}

/// The l = 0 line of branch (α, β) through the start, written out from section 2 with
/// erratum 2: ψ = ±M1⁰ I2 Δφ2, i.e. J1 φ1 = I2 (s M1⁰ − 1) Δφ2 with s = +1 when α = β.
/// Returns the distance of `p` (displacement) from it, and whether the signs match.
fn off_line(arm: &Arm, mode: OneSwitchMode, d: [f64; 2]) -> f64 {
    let s = if mode.alpha == mode.beta { 1.0 } else { -1.0 };
    let (a, b) = (arm.j1(), -arm.i2() * (s * arm.m1_max() - 1.0));
    (a * d[0] + b * d[1]).abs() / a.hypot(b)
}

#[test]
fn l0_boundary_points_lie_on_the_lines_of_section_2() {
    for m1_max in [0.5, 1.0, 2.0] {
        let arm = Arm::new(1.0 / 3.0, 1.0 / 3.0, 0.0, m1_max).unwrap();
        let b = boundary::trace(&arm, [0.0, 0.0], &TraceOptions::default());
        for br in &b.branches {
            assert_eq!(br.end, BranchEnd::Edge, "{:?}", br.mode);
            assert!(br.points.len() > 100);
            for p in &br.points {
                assert!(
                    off_line(&arm, br.mode, p.phi) < 1e-9,
                    "{:?} M1max {m1_max}: {:?}",
                    br.mode,
                    p.phi
                );
                // Signs: Δφ2 has the sign of M2's first arc, ψ that of M1's.
                if p.t_final > 0.0 {
                    assert_eq!(p.phi[1] < 0.0, br.mode.beta == 1);
                    assert_eq!(linear::psi(&arm, p.phi) < 0.0, br.mode.alpha == 1);
                    assert!(
                        (p.t_solved - p.t_fixed).abs() < 1e-9,
                        "t1 = t2 = T/2 at l = 0"
                    );
                }
            }
        }
    }
}

#[test]
fn notes_boundary_point_at_l_0_2() {
    // NOTES: l = 0.2, mode (0,0), t2 = 1.0: t1 = 0.928300, T = 1.856600, end (0.482329, 2.563063).
    let p = boundary::solve_point(
        &Arm::paper(),
        [0.0, 0.0],
        OneSwitchMode { alpha: 0, beta: 0 },
        1.0,
        1.0,
        &TraceOptions::default(),
    )
    .unwrap();
    assert!((p.t_solved - 0.928300).abs() < 1e-6);
    assert!((p.t_final - 1.856600).abs() < 1e-6);
    assert!(
        (p.phi[0] - 0.482329).abs() < 1e-6 && (p.phi[1] - 2.563063).abs() < 1e-6,
        "{:?}",
        p.phi
    );
    assert!(p.residual <= 1e-10);
}

/// The end state under `u` by the reference integrator, arc by arc.
fn reference_end(arm: &Arm, u: &regionmap::control::Relay) -> [f64; 4] {
    u.arcs().iter().fold([0.0; 4], |x, a| {
        common::reference_piece(arm, x, a.t0, a.t1, &|_| a.m)
    })
}

#[test]
fn traced_points_are_roots_found_afresh_and_rest_to_rest_by_an_independent_integrator() {
    // The continuation's predictor only chooses where the corrector starts: every point
    // must be the root that a solve from a distant guess, at a 10× tighter tolerance,
    // finds on the same t2 (where the branch crosses t2 = const transversally), and
    // the DOP853 of another crate must bring the arm to rest there.
    let arm = Arm::paper().with_l(0.5).unwrap();
    let opts = TraceOptions::default();
    let tight = TraceOptions {
        tol: Tolerance::uniform(1e-13),
        ..opts
    };
    let b = boundary::trace(&arm, [0.0, 0.0], &opts);
    let mut resolved = 0;
    for br in &b.branches {
        let n = br.points.len();
        for k in (2..n - 1).step_by(20) {
            let (a, p, c) = (br.points[k - 1], br.points[k], br.points[k + 1]);
            let u = br
                .mode
                .relay(&arm, p.t_solved, p.t_fixed, p.t_final)
                .unwrap();
            let x = reference_end(&arm, &u);
            assert!(
                x[1].abs() < 1e-9 && x[3].abs() < 1e-9,
                "{:?} point {k}: velocities {:?}",
                br.mode,
                [x[1], x[3]]
            );
            assert!(
                (x[0] - p.phi[0]).abs() < 1e-9 && (x[2] - p.phi[1]).abs() < 1e-9,
                "{:?} point {k}: end {:?} vs {:?}",
                br.mode,
                [x[0], x[2]],
                p.phi
            );
            let (d1, d2) = (c.t_solved - a.t_solved, c.t_fixed - a.t_fixed);
            if d2.abs() < 0.5 * d1.hypot(d2) {
                continue; // near a fold of t2: t2 = const is no transversal line
            }
            let q = boundary::solve_point(
                &arm,
                [0.0, 0.0],
                br.mode,
                p.t_fixed,
                p.t_solved + 0.01,
                &tight,
            )
            .unwrap();
            assert!(
                (q.t_solved - p.t_solved).abs() < 1e-9,
                "{:?} point {k}: t1 {} afresh vs {} traced",
                br.mode,
                q.t_solved,
                p.t_solved
            );
            resolved += 1;
        }
    }
    assert!(resolved >= 60, "only {resolved} points re-solved");
}

/// Where a branch traced over a small box comes back into it, `boundary::close` grows the
/// box until none does: the regions of every point 0.2 or more inside the small box are
/// then those of the map over the whole box (at l = 0.5 the branches fold back at
/// distances 2.35 → 2.25, 5.14 → 4.43 and 5.37 → 5.05).
#[test]
fn a_closed_local_boundary_classifies_its_box_as_the_whole_map() {
    let arm = Arm::paper().with_l(0.5).unwrap();
    let whole_opts = TraceOptions::default();
    let e = whole_opts.extent;
    let whole = RegionMap::trace(&arm, [0.0, 0.0], &whole_opts).unwrap();
    let (mut grown, mut differ_unclosed) = (0, 0);
    for r in [2.3, 4.6, 4.8, 5.0, 5.1, 5.2, 5.3] {
        let opts = TraceOptions {
            extent: r,
            ..whole_opts
        };
        let b = boundary::trace(&arm, [0.0, 0.0], &opts);
        let back = b
            .branches
            .iter()
            .any(|br| boundary::returns_into(&arm, [0.0, 0.0], br, r, e, &opts));
        assert!(back, "r = {r}: a branch comes back");
        let unclosed = RegionMap::new(b.clone()).unwrap();
        let closed = boundary::close(&arm, b, e, &whole_opts);
        assert!(closed.extent > r);
        grown += usize::from(closed.extent < e);
        let map = RegionMap::new(closed).unwrap();
        let n = ((r - 0.2) / 0.05).floor() as i32;
        let mut differs = false;
        for i in -n..=n {
            for j in -n..=n {
                let p = [0.05 * i as f64, 0.05 * j as f64];
                assert_eq!(
                    map.classify(p, 1e-9),
                    whole.classify(p, 1e-9),
                    "r = {r}, {p:?}"
                );
                differs |= unclosed.classify(p, 1e-9) != whole.classify(p, 1e-9);
            }
        }
        differ_unclosed += usize::from(differs);
    }
    // Growing stops short of the whole box in most cases, and is needed in some.
    assert!(grown >= 4, "grown boxes smaller than the whole: {grown}");
    assert!(
        differ_unclosed >= 2,
        "the small maps that differ: {differ_unclosed}"
    );
}

#[test]
fn traced_points_are_rest_to_rest_and_closely_spaced() {
    let arm = Arm::paper().with_l(0.5).unwrap();
    let opts = TraceOptions::default();
    let b = boundary::trace(&arm, [0.0, 0.0], &opts);
    for br in &b.branches {
        assert_eq!(br.end, BranchEnd::Edge, "{:?}", br.mode);
        for w in br.points.windows(2) {
            let d = (w[1].phi[0] - w[0].phi[0]).hypot(w[1].phi[1] - w[0].phi[1]);
            assert!(d <= opts.max_spacing, "spacing {d}");
        }
        let last = br.points.last().unwrap().phi;
        assert!(
            (last[0].abs().max(last[1].abs()) - opts.extent).abs() < 1e-6,
            "{last:?} not on the edge"
        );
        // Re-simulate every 25th point independently of the tracer.
        for p in br.points.iter().skip(1).step_by(25) {
            let u = br
                .mode
                .relay(&arm, p.t_solved, p.t_fixed, p.t_final)
                .unwrap();
            let x = integrate::final_state(&arm, [0.0; 4], &u, Tolerance::uniform(1e-13)).unwrap();
            assert!(x[1].abs() < 1e-10 && x[3].abs() < 1e-10, "{:?}", x);
            assert!((x[0] - p.phi[0]).abs() < 1e-9 && (x[2] - p.phi[1]).abs() < 1e-9);
            assert_eq!(p.t_final, 2.0 * p.t_solved, "momentum law T = 2 t1");
        }
    }
}

/// From a start φ1⁰ = φ2⁰ ≠ 0 all four branches are traced: each is the mirror image of
/// its mirrored mode's (NOTES' central symmetry), to the tracing's accuracy.
#[test]
fn branches_are_centrally_symmetric() {
    for (l, s) in [(0.2, 0.7), (0.5, -1.3)] {
        let arm = Arm::paper().with_l(l).unwrap();
        assert!(!boundary::mirror_is_exact([s, s]));
        let b = boundary::trace(&arm, [s, s], &TraceOptions::default());
        for br in &b.branches {
            let mirror: Vec<[f64; 2]> = b
                .branch(br.mode.mirrored())
                .points
                .iter()
                .map(|p| [2.0 * s - p.phi[0], 2.0 * s - p.phi[1]])
                .collect();
            for p in &br.points {
                assert!(
                    dist_to_polyline(p.phi, &mirror) < 1e-9,
                    "l {l} {:?}",
                    br.mode
                );
            }
        }
    }
}

/// From (0, 0) `trace` takes two branches as the mirror images of the others; tracing
/// every mode for itself gives the same branches bit for bit, over boxes where branches
/// fail too (a failure is traced, not mirrored), and so does extending a smaller trace.
#[test]
fn mirrored_branches_from_the_origin_are_the_traced_ones_bit_for_bit() {
    let mut rng = Rng::new(11);
    let mut arms = vec![Arm::paper(), Arm::paper().with_l(0.5).unwrap()];
    for _ in 0..4 {
        let i2 = rng.uniform(0.1, 2.0);
        let i1 = rng.uniform(0.0, 2.0);
        let l = rng.uniform(0.0, 0.95) * ((i1 + 1.0) * i2).sqrt();
        arms.push(Arm::new(i1, i2, l, rng.uniform(0.2, 4.0)).unwrap());
    }
    let mut failed = 0;
    for arm in &arms {
        for extent in [1.5, 2.0 * std::f64::consts::PI, 12.0] {
            let opts = TraceOptions {
                extent,
                ..TraceOptions::default()
            };
            let each: Vec<_> = OneSwitchMode::all()
                .iter()
                .map(|&m| boundary::trace_branch(arm, [0.0, 0.0], m, &opts))
                .collect();
            failed += each.iter().filter(|b| b.end != BranchEnd::Edge).count();
            let b = boundary::trace(arm, [0.0, 0.0], &opts);
            assert_eq!(b.branches, each, "{arm:?}, extent {extent}");
            let half = TraceOptions {
                extent: 0.5 * extent,
                ..opts
            };
            let small = boundary::trace(arm, [0.0, 0.0], &half);
            assert_eq!(boundary::extend(arm, &small, &opts).branches, each);
        }
    }
    assert!(
        failed > 0,
        "no failed branch: the fallback is not exercised"
    );
}

#[test]
fn small_l_boundary_is_near_the_l0_lines() {
    let arm = Arm::paper().with_l(1e-4).unwrap();
    let b = boundary::trace(&arm, [0.0, 0.0], &TraceOptions::default());
    for br in &b.branches {
        let worst = br
            .points
            .iter()
            .map(|p| off_line(&arm, br.mode, p.phi))
            .fold(0.0, f64::max);
        assert!(worst < 1e-3, "{:?}: {worst}", br.mode);
        assert!(worst > 0.0);
    }
}

#[test]
fn classification_equals_the_closed_form_at_l0() {
    let mut rng = Rng::new(11);
    for m1_max in [0.5, 1.0, 2.0] {
        let arm = Arm::new(0.2, 0.45, 0.0, m1_max).unwrap();
        let start = [0.3, -0.2];
        let opts = TraceOptions {
            extent: 2.0 * std::f64::consts::PI,
            ..Default::default()
        };
        let map = RegionMap::trace(&arm, start, &opts).unwrap();
        let mut checked = 0;
        while checked < 400 {
            // The box is centred on the start.
            let t = [
                start[0] + rng.uniform(-6.2, 6.2),
                start[1] + rng.uniform(-6.2, 6.2),
            ];
            let d = [t[0] - start[0], t[1] - start[1]];
            if OneSwitchMode::all()
                .iter()
                .any(|&m| off_line(&arm, m, d) < 1e-6)
            {
                continue;
            }
            assert_eq!(
                map.classify(t, 1e-9),
                Some(linear::region(&arm, d)),
                "{t:?}, M1max {m1_max}"
            );
            checked += 1;
        }
        // On a line: Φ0, with the branch's signs.
        let on = [
            start[0] + 1.0,
            start[1] - arm.j1() / (arm.i2() * (m1_max + 1.0)),
        ];
        assert_eq!(
            map.classify(on, 1e-9),
            Some(Region::Phi0 { alpha: 0, beta: 1 })
        );
        assert_eq!(map.classify(start, 1e-9), Some(Region::Start));
    }
}

fn grid_csv(threads: usize, arm: &Arm, n: usize) -> Vec<u8> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let problem = Problem::builder().arm(*arm).grid(n).build().unwrap();
        let ms = problem.sweep(&Silent).unwrap();
        let mut out = regionmap::io::grid_csv(&ms.sweep, None);
        out.extend(regionmap::io::boundary_csv(&ms.map.boundary, None));
        out
    })
}

#[test]
fn thread_count_does_not_change_the_csv() {
    let arm = Arm::paper().with_l(0.5).unwrap();
    let one = grid_csv(1, &arm, 15);
    assert_eq!(one, grid_csv(2, &arm, 15));
    assert_eq!(one, grid_csv(3, &arm, 15));
}

/// Reads the grid CSV back with a plain parser and re-simulates rows from their times.
#[test]
fn grid_rows_re_simulate_to_their_targets() {
    let arm = Arm::paper();
    let text = String::from_utf8(grid_csv(2, &arm, 21)).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header, regionmap::io::GRID_HEADER);
    let rows: Vec<Vec<&str>> = lines
        .take(21 * 21)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 441);
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let mut checked = 0;
    for row in rows.iter().step_by(7) {
        assert!(!row.iter().any(|f| f.contains("NaN") || f.contains("inf")));
        let status: regionmap::status::PointStatus = row[col("status")].parse().unwrap();
        assert_eq!(status, regionmap::status::PointStatus::Ok, "{row:?}");
        if row[col("region")].parse::<Region>().unwrap() == Region::Start {
            continue;
        }
        let f = |name: &str| row[col(name)].parse::<f64>().unwrap();
        let kind = if row[col("one_switch_control")] == "1" {
            OneSwitch::M1
        } else {
            OneSwitch::M2
        };
        let mode = Mode::new(
            kind,
            row[col("alpha")].parse().unwrap(),
            row[col("beta")].parse().unwrap(),
        );
        let t = SwitchTimes {
            t1: f("t1"),
            t2: f("t2"),
            t3: f("t3"),
            t_final: f("T"),
        };
        let target = [f("phi1_T"), f("phi2_T")];
        let x = integrate::final_state(
            &arm,
            [0.0; 4],
            &mode.relay(&arm, t).unwrap(),
            Tolerance::uniform(1e-13),
        )
        .unwrap();
        let r = [x[0] - target[0], x[1], x[2] - target[1], x[3]];
        assert!(r.iter().all(|v| v.abs() < 1e-8), "{row:?}: {r:?}");
        checked += 1;
    }
    assert!(checked >= 50);
}

#[test]
fn map_classification_picks_the_solvable_kind_at_l_0_5() {
    // NOTES: l = 0.5, target (1, 2): the best three-switch control takes T ≈ 2.1317.
    let arm = Arm::paper().with_l(0.5).unwrap();
    let problem = Problem::builder().arm(arm).build().unwrap();
    let a = problem.solve([1.0, 2.0]).unwrap().answer;
    let best = a.best().expect("converged");
    assert_eq!(a.of_region_kind(), Some(true));
    assert!(
        (best.times.t_final - 2.1317).abs() < 1e-4,
        "{}",
        best.times.t_final
    );
    let e = Endpoints::from_origin([1.0, 2.0]);
    let r = regionmap::three_switch::residual(
        &arm,
        &e,
        best.mode,
        best.times,
        Tolerance::uniform(1e-14),
    )
    .unwrap();
    assert!(r <= 1e-10);
}

/// A trace over a small box, extended to a larger one, is the trace over the larger box
/// point for point (what `solve` relies on where a local branch comes back into its box):
/// random arms, starts and box sizes, against tracing the larger box at once.
#[test]
fn a_trace_extended_to_a_larger_box_is_the_trace_over_that_box() {
    let mut rng = Rng::new(7);
    let mut reached = 0;
    for _ in 0..6 {
        let l = rng.uniform(0.0, 0.6);
        let arm = Arm::paper().with_l(l).unwrap();
        let start = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
        let small = TraceOptions {
            extent: rng.uniform(0.3, 3.0),
            ..TraceOptions::default()
        };
        let large = TraceOptions {
            extent: small.extent + rng.uniform(0.0, 3.5),
            ..TraceOptions::default()
        };
        let b = boundary::trace(&arm, start, &small);
        let whole = boundary::trace(&arm, start, &large);
        reached += whole
            .branches
            .iter()
            .filter(|br| br.end == BranchEnd::Edge)
            .count();
        assert_eq!(
            boundary::extend(&arm, &b, &large),
            whole,
            "l = {l}, start {start:?}, boxes {} and {}",
            small.extent,
            large.extent
        );
    }
    assert!(
        reached >= 16,
        "only {reached} of 24 branches reach the larger box's edge"
    );
}
