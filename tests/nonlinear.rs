//! The nonlinear solver against NOTES, the central symmetry, the momentum law and
//! convergence under a tighter tolerance.

mod common;

use common::{Rng, answer, answer_with, max_time_diff, paper_example};
use regionmap::control::Relay;
use regionmap::integrate::{self, DEFAULT_TOL, Tolerance};
use regionmap::model::{Arm, Endpoints};
use regionmap::modes::{Mode, Region};
use regionmap::pipeline::Options;
use regionmap::status::SolveStatus;
use regionmap::three_switch::{self as solve, SolverOptions};

#[test]
fn paper_example_4_4_to_six_digits() {
    let (arm, e, mode, reference) = paper_example();
    let answer = answer(&arm, &e);
    assert_eq!(answer.region, Region::Phi1 { alpha: 0 });
    let best = answer.best().expect("converged");
    assert_eq!(best.mode, mode);
    assert!(
        max_time_diff(&best.times, &reference) < 5e-7,
        "{:?}",
        best.times
    );
    assert!(best.residual <= 1e-10);
    // The momentum law: t1 = T/2 exactly (NOTES: T/2 = 1.073485 = t1).
    assert_eq!(best.times.t1, 0.5 * best.times.t_final);
    // The β = 1 alternative was solved too, and is slower.
    let alt = answer.alternative().expect("beta = 1 converged");
    assert_eq!(alt.mode.beta, 1);
    assert!(alt.times.t_final > best.times.t_final);
    assert!(alt.residual <= 1e-10);
}

#[test]
fn rounded_paper_values_leave_a_residual_near_3e_3() {
    // NOTES: the printed (4.4) leaves residuals of about 3e-3 in (3.2).
    let (arm, e, mode, _) = paper_example();
    let printed = regionmap::modes::SwitchTimes {
        t1: 1.073,
        t2: 0.957,
        t3: 1.940,
        t_final: 2.146,
    };
    let r = solve::residual(&arm, &e, mode, printed, DEFAULT_TOL).unwrap();
    assert!(r > 1e-3 && r < 1e-2, "{r}");
}

#[test]
fn central_symmetry_of_solutions() {
    let mut rng = Rng::new(7);
    let mut compared = 0;
    for case in 0..30 {
        let arm = Arm::new(
            rng.uniform(0.0, 0.6),
            rng.uniform(0.3, 0.8),
            rng.uniform(0.0, 0.5),
            rng.uniform(0.5, 3.0),
        )
        .unwrap();
        let start = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
        let d = [rng.uniform(-2.5, 2.5), rng.uniform(-2.5, 2.5)];
        let e = Endpoints {
            start,
            target: [start[0] + d[0], start[1] + d[1]],
        };
        // Every other case: the central symmetry about a start with φ1⁰ = φ2⁰, written
        // out by hand; otherwise the full mirror image (−start, −target).
        let mirror = if case % 2 == 0 {
            let s = [start[0], start[0]];
            let e2 = Endpoints {
                start: s,
                target: [s[0] + d[0], s[1] + d[1]],
            };
            let about_start = Endpoints {
                start: s,
                target: [s[0] - d[0], s[1] - d[1]],
            };
            (answer(&arm, &e2), answer(&arm, &about_start))
        } else {
            (answer(&arm, &e), answer(&arm, &e.mirrored()))
        };
        let (a, b) = mirror;
        assert_eq!(b.region, a.region.mirrored());
        for ca in &a.candidates {
            let Ok(sa) = &ca.outcome else { continue };
            let cb = b
                .candidates
                .iter()
                .find(|c| c.mode == ca.mode.mirrored())
                .expect("mirrored mode tried");
            let sb = cb.outcome.as_ref().expect("mirror converges too");
            assert!(
                max_time_diff(&sa.times, &sb.times) < 1e-9,
                "{:?} vs {:?}",
                sa.times,
                sb.times
            );
            compared += 1;
        }
    }
    assert!(compared >= 30, "{compared}");
}

#[test]
fn momentum_equals_integral_of_m1_along_trajectories() {
    // K = (J1 + l c) φ1' + (I2 + l c) φ2' obeys K' = M1 (NOTES), for any relay control.
    let mut rng = Rng::new(99);
    let mut worst: f64 = 0.0;
    for _ in 0..20 {
        let arm = Arm::new(
            rng.uniform(0.0, 1.0),
            rng.uniform(0.3, 1.0),
            rng.uniform(0.0, 0.5),
            rng.uniform(0.3, 3.0),
        )
        .unwrap();
        let t_final = rng.uniform(1.0, 4.0);
        let mut s1: Vec<f64> = (0..3).map(|_| rng.uniform(0.0, t_final)).collect();
        let mut s2: Vec<f64> = (0..2).map(|_| rng.uniform(0.0, t_final)).collect();
        s1.sort_by(f64::total_cmp);
        s2.sort_by(f64::total_cmp);
        let u = Relay::new(arm.limits(), [1, -1], [s1, s2], t_final).unwrap();
        let x0 = [0.0, 0.0, rng.uniform(-2.0, 2.0), 0.0];
        for s in integrate::samples(&arm, x0, &u, 0.05, DEFAULT_TOL).unwrap() {
            worst = worst.max((arm.momentum(&s.x) - u.m1_integral(s.t)).abs());
        }
    }
    assert!(worst < 1e-10, "max |K − ∫M1| = {worst:e}");
}

#[test]
fn tighter_tolerance_changes_t_by_less_than_1e_9() {
    let loose = Options::default();
    let tight = Options {
        tol: 1e-14,
        ..loose
    };
    let cases = [
        (Arm::paper(), [1.0, 2.0]),
        (Arm::paper().with_l(0.5).unwrap(), [1.0, 2.0]),
        (Arm::new(0.2, 0.6, 0.6, 0.7).unwrap(), [-2.0, 1.5]),
        (Arm::paper(), [-3.0, 4.0]),
    ];
    for (arm, target) in cases {
        let e = Endpoints::from_origin(target);
        let a = answer_with(&arm, &e, loose);
        let b = answer_with(&arm, &e, tight);
        let (sa, sb) = (a.best().unwrap(), b.best().unwrap());
        assert_eq!(sa.mode, sb.mode);
        assert!(
            (sa.times.t_final - sb.times.t_final).abs() < 1e-9,
            "{target:?}: {} vs {}",
            sa.times.t_final,
            sb.times.t_final
        );
        assert!(max_time_diff(&sa.times, &sb.times) < 1e-9);
    }
}

#[test]
fn every_reported_solution_meets_its_targets_on_re_simulation() {
    let mut rng = Rng::new(5);
    for _ in 0..40 {
        let arm = Arm::paper().with_l(rng.uniform(0.0, 0.6)).unwrap();
        let e = Endpoints::from_origin([rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)]);
        let a = answer(&arm, &e);
        for c in &a.candidates {
            if let Ok(s) = &c.outcome {
                let r =
                    solve::residual(&arm, &e, s.mode, s.times, Tolerance::uniform(1e-14)).unwrap();
                assert!(r <= 1e-10, "{}: {r:e}", c.mode);
                let t = s.times;
                assert!(
                    0.0 <= t.t2
                        && t.t2 <= t.t3
                        && t.t3 <= t.t_final
                        && 0.0 <= t.t1
                        && t.t1 <= t.t_final
                );
            }
        }
    }
}

#[test]
fn a_hopeless_mode_fails_with_a_reason() {
    // Kind (3.1)(2) with the wrong first sign for a target deep in Φ1: no solution.
    let (arm, e, _, _) = paper_example();
    let mode = Mode::new(regionmap::modes::OneSwitch::M2, 1, 0);
    let err = solve::solve_mode(&arm, &e, mode, None, &SolverOptions::default()).unwrap_err();
    assert!(!err.to_string().is_empty());
    assert!(
        [
            SolveStatus::ConstraintActive,
            SolveStatus::Stalled,
            SolveStatus::MaxIterations
        ]
        .contains(&err.status()),
        "{err}"
    );
}

/// `solve_unless_near` (the lateral repair's re-solve) against the full run from the same
/// seed: where it abandons, the full run converges to the known root (or fails); where it
/// does not, it gives the full run's solution exactly. At every point of an l = 0.5 sweep
/// (41 × 41) whose tree value the lateral repair changed, every mode of the tree value
/// is the known root and every neighbour's final solution of that mode a seed: the
/// seeds that found the faster roots are among them.
#[test]
fn abandoning_near_the_known_root_loses_no_faster_root() {
    let arm = Arm::paper().with_l(0.5).unwrap();
    let problem = regionmap::pipeline::Problem::builder()
        .arm(arm)
        .grid(41)
        .build()
        .unwrap();
    let ms = problem.sweep(&regionmap::pipeline::Silent).unwrap();
    let (sweep, start) = (&ms.sweep, problem.start());
    let quick = SolverOptions {
        path_halvings: 0,
        continuation: false,
        multistart: false,
        ..Default::default()
    };
    let (mut abandoned, mut kept, mut faster) = (0, 0, 0);
    for (&k, tree) in &sweep.tree_values {
        let node = sweep.lattice.node(k);
        let e = Endpoints {
            start,
            target: sweep.lattice.target(node),
        };
        for c in &tree.candidates {
            let Ok(own) = &c.outcome else { continue };
            for nb in sweep.lattice.neighbours(node) {
                let nb_point = &sweep.points[sweep.lattice.index(nb).unwrap()];
                let Some(s) = nb_point.answer.as_ref().and_then(|a| a.solution(c.mode)) else {
                    continue;
                };
                let seed = solve::Seed::from_solution(nb_point.phi, s);
                let full = solve::solve_from_seeds(&arm, &e, c.mode, &[seed], &quick);
                match solve::solve_unless_near(&arm, &e, c.mode, &seed, Some(&own.times), &quick) {
                    Ok(None) => {
                        abandoned += 1;
                        if let Ok(s) = &full {
                            let d = (s.times.t_final - own.times.t_final).abs();
                            assert!(
                                d <= 1e-9 * own.times.t_final,
                                "{:?} {:?}: {d:e}",
                                e.target,
                                c.mode
                            );
                        }
                    }
                    Ok(Some(s)) => {
                        kept += 1;
                        faster += usize::from(s.times.t_final < own.times.t_final - 1e-9);
                        assert_eq!(full.as_ref().ok(), Some(&s), "{:?} {:?}", e.target, c.mode);
                    }
                    Err(err) => assert_eq!(full.err(), Some(err), "{:?} {:?}", e.target, c.mode),
                }
            }
        }
    }
    println!("abandoned {abandoned}, kept {kept} ({faster} faster)");
    assert!(
        abandoned > 100 && faster > 10,
        "both branches exercised: {abandoned}, {faster}"
    );
}
