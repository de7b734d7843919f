//! Second-order sufficient conditions: the verdicts on the paper's example and Luus's
//! two-link arm, and the reduced Hessian against an independent measurement: T along a
//! feasible curve through the optimum, restored by Gauss–Newton with finite-difference
//! Jacobians of the end state (no variational equations, no Hessian).

use nalgebra::{DMatrix, DVector};
use regionmap::control::Relay;
use regionmap::integrate::{self, Tolerance};
use regionmap::io::read_params;
use regionmap::model::{Arm, Endpoints};
use regionmap::optimal::Optimum;
use regionmap::pipeline::Problem;
use regionmap::status::SecondOrderStatus;

fn optimum(problem: &Problem, target: [f64; 2]) -> (Endpoints, Optimum) {
    let t = problem.solve_optimal(target).unwrap();
    let o = t.analysis.unwrap().optimum.unwrap();
    (t.endpoints, o)
}

#[test]
fn the_papers_example_and_luuss_arm_are_strict_local_minima() {
    let problem = Problem::builder().build().unwrap();
    let (_, o) = optimum(&problem, [1.0, 2.0]);
    assert_eq!(o.second_order.status, SecondOrderStatus::StrictLocalMinimum);
    assert_eq!(o.second_order.null_dimension, Some(0));

    let si = read_params(std::path::Path::new("tests/data/luus-twolinkarm.toml")).unwrap();
    let problem = Problem::builder().si(si).start([0.0, 0.5]).build().unwrap();
    let (_, o) = optimum(&problem, [0.522, 1.022]);
    assert_eq!(
        o.second_order.status,
        SecondOrderStatus::StrictLocalMinimum,
        "{}",
        o.second_order.reason
    );
    assert_eq!(o.control.switch_counts(), [1, 2]);
}

/// Arc durations (M1's, then M2's) of a relay.
fn durations(u: &Relay) -> Vec<f64> {
    let mut out = Vec::new();
    for d in 0..2 {
        let mut prev = 0.0;
        for &s in u.switches(d) {
            out.push(s - prev);
            prev = s;
        }
        out.push(u.t_final() - prev);
    }
    out
}

fn relay_of(u: &Relay, d: &[f64]) -> Relay {
    let n0 = u.switches(0).len() + 1;
    let t: f64 = d[..n0].iter().sum();
    let cum = |xs: &[f64]| {
        let mut acc = 0.0;
        xs[..xs.len() - 1]
            .iter()
            .map(|v| {
                acc += v;
                acc.min(t)
            })
            .collect::<Vec<f64>>()
    };
    Relay::new(
        u.limits(),
        u.first_sign(),
        [cum(&d[..n0]), cum(&d[n0..])],
        t,
    )
    .unwrap()
}

/// The five constraints: end state minus target, and `Σ d₁ − Σ d₂`.
fn c_of(arm: &Arm, e: &Endpoints, u: &Relay, d: &[f64]) -> DVector<f64> {
    let tol = Tolerance::uniform(1e-13);
    let r = relay_of(u, d);
    let x = integrate::final_state(arm, e.x0(), &r, tol).unwrap();
    let xf = e.x_target();
    let n0 = u.switches(0).len() + 1;
    let mut c = DVector::zeros(5);
    for i in 0..4 {
        c[i] = x[i] - xf[i];
    }
    c[4] = d[..n0].iter().sum::<f64>() - d[n0..].iter().sum::<f64>();
    c
}

/// Gauss–Newton (minimum-norm steps, central-difference Jacobian) back onto `c = 0`.
fn restore(arm: &Arm, e: &Endpoints, u: &Relay, d0: &[f64]) -> Vec<f64> {
    let mut d = d0.to_vec();
    for _ in 0..20 {
        let c = c_of(arm, e, u, &d);
        if c.amax() < 1e-13 {
            break;
        }
        let h = 1e-6;
        let j = DMatrix::from_fn(5, d.len(), |r, k| {
            let mut p = d.clone();
            let mut m = d.clone();
            p[k] += h;
            m[k] -= h;
            (c_of(arm, e, u, &p)[r] - c_of(arm, e, u, &m)[r]) / (2.0 * h)
        });
        let step = j.pseudo_inverse(1e-12).unwrap() * (-c);
        for (v, s) in d.iter_mut().zip(step.iter()) {
            *v += s;
        }
    }
    d
}

/// The l = 0.5 optimum at `target`, checked to be a strict local minimum with a null
/// space of dimension 1.
fn strict_with_null_dimension_one(target: [f64; 2]) -> (Arm, Endpoints, Optimum) {
    let arm = Arm::paper().with_l(0.5).unwrap();
    let problem = Problem::builder().arm(arm).build().unwrap();
    let (e, o) = optimum(&problem, target);
    let so = &o.second_order;
    assert_eq!(
        so.status,
        SecondOrderStatus::StrictLocalMinimum,
        "{}",
        so.reason
    );
    assert_eq!(so.null_dimension, Some(1));
    (arm, e, o)
}

/// `(T(ε) + T(−ε) − 2 T(0)) / ε²` along the second-order verdict's eigenvector, each point
/// restored onto the end conditions: `λ + O(ε²)` for the eigenvalue `λ`.
fn curvature_along_eigenvector(arm: &Arm, e: &Endpoints, o: &Optimum, eps: f64) -> f64 {
    let v = o.second_order.direction.clone().unwrap();
    let d0 = durations(&o.control);
    let n0 = o.control.switches(0).len() + 1;
    let t_of = |d: &[f64]| d[..n0].iter().sum::<f64>();
    let t0 = t_of(&restore(arm, e, &o.control, &d0));
    let moved = |s: f64| -> f64 {
        let d: Vec<f64> = d0.iter().zip(&v).map(|(a, b)| a + s * eps * b).collect();
        t_of(&restore(arm, e, &o.control, &d))
    };
    (moved(1.0) + moved(-1.0) - 2.0 * t0) / (eps * eps)
}

#[test]
fn the_reduced_hessian_predicts_t_along_a_feasible_curve() {
    // NOTES: l = 0.5, target (1, 2): the optimum switches twice on each drive (six arcs,
    // five constraints: a null space of dimension 1).
    let (arm, e, o) = strict_with_null_dimension_one([1.0, 2.0]);
    let so = &o.second_order;
    let lam = so.min_eigenvalue.unwrap();
    // Its number is decided: doubling the difference step changes it by little.
    assert!(so.min_eigenvalue_error.unwrap() <= 1e-4 * lam.abs());
    for eps in [2e-3, 1e-3] {
        let measured = curvature_along_eigenvector(&arm, &e, &o, eps);
        println!("eps {eps:.0e}: measured {measured:.6}, reduced Hessian {lam:.6}");
        assert!(
            (measured - lam).abs() <= 1e-3 * lam.abs(),
            "measured {measured}, Hessian {lam}"
        );
    }
}

#[test]
fn both_searches_find_what_direct_transcription_found_where_two_structures_meet() {
    // docs/compare-dt-150-targets.txt: at l = 0.5, (−3.35416, −3.382031), IPOPT from zero
    // torques reached T_DT = 2.650862 (M1 +−+, M2 −+−). The chain of parents brings the
    // mirror structure's slower extremal (M1 −+−, M2 +−+, T = 2.653049); the default search
    // gets the faster one from a neighbour across the curve where the two meet, the
    // thorough one from every three-switch solution. Neither may be slower than T_DT.
    let arm = Arm::paper().with_l(0.5).unwrap();
    let target = [-3.35416, -3.382031];
    let all = Problem::builder()
        .arm(arm)
        .starts(regionmap::optimal::Starts::All)
        .build()
        .unwrap();
    let default = Problem::builder().arm(arm).build().unwrap();
    for p in [&all, &default] {
        let (_, o) = optimum(p, target);
        assert!(o.t_final <= 2.650862 + 1e-6, "{}", o.t_final);
        assert_eq!(o.first_sign(), [1, -1]);
        assert_eq!(o.second_order.status, SecondOrderStatus::StrictLocalMinimum);
    }
}

#[test]
fn a_double_switching_is_tested_for_either_order_against_t_measured_on_each_side() {
    // l = 0.5, (π, −π): M1 switches once, at T/2 exactly (NOTES: ∫M1 dt = 0), and M2's
    // middle switching falls on the same instant. Moving the two independently, T along a
    // feasible curve on each side (M1 first, M2 first) gives that order's eigenvalue.
    let (arm, e, o) = strict_with_null_dimension_one([std::f64::consts::PI, -std::f64::consts::PI]);
    let so = &o.second_order;
    let u = &o.control;
    let t_final = u.t_final();
    assert_eq!(u.switches(0).len(), 1);
    let ds = so.double_switch.expect("a double switching");
    assert!((ds.t - 0.5 * t_final).abs() <= 1e-9, "{} vs T/2", ds.t);
    let k2 = u
        .switches(1)
        .iter()
        .position(|&s| (s - ds.t).abs() <= 1e-6 * t_final)
        .expect("M2 switches at T/2 too");
    let eigen = ds.min_eigenvalues.unwrap();
    let v = so.direction.clone().unwrap();
    let d0 = durations(u);
    let n0 = u.switches(0).len() + 1;
    let t_of = |d: &[f64]| d[..n0].iter().sum::<f64>();
    let t0 = t_of(&restore(&arm, &e, u, &d0));
    // T − T(0) = λ ε²/2 + O(ε³) on each side: Richardson over ε and ε/2.
    let mut seen = [false; 2];
    for side in [1.0, -1.0] {
        let moved = |eps: f64| {
            let d: Vec<f64> = d0.iter().zip(&v).map(|(a, b)| a + side * eps * b).collect();
            let d = restore(&arm, &e, u, &d);
            // Which drive switches first on this side: M1's switching against M2's k2-th.
            let tau1 = d[0];
            let tau2: f64 = d[n0..=n0 + k2].iter().sum();
            (
                2.0 * (t_of(&d) - t0) / (eps * eps),
                usize::from(tau2 < tau1),
            )
        };
        let ((m1, o1), (m2, o2)) = (moved(2e-3), moved(1e-3));
        assert_eq!(o1, o2);
        seen[o1] = true;
        let measured = 2.0 * m2 - m1;
        println!(
            "M{} first: measured {measured:.6}, reduced Hessian {:.6}",
            o1 + 1,
            eigen[o1]
        );
        assert!(
            (measured - eigen[o1]).abs() <= 1e-3 * eigen[o1].abs(),
            "measured {measured}, Hessian {}",
            eigen[o1]
        );
    }
    assert_eq!(seen, [true, true], "the two sides are the two orders");
}

#[test]
fn near_the_mass_matrix_bound_a_hessian_its_differences_cannot_fix_is_no_verdict() {
    // l = 0.6 (the bound is 0.667), the 31×31 lattice, (−6.283, −5.445): the optimum
    // (M1 +−+, M2 −+−+−, null space of dimension 3) read `strict_local_minimum` with a
    // smallest eigenvalue of 3.6e-3, and `not_a_minimum` (−1.3e-3) at a point 3e-9 away.
    // T measured along the eigenvector (restored by finite differences, as above) curves
    // by some 0.12: the reduced Hessian's number is far off, as its change with twice the
    // difference step says; it cannot decide the sign, so there is no verdict.
    let arm = Arm::paper().with_l(0.6).unwrap();
    let problem = Problem::builder().arm(arm).grid(31).build().unwrap();
    let (e, o) = optimum(&problem, [-std::f64::consts::TAU, -5.445427266222309]);
    let so = &o.second_order;
    assert_eq!(so.status, SecondOrderStatus::Inconclusive, "{}", so.reason);
    assert_eq!(so.null_dimension, Some(3));
    let (lam, err) = (so.min_eigenvalue.unwrap(), so.min_eigenvalue_error.unwrap());
    let measured = curvature_along_eigenvector(&arm, &e, &o, 2.5e-4);
    println!("measured {measured:.6}, reduced Hessian {lam:.6} ± {err:.2e}");
    assert!(
        (measured - lam).abs() > lam.abs(),
        "measured {measured}, Hessian {lam}"
    );
    assert!(
        (measured - lam).abs() <= err,
        "measured {measured}, Hessian {lam} ± {err}"
    );
}

/// Without the second-order test a search finds the same optimum (nothing else in it
/// reads the verdict, which is what lets `solve --optimal` leave it out along the chain),
/// and says that it did not test it.
#[test]
fn the_search_without_the_second_order_test_finds_the_same_optimum() {
    let arm = Arm::paper().with_l(0.5).unwrap();
    let problem = Problem::builder().arm(arm).build().unwrap();
    for target in [[1.0, 2.0], [2.783255, 2.653914], [-3.533902, -0.507638]] {
        let t = problem.solve(target).unwrap();
        let best = t.answer.best().unwrap();
        let u = best.mode.relay(&arm, best.times).unwrap();
        let with = regionmap::optimal::OptimumOptions::default();
        let without = regionmap::optimal::OptimumOptions {
            second_order: false,
            ..with
        };
        let a = regionmap::optimal::optimize(&arm, &t.endpoints, &u, &with).unwrap();
        let mut b = regionmap::optimal::optimize(&arm, &t.endpoints, &u, &without).unwrap();
        assert_eq!(b.second_order.status, SecondOrderStatus::NotApplicable);
        assert!(b.second_order.reason.contains("not tested"));
        assert_ne!(
            a.second_order.status,
            SecondOrderStatus::NotApplicable,
            "{target:?}"
        );
        b.second_order = a.second_order.clone();
        assert_eq!(format!("{a:?}"), format!("{b:?}"), "{target:?}");
    }
}
