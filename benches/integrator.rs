//! Why the integrator is hand-written: the same DOP853 method on the same relay control
//! of the paper's example, ours (fixed-size arrays, no allocation per step) against the
//! `differential-equations` crate, at the same tolerance.

use differential_equations::prelude::*;
use divan::{Bencher, black_box};
use regionmap::control::Relay;
use regionmap::integrate::{self, Tolerance};
use regionmap::model::Arm;

fn main() {
    divan::main();
}

fn paper_relay() -> (Arm, Relay) {
    let arm = Arm::paper();
    // (4.4): t1 = 1.073485, t2 = 0.957242, t3 = 1.941107, T = 2.146970.
    let u = Relay::new(
        arm.limits(),
        [1, 1],
        [vec![1.073485], vec![0.957242, 1.941107]],
        2.146970,
    )
    .unwrap();
    (arm, u)
}

struct Model {
    arm: Arm,
    m: [f64; 2],
}

impl ODE<f64, [f64; 4]> for Model {
    fn diff(&self, _t: f64, y: &[f64; 4], dydt: &mut [f64; 4]) {
        *dydt = self.arm.rhs(y, self.m);
    }
}

const TOLS: [f64; 2] = [1e-10, 1e-12];

#[divan::bench(args = TOLS)]
fn ours(b: Bencher, tol: f64) {
    let (arm, u) = paper_relay();
    b.bench(|| {
        integrate::final_state(&arm, black_box([0.0; 4]), &u, Tolerance::uniform(tol)).unwrap()
    });
}

#[divan::bench(args = TOLS)]
fn differential_equations_crate(b: Bencher, tol: f64) {
    let (arm, u) = paper_relay();
    let arcs = u.arcs();
    b.bench(|| {
        let mut x = black_box([0.0; 4]);
        for arc in &arcs {
            let method = ExplicitRungeKutta::dop853().rtol(tol).atol(tol);
            let sol = IVP::ode(&Model { arm, m: arc.m }, arc.t0, arc.t1, x)
                .method(method)
                .solve()
                .unwrap();
            x = *sol.last().unwrap().1;
        }
        x
    });
}

#[divan::bench(args = TOLS)]
fn ours_with_variational_equations(b: Bencher, tol: f64) {
    let (arm, u) = paper_relay();
    b.bench(|| {
        integrate::sensitivity(&arm, black_box([0.0; 4]), &u, Tolerance::uniform(tol)).unwrap()
    });
}
