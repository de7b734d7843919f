//! The closed-form time-optimal solution of the linear case `l = 0` (section 2), in the
//! general form of NOTES, erratum 2, valid for every `M1⁰ > 0`:
//!
//! ```text
//! ψ = (I1 + 1) φ1ᵀ + I2 Δφ2ᵀ,   T1* = 2 sqrt(|ψ| / M1⁰),   T2* = 2 sqrt(I2 |Δφ2ᵀ|)     (2.19)
//! Φ1: T1* > T2*   M1 switches once at T*/2, M2 twice (2.12), (2.13)
//! Φ2: T2* > T1*   M2 switches once at T*/2, M1 twice (2.15), (2.16)
//! Φ0: T1* = T2*   both switch once, at T*/2          (2.18)
//! ```
//!
//! The paper's lines `Δφ2 = B φ1`, `Δφ2 = −A φ1` are this rule for `M1⁰ > 1`; its `B` is
//! infinite at `M1⁰ = 1` and negative below.

use crate::model::{Arm, Endpoints};
use crate::modes::{Mode, OneSwitch, Region, SwitchTimes};

/// Relative tolerance under which `T1* = T2*` counts as the boundary Φ0.
pub const PHI0_RTOL: f64 = 1e-12;

/// `(T1*, T2*)` of (2.19) for a displacement `(φ1ᵀ, Δφ2ᵀ)`.
pub fn t_star(arm: &Arm, d: [f64; 2]) -> [f64; 2] {
    let psi = psi(arm, d);
    [
        2.0 * (psi.abs() / arm.m1_max()).sqrt(),
        2.0 * (arm.i2() * d[1].abs()).sqrt(),
    ]
}

/// `ψ = (I1 + 1) φ1ᵀ + I2 Δφ2ᵀ`: at `l = 0`, `ψ'' = M1`.
pub fn psi(arm: &Arm, d: [f64; 2]) -> f64 {
    arm.j1() * d[0] + arm.i2() * d[1]
}

fn sign_index(v: f64) -> u8 {
    if v < 0.0 { 1 } else { 0 }
}

/// The region of section 2 (with erratum 2) of a displacement `(φ1ᵀ, Δφ2ᵀ)`.
///
/// ```
/// use regionmap::{linear, model::Arm, modes::Region};
/// let arm = Arm::new(1.0 / 3.0, 1.0 / 3.0, 0.0, 2.0).unwrap();
/// assert_eq!(linear::region(&arm, [1.0, 2.0]), Region::Phi1 { alpha: 0 });
/// assert_eq!(linear::region(&arm, [0.75, 3.0]), Region::Phi0 { alpha: 0, beta: 0 });
/// ```
pub fn region(arm: &Arm, d: [f64; 2]) -> Region {
    let [t1, t2] = t_star(arm, d);
    let alpha1 = sign_index(psi(arm, d));
    let alpha2 = sign_index(d[1]);
    if d == [0.0, 0.0] {
        Region::Start
    } else if (t1 - t2).abs() <= PHI0_RTOL * t1.max(t2) {
        Region::Phi0 {
            alpha: alpha1,
            beta: alpha2,
        }
    } else if t1 > t2 {
        Region::Phi1 { alpha: alpha1 }
    } else {
        Region::Phi2 { alpha: alpha2 }
    }
}

/// Closed-form switching times of `mode` at `l = 0`, or the nearest feasible guess when
/// the mode has no exact solution there (its times clamped into `0 ≤ t2 ≤ t3 ≤ T`).
///
/// Mode (3.1)(1) (M1 once): `T = T1*`, `t1 = T/2`, `t2,3 = (−1)^β I2 Δφ2ᵀ / T + T/4, 3T/4`
/// (2.13). Mode (3.1)(2) (M2 once): `T = T2*`, `t1 = T/2`,
/// `t2,3 = (−1)^β ψ / (M1⁰ T) + T/4, 3T/4` (2.15).
pub fn mode_times(arm: &Arm, d: [f64; 2], mode: Mode) -> SwitchTimes {
    let [ts1, ts2] = t_star(arm, d);
    let (t_once, q) = match mode.kind {
        OneSwitch::M1 => (ts1, arm.i2() * d[1]),
        OneSwitch::M2 => (ts2, psi(arm, d) / arm.m1_max()),
    };
    let t = if exact(arm, d, mode) {
        t_once
    } else {
        ts1.max(ts2)
    };
    if t == 0.0 {
        return SwitchTimes::default();
    }
    let sb = if mode.beta == 0 { 1.0 } else { -1.0 };
    let t2 = (sb * q / t + 0.25 * t).clamp(0.0, 0.5 * t);
    SwitchTimes {
        t1: 0.5 * t,
        t2,
        t3: t2 + 0.5 * t,
        t_final: t,
    }
}

/// A starting guess for `mode` at `l ≠ 0`: the closed form of section 2 for the arm
/// with its mass matrix frozen at `δ̄`, the mean of `φ1 − φ2` at start and target.
///
/// With `D(δ̄)` constant, (1.1) without its velocity terms reads `S⁻¹ D φ'' = M`
/// (`S = [[1, −1], [0, 1]]`), which is section 2 with `ψ → q1 = (J1 + l c) Δφ1 +
/// (I2 + l c) Δφ2` and `I2 Δφ2 → q2 = l c Δφ1 + I2 Δφ2`. At `l = 0` it is [`mode_times`].
pub fn frozen_guess(arm: &Arm, e: &Endpoints, mode: Mode) -> SwitchTimes {
    let d = e.displacement();
    if arm.l() == 0.0 {
        return mode_times(arm, d, mode);
    }
    let x0 = e.x0();
    let xt = e.x_target();
    let c = (0.5 * ((x0[0] - x0[2]) + (xt[0] - xt[2]))).cos();
    let lc = arm.l() * c;
    let q1 = (arm.j1() + lc) * d[0] + (arm.i2() + lc) * d[1];
    let q2 = lc * d[0] + arm.i2() * d[1];
    // The equivalent section-2 problem: an arm with I1 = 0 whose ψ and I2 Δφ2 are q1, q2.
    let equivalent = Arm::new(0.0, 1.0, 0.0, arm.m1_max()).expect("valid");
    mode_times(&equivalent, [q1 - q2, q2], mode)
}

/// True when `mode` solves the linear problem exactly at `d` (its region and sign).
pub fn exact(arm: &Arm, d: [f64; 2], mode: Mode) -> bool {
    let [ts1, ts2] = t_star(arm, d);
    let tol = PHI0_RTOL * ts1.max(ts2);
    match mode.kind {
        OneSwitch::M1 => ts1 + tol >= ts2 && mode.alpha == sign_index(psi(arm, d)),
        OneSwitch::M2 => ts2 + tol >= ts1 && mode.alpha == sign_index(d[1]),
    }
}

/// The time-optimal solution at `l = 0` for these endpoints: the mode of the region
/// (its first, `β = α`; both β take the same T here) and its times.
///
/// ```
/// use regionmap::{linear, model::{Arm, Endpoints}};
/// // (4.5): t1 = 1, t2 = 5/6, t3 = 11/6, T = 2.
/// let arm = Arm::new(1.0 / 3.0, 1.0 / 3.0, 0.0, 2.0).unwrap();
/// let (_, t) = linear::optimal(&arm, &Endpoints::from_origin([1.0, 2.0]));
/// assert!((t.t2 - 5.0 / 6.0).abs() < 1e-15 && (t.t_final - 2.0).abs() < 1e-15);
/// ```
pub fn optimal(arm: &Arm, e: &Endpoints) -> (Mode, SwitchTimes) {
    let d = e.displacement();
    let mode = region(arm, d).modes()[0];
    (mode, mode_times(arm, d, mode))
}
