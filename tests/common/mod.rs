//! Shared test models: each returns a problem together with its independent reference.
#![allow(dead_code)]

use regionmap::model::{Arm, Endpoints};
use regionmap::modes::{Mode, OneSwitch, SwitchTimes};
use regionmap::pipeline::{Options, Problem};
use regionmap::three_switch::Answer;

/// The problem of `arm` from `start` with the default options.
pub fn problem(arm: Arm, start: [f64; 2]) -> Problem {
    Problem::builder().arm(arm).start(start).build().unwrap()
}

/// The pipeline's three-switch answer for `e`.
pub fn answer(arm: &Arm, e: &Endpoints) -> Answer {
    answer_with(arm, e, Options::default())
}

/// The pipeline's three-switch answer for `e` with `options`.
pub fn answer_with(arm: &Arm, e: &Endpoints, options: Options) -> Answer {
    Problem::builder()
        .arm(*arm)
        .start(e.start)
        .options(options)
        .build()
        .unwrap()
        .solve(e.target)
        .unwrap()
        .answer
}

/// Deterministic pseudo-random numbers (SplitMix64), so that failures reproduce.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [a, b).
    pub fn uniform(&mut self, a: f64, b: f64) -> f64 {
        let u = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        a + (b - a) * u
    }
}

/// The paper's example (4.2)–(4.4) with the reference values of NOTES (independent
/// implementation, residuals below 1e-12): mode (3.1)(1), α = β = 0.
pub fn paper_example() -> (Arm, Endpoints, Mode, SwitchTimes) {
    (
        Arm::paper(),
        Endpoints::from_origin([1.0, 2.0]),
        Mode::new(OneSwitch::M1, 0, 0),
        SwitchTimes {
            t1: 1.073485,
            t2: 0.957242,
            t3: 1.941107,
            t_final: 2.146970,
        },
    )
}

/// (4.5): l = 0, target (1, 2): t1 = 1, t2 = 5/6, t3 = 11/6, T = 2 exactly (NOTES).
pub fn linear_example() -> (Arm, Endpoints, Mode, SwitchTimes) {
    (
        Arm::new(1.0 / 3.0, 1.0 / 3.0, 0.0, 2.0).unwrap(),
        Endpoints::from_origin([1.0, 2.0]),
        Mode::new(OneSwitch::M1, 0, 0),
        SwitchTimes {
            t1: 1.0,
            t2: 5.0 / 6.0,
            t3: 11.0 / 6.0,
            t_final: 2.0,
        },
    )
}

pub fn max_time_diff(a: &SwitchTimes, b: &SwitchTimes) -> f64 {
    [a.t1 - b.t1, a.t2 - b.t2, a.t3 - b.t3, a.t_final - b.t_final]
        .iter()
        .fold(0.0, |m, v| m.max(v.abs()))
}

/// `x(b)` from `x(a)` under `torque` (smooth on `[a, b]`), by the `differential-equations`
/// crate's DOP853 at rtol = atol = 1e-13: the reference integrator, independent of
/// regionmap's.
pub fn reference_piece(
    arm: &Arm,
    x: [f64; 4],
    a: f64,
    b: f64,
    torque: &dyn Fn(f64) -> [f64; 2],
) -> [f64; 4] {
    use differential_equations::prelude::*;
    struct Model<'a> {
        arm: Arm,
        torque: &'a dyn Fn(f64) -> [f64; 2],
    }
    impl ODE<f64, [f64; 4]> for Model<'_> {
        fn diff(&self, t: f64, y: &[f64; 4], dydt: &mut [f64; 4]) {
            *dydt = self.arm.rhs(y, (self.torque)(t));
        }
    }
    let model = Model { arm: *arm, torque };
    let method = ExplicitRungeKutta::dop853().rtol(1e-13).atol(1e-13);
    let sol = IVP::ode(&model, a, b, x)
        .method(method)
        .solve()
        .expect("reference integration");
    *sol.last().unwrap().1
}

/// A state with its costate, `[x, λ]`.
pub type Z = [f64; 8];

/// The state–costate flow of (1.1) with torques `m` (the model equations only).
pub fn costate_flow(arm: &Arm, z: &Z, m: [f64; 2]) -> Z {
    use regionmap::model::dynamics::{costate_rhs, rhs};
    let (x, lam) = ([z[0], z[1], z[2], z[3]], [z[4], z[5], z[6], z[7]]);
    let f = rhs(arm, &x, &m);
    let g = costate_rhs(arm, &x, &lam, &m);
    [f[0], f[1], f[2], f[3], g[0], g[1], g[2], g[3]]
}

/// `z` carried by [`costate_flow`] with torques `m` for a time `dt` (either sign): RK4
/// with steps of at most 1e-4, no regionmap integrator.
pub fn costate_advance(arm: &Arm, z: &Z, m: [f64; 2], dt: f64) -> Z {
    let n = ((dt.abs() / 1e-4).ceil() as usize).max(1);
    let h = dt / n as f64;
    let add = |a: &Z, b: &Z, s: f64| -> Z { std::array::from_fn(|i| a[i] + s * b[i]) };
    let mut z = *z;
    for _ in 0..n {
        let k1 = costate_flow(arm, &z, m);
        let k2 = costate_flow(arm, &add(&z, &k1, h / 2.0), m);
        let k3 = costate_flow(arm, &add(&z, &k2, h / 2.0), m);
        let k4 = costate_flow(arm, &add(&z, &k3, h), m);
        z = std::array::from_fn(|i| z[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    z
}

/// The paper's arm at `l = 0.5` on the 61×61 lattice, the search going on along order-2
/// arcs up to `chatter` switchings (0: it stops at 12).
pub fn l05_grid61(chatter: usize) -> (Arm, Problem) {
    let arm = Arm::paper().with_l(0.5).unwrap();
    let problem = Problem::builder()
        .arm(arm)
        .grid(61)
        .chatter_switches(chatter)
        .build()
        .unwrap();
    (arm, problem)
}
