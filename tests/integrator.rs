//! The hand-written DOP853 against the `differential-equations` crate's DOP853, arc by
//! arc, on relay controls of the full nonlinear model.

mod common;

use common::Rng;
use differential_equations::prelude::*;
use regionmap::control::Relay;
use regionmap::integrate::{self, DEFAULT_TOL, Tolerance, Velocity};
use regionmap::model::Arm;

struct Model {
    arm: Arm,
    m: [f64; 2],
}

impl ODE<f64, [f64; 4]> for Model {
    fn diff(&self, _t: f64, y: &[f64; 4], dydt: &mut [f64; 4]) {
        *dydt = self.arm.rhs(y, self.m);
    }
}

fn reference_final_state(arm: &Arm, x0: [f64; 4], u: &Relay, tol: f64) -> [f64; 4] {
    let mut x = x0;
    for arc in u.arcs() {
        let method = ExplicitRungeKutta::dop853().rtol(tol).atol(tol);
        let sol = IVP::ode(
            &Model {
                arm: *arm,
                m: arc.m,
            },
            arc.t0,
            arc.t1,
            x,
        )
        .method(method)
        .solve()
        .expect("reference integration");
        let (t, y) = sol.last().expect("a last point");
        assert!((*t - arc.t1).abs() < 1e-14);
        x = *y;
    }
    x
}

#[test]
fn final_states_agree_with_the_crate() {
    let mut rng = Rng::new(31);
    let mut worst: f64 = 0.0;
    for _ in 0..25 {
        let arm = Arm::new(
            rng.uniform(0.0, 1.0),
            rng.uniform(0.3, 1.0),
            rng.uniform(0.0, 0.55),
            rng.uniform(0.3, 3.0),
        )
        .unwrap();
        let t_final = rng.uniform(1.0, 5.0);
        let mut s1: Vec<f64> = (0..2).map(|_| rng.uniform(0.0, t_final)).collect();
        let mut s2: Vec<f64> = (0..3).map(|_| rng.uniform(0.0, t_final)).collect();
        s1.sort_by(f64::total_cmp);
        s2.sort_by(f64::total_cmp);
        let u = Relay::new(arm.limits(), [-1, 1], [s1, s2], t_final).unwrap();
        let x0 = [0.0, 0.0, rng.uniform(-3.0, 3.0), 0.0];
        let ours = integrate::final_state(&arm, x0, &u, DEFAULT_TOL).unwrap();
        let theirs = reference_final_state(&arm, x0, &u, 1e-14);
        for i in 0..4 {
            worst = worst.max((ours[i] - theirs[i]).abs());
        }
    }
    eprintln!("max difference to the crate at 1e-14: {worst:e}");
    // The default tolerance is meant to give end states good to 1e-10 and better.
    assert!(worst < 1e-10, "max difference {worst:e}");
}

#[test]
fn tighter_tolerance_converges_to_the_crate() {
    let arm = Arm::paper().with_l(0.5).unwrap();
    let u = Relay::new(arm.limits(), [1, 1], [vec![1.2], vec![0.8, 1.9]], 2.4).unwrap();
    let x0 = [0.0; 4];
    let theirs = reference_final_state(&arm, x0, &u, 1e-14);
    let err = |tol: f64| {
        let x = integrate::final_state(&arm, x0, &u, Tolerance::uniform(tol)).unwrap();
        (0..4).map(|i| (x[i] - theirs[i]).abs()).fold(0.0, f64::max)
    };
    let (e8, e11) = (err(1e-8), err(1e-11));
    assert!(e11 < e8 && e11 < 1e-10, "1e-8: {e8:e}, 1e-11: {e11:e}");
}

#[test]
fn velocity_event_agrees_with_a_fine_scan_of_the_crate_solution() {
    // Locate the first zero of φ2' after the switch with the crate's dense samples.
    let arm = Arm::paper();
    let u = Relay::new(arm.limits(), [1, 1], [vec![0.9], vec![0.95]], 4.0).unwrap();
    let e = integrate::first_velocity_zero(
        &arm,
        [0.0; 4],
        &u,
        &[Velocity::Phi1, Velocity::Phi2],
        DEFAULT_TOL,
    )
    .unwrap()
    .expect("a velocity vanishes");
    // Independent: bisection on the crate's solution at the event's neighbourhood.
    let value = |t: f64| {
        let v = Relay::new(
            arm.limits(),
            [1, 1],
            [vec![0.9f64.min(t)], vec![0.95f64.min(t)]],
            t,
        )
        .unwrap();
        let x = reference_final_state(&arm, [0.0; 4], &v, 1e-14);
        match e.which {
            Velocity::Phi1 => x[1],
            Velocity::Phi2 => x[3],
        }
    };
    let (mut a, mut b) = (e.t - 1e-3, e.t + 1e-3);
    let fa = value(a);
    assert!(fa * value(b) < 0.0);
    for _ in 0..40 {
        let c = 0.5 * (a + b);
        if value(c) * fa > 0.0 { a = c } else { b = c }
    }
    assert!(
        (e.t - 0.5 * (a + b)).abs() < 1e-10,
        "{} vs {}",
        e.t,
        0.5 * (a + b)
    );
}
