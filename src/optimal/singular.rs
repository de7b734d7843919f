//! Singular arcs: where the time-optimal control of one drive is not bang-bang.
//!
//! On a singular arc of drive `d` the switching function vanishes identically,
//! `σ_d ≡ 0`, so `σ_d' = σ_d'' = 0` too. `σ_d'` does not depend on `M_d` (the Lie bracket
//! `[b_d, b_d]` vanishes) and `σ_d'' = A + B·M_d` is affine in it, which gives the
//! singular torque `M_d = −A/B` as a feedback of state and costate (order 1). The
//! derivatives are exact: forward-mode dual numbers, nested three deep, through the
//! dynamics (1.1) and the costate equation `λ' = −∂H/∂x`.
//!
//! The singular extremal is found by indirect shooting on `(x, λ)` from a relay control
//! whose switchings bunch up (the chattering approach of a singular arc): unknowns
//! `λ(0)`, `T`, the bang switching times, the entry and exit times; conditions: the end
//! state (3.2), `σ = 0` at each switching time, `σ_d = σ_d' = 0` at the entry, and the
//! normalisation `H(0) = 1`. Newton with a finite-difference Jacobian and backtracking.
//! The result is checked by re-simulation at the verification tolerance: end conditions,
//! signs of σ on the bang arcs, `|M_d| ≤ M_d⁰` on the arc, `H` constant, and the
//! generalised Legendre–Clebsch (Kelley) condition `B ≥ 0`. Where the singular torque of
//! a solution leaves `±M_d⁰` at an end of its arc, that end is cut off as a bang arc and
//! the shape solved again.

// Stage-like index formulas read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector};

use super::certificate::{Certificate, CostateSample, PmpStatus, SwitchWindows, hamiltonian_drift};
use super::options::{OptimumOptions, RESTORE_SLACK};
use crate::control::{ArcKind, Control, DriveArc, Piece, Relay, Structure};
use crate::integrate::dop853::{self, Flow, Options, Rhs};
use crate::integrate::verification_tol;
use crate::integrate::{IntegrationError, Tolerance};
use crate::model::dynamics::{self, Dual, Scalar};
use crate::model::{Arm, Endpoints};
use crate::numerics::{backtrack, max_abs, min_norm_solve};

fn split<S: Scalar>(z: &[S; 8]) -> ([S; 4], [S; 4]) {
    ([z[0], z[1], z[2], z[3]], [z[4], z[5], z[6], z[7]])
}

fn hamiltonian<S: Scalar>(arm: &Arm, x: &[S; 4], lam: &[S; 4], m: &[S; 2]) -> S {
    dynamics::hamiltonian(arm, x, lam, m)
}

/// `z' = (f, −∂H/∂x)` on `z = (x, λ)`.
pub(super) fn flow<S: Scalar>(arm: &Arm, z: &[S; 8], m: &[S; 2]) -> [S; 8] {
    let (x, lam) = split(z);
    let f = dynamics::rhs(arm, &x, m);
    let g = dynamics::costate_rhs(arm, &x, &lam, m);
    [f[0], f[1], f[2], f[3], g[0], g[1], g[2], g[3]]
}

/// `σ_d = ∂H/∂M_d = b_dᵀ λ` on `z = (x, λ)`.
fn sigma<S: Scalar>(arm: &Arm, z: &[S; 8], d: usize) -> S {
    let (x, lam) = split(z);
    dynamics::switching_function(arm, &x, &lam, d)
}

/// `σ_d'` along `z' = flow(z, M)` (independent of `M_d`).
fn sigma_dot<S: Scalar>(arm: &Arm, z: &[S; 8], m: &[S; 2], d: usize) -> S {
    let f = flow(arm, z, m);
    let zd: [Dual<S>; 8] = std::array::from_fn(|i| Dual { v: z[i], d: f[i] });
    sigma(arm, &zd, d).d
}

/// `σ_d''` along `z' = flow(z, M)`.
fn sigma_ddot<S: Scalar>(arm: &Arm, z: &[S; 8], m: &[S; 2], d: usize) -> S {
    let f = flow(arm, z, m);
    let zd: [Dual<S>; 8] = std::array::from_fn(|i| Dual { v: z[i], d: f[i] });
    sigma_dot(arm, &zd, &m.map(Dual::c), d).d
}

/// `σ_d'''` along `z' = flow(z, M)`, the torques held.
fn sigma_d3<S: Scalar>(arm: &Arm, z: &[S; 8], m: &[S; 2], d: usize) -> S {
    let f = flow(arm, z, m);
    let zd: [Dual<S>; 8] = std::array::from_fn(|i| Dual { v: z[i], d: f[i] });
    sigma_ddot(arm, &zd, &m.map(Dual::c), d).d
}

/// `σ_d''''` along `z' = flow(z, M)`, the torques held.
pub(super) fn sigma_d4<S: Scalar>(arm: &Arm, z: &[S; 8], m: &[S; 2], d: usize) -> S {
    let f = flow(arm, z, m);
    let zd: [Dual<S>; 8] = std::array::from_fn(|i| Dual { v: z[i], d: f[i] });
    sigma_d3(arm, &zd, &m.map(Dual::c), d).d
}

/// The singular torque of drive `d` at `z` (the other drive's torque in `m`) and the
/// Kelley coefficient `B = ∂σ_d''/∂M_d`: `M_d = −A/B` from `σ_d'' = A + B M_d = 0`.
pub(super) fn singular_torque(arm: &Arm, z: &[f64; 8], m: [f64; 2], d: usize) -> (f64, f64) {
    affine_root(|md| {
        let mut m0 = m;
        m0[d] = md;
        sigma_ddot(arm, z, &m0, d)
    })
}

/// `(−A/B, B)` of `g(M_d) = A + B·M_d`, from `g(1)` and `g(−1)`: an odd `g` (the mirrored
/// state, `g(−z; M) = −g(z; −M)`) gives exactly `−A` and the same `B`, so mirrored
/// targets get mirrored singular torques.
pub(super) fn affine_root(g: impl Fn(f64) -> f64) -> (f64, f64) {
    let (gp, gm) = (g(1.0), g(-1.0));
    let (a, b) = (0.5 * (gp + gm), 0.5 * (gp - gm));
    (-a / b, b)
}

/// A singular arc of the time-optimal control.
#[derive(Debug, Clone, PartialEq)]
pub struct SingularArc {
    /// The drive, 1 or 2.
    pub drive: usize,
    /// Entry time.
    pub t_entry: f64,
    /// Exit time.
    pub t_exit: f64,
    /// Sign of the drive's bang arc before the entry.
    pub sign_before: i8,
    /// Sign of the drive's bang arc after the exit.
    pub sign_after: i8,
    /// Smallest and largest singular torque on the arc (within `±M_d⁰`).
    pub torque_range: [f64; 2],
    /// Smallest Kelley coefficient `∂σ_d''/∂M_d` on the arc, normalised like σ (`≥ 0`
    /// is the generalised Legendre–Clebsch condition).
    pub kelley_min: f64,
}

/// A control with one singular arc: bang-bang elsewhere.
#[derive(Debug, Clone, PartialEq)]
pub struct SingularControl {
    /// Torque limits `(M1⁰, M2⁰)`.
    pub limits: [f64; 2],
    /// Sign of each drive's first arc.
    pub first_sign: [i8; 2],
    /// Bang switching instants of each drive (for the singular drive: those before the
    /// entry and after the exit).
    pub switches: [Vec<f64>; 2],
    /// The singular arc.
    pub arc: SingularArc,
    /// Final time T.
    pub t_final: f64,
    /// `λ(0)`, normalised to `H = 1`.
    pub lambda0: [f64; 4],
}

impl SingularArc {
    /// The arc of the mirrored control: the signs of the bang arcs and the torques
    /// negated, the Kelley coefficient (`σ` and `M` both flip) the same.
    pub fn mirrored(&self) -> Self {
        Self {
            sign_before: -self.sign_before,
            sign_after: -self.sign_after,
            torque_range: [-self.torque_range[1], -self.torque_range[0]],
            ..self.clone()
        }
    }

    /// How the optimum's note writes its torques, here and on the mirrored arc.
    pub(crate) fn torque_texts(&self) -> [String; 2] {
        let text = |r: [f64; 2]| format!("(torque {:.4} … {:.4})", r[0], r[1]);
        [text(self.torque_range), text(self.mirrored().torque_range)]
    }

    /// How the certificate's reason writes its torques, here and on the mirrored arc.
    fn singular_range_texts(&self) -> [String; 2] {
        let text = |r: [f64; 2]| format!("]: [{:.4}, {:.4}]", r[0], r[1]);
        [text(self.torque_range), text(self.mirrored().torque_range)]
    }
}

impl SingularControl {
    /// The mirrored control `M → −M` at the mirrored target: the first signs and `λ(0)`
    /// negated, the same times.
    pub fn mirrored(&self) -> Self {
        Self {
            first_sign: self.first_sign.map(|s| -s),
            arc: self.arc.mirrored(),
            lambda0: self.lambda0.map(|v| -v),
            ..self.clone()
        }
    }

    /// The switching structure: each drive's bang signs, and `s` where the arc is.
    pub fn structure(&self) -> Structure {
        let d = self.arc.drive - 1;
        let drives = std::array::from_fn(|k| {
            let sign = |v: i8| if v >= 0 { Piece::Plus } else { Piece::Minus };
            let flip = |p: Piece| {
                if p == Piece::Plus {
                    Piece::Minus
                } else {
                    Piece::Plus
                }
            };
            let mut v = vec![sign(self.first_sign[k])];
            for &s in &self.switches[k] {
                if k == d && s > self.arc.t_entry && !v.contains(&Piece::Singular) {
                    v.push(Piece::Singular);
                    v.push(sign(self.arc.sign_after));
                }
                let last = *v.last().expect("not empty");
                v.push(flip(last));
            }
            if k == d && !v.contains(&Piece::Singular) {
                v.push(Piece::Singular);
                v.push(sign(self.arc.sign_after));
            }
            v
        });
        Structure { drives }
    }

    /// Sign changes of each drive's bang parts, counting a passage through the singular
    /// arc from one sign to the other as one (the count a direct transcription sees).
    pub fn switch_counts(&self) -> [usize; 2] {
        let mut c = [self.switches[0].len(), self.switches[1].len()];
        if self.arc.sign_before != self.arc.sign_after {
            c[self.arc.drive - 1] += 1;
        }
        c
    }
}

/// The singular extremal found, with its check.
#[derive(Debug, Clone, PartialEq)]
pub struct SingularSolution {
    /// The control.
    pub control: SingularControl,
    /// `max |(3.2)|` by re-simulation at the verification tolerance.
    pub residual: f64,
    /// The check, in the form of a relay certificate: `null_residual` holds the largest
    /// switching-condition residual of the shooting, `conditioning` the condition number
    /// of its Jacobian.
    pub certificate: Certificate,
    /// Newton iterations.
    pub iterations: usize,
}

/// The unknowns' layout and the arc structure.
#[derive(Debug, Clone)]
struct Shape {
    d: usize,
    first: [i8; 2],
    exit_sign: i8,
    limits: [f64; 2],
    n_before: usize,
    n_after: usize,
    n_other: usize,
}

/// Unknowns: `λ(0)` (0..4), `T` (4), entry (5), exit (6), the singular drive's
/// switches before the entry then after the exit, then the other drive's.
impl Shape {
    fn n(&self) -> usize {
        7 + self.n_before + self.n_after + self.n_other
    }
    fn own<'p>(&self, p: &'p [f64]) -> (&'p [f64], &'p [f64]) {
        let a = 7 + self.n_before;
        (&p[7..a], &p[a..a + self.n_after])
    }
    /// Sign of the singular drive's bang arc before the entry.
    fn entry_sign(&self) -> i8 {
        flipped(self.first[self.d], self.n_before)
    }
    fn other<'p>(&self, p: &'p [f64]) -> &'p [f64] {
        &p[7 + self.n_before + self.n_after..]
    }
    /// The switching instants of each drive's bang arcs at `p`.
    fn switches(&self, p: &[f64]) -> [Vec<f64>; 2] {
        let (d, (before, after)) = (self.d, self.own(p));
        let mut switches = [Vec::new(), Vec::new()];
        switches[d] = before.iter().chain(after).copied().collect();
        switches[1 - d] = self.other(p).to_vec();
        switches
    }
    fn ordered(&self, p: &[f64]) -> bool {
        let (t, te, tx) = (p[4], p[5], p[6]);
        let (before, after) = self.own(p);
        let inc = |v: &[f64]| v.windows(2).all(|w| w[0] < w[1]);
        let other = self.other(p);
        t > 0.0
            && 0.0 < te
            && te < tx
            && tx < t
            && inc(before)
            && inc(after)
            && inc(other)
            && before.iter().all(|&s| 0.0 < s && s < te)
            && after.iter().all(|&s| tx < s && s < t)
            && other.iter().all(|&s| 0.0 < s && s < t)
    }
    /// Torques on the arc around `t` (`None` for the singular drive on its arc).
    fn torque(&self, p: &[f64], t: f64) -> [Option<f64>; 2] {
        let (te, tx) = (p[5], p[6]);
        let (before, after) = self.own(p);
        let flips = |v: &[f64]| v.iter().filter(|&&s| s <= t).count();
        let level = |sign: i8, k: usize, lim: f64| {
            let s = if k.is_multiple_of(2) { 1.0 } else { -1.0 };
            s * f64::from(sign) * lim
        };
        let o = 1 - self.d;
        let mut m = [None; 2];
        m[o] = Some(level(self.first[o], flips(self.other(p)), self.limits[o]));
        m[self.d] = if t < te {
            Some(level(
                self.first[self.d],
                flips(before),
                self.limits[self.d],
            ))
        } else if t < tx {
            None
        } else {
            Some(level(self.exit_sign, flips(after), self.limits[self.d]))
        };
        m
    }
}

pub(super) struct ZFlow<'a> {
    arm: &'a Arm,
    m: [Option<f64>; 2],
    d: usize,
    /// The singular torque is saturated at `±lim` (a converged arc stays inside; a poor
    /// guess would otherwise make the flow stiff).
    lim: f64,
}

/// Integrator options of the state–costate flow (the error of all eight components
/// counts), starting with step `h`.
pub(super) fn z_options(tol: Tolerance, h: f64) -> Options {
    Options {
        tol,
        n_err: 0,
        h0: h,
        max_steps: MAX_STEPS,
        ..Options::default()
    }
}

impl<'a> ZFlow<'a> {
    /// The flow with both torques held at `m`.
    pub(super) fn held(arm: &'a Arm, m: [f64; 2]) -> Self {
        Self {
            arm,
            m: m.map(Some),
            d: 0,
            lim: f64::INFINITY,
        }
    }

    /// The flow of `shape` under the torques `m` (`None`: that drive's singular torque).
    fn of(arm: &'a Arm, shape: &Shape, m: [Option<f64>; 2]) -> Self {
        Self {
            arm,
            m,
            d: shape.d,
            lim: shape.limits[shape.d],
        }
    }

    /// Torques, Kelley coefficient and the unsaturated singular torque (NaN off the arc).
    fn torques(&self, z: &[f64; 8]) -> ([f64; 2], f64, f64) {
        let o = 1 - self.d;
        let mut m = [0.0; 2];
        m[o] = self.m[o].unwrap_or(0.0);
        match self.m[self.d] {
            Some(v) => {
                m[self.d] = v;
                (m, f64::NAN, f64::NAN)
            }
            None => {
                let (u, b) = singular_torque(self.arm, z, m, self.d);
                m[self.d] = u.clamp(-self.lim, self.lim);
                (m, b, u)
            }
        }
    }
}

impl Rhs<8> for ZFlow<'_> {
    fn eval(&self, _t: f64, y: &[f64; 8], dy: &mut [f64; 8]) {
        let (m, _, _) = self.torques(y);
        *dy = flow(self.arm, y, &m);
    }
}

/// What one shooting pass records.
struct Pass {
    residual: Vec<f64>,
    samples: Vec<ShotSample>,
}

/// One sample of [`shoot`]: time, `(x, λ)`, and the torques (`None` for the singular
/// drive on its arc).
type ShotSample = (f64, [f64; 8], [Option<f64>; 2]);

/// Integrates from `(x0, λ(0))` over the arcs of `p`; records the conditions and, when
/// `dt > 0`, samples at that spacing (and at every arc end).
fn shoot(
    arm: &Arm,
    e: &Endpoints,
    shape: &Shape,
    p: &[f64],
    tol: Tolerance,
    dt: f64,
) -> Option<Pass> {
    let t_final = p[4];
    let (te, tx) = (p[5], p[6]);
    // Events: (time, which condition: index of switch, or entry/exit/end markers).
    #[derive(Clone, Copy)]
    enum Ev {
        Switch(usize, usize), // (drive, index into the conditions)
        Entry,
        Exit,
        End,
    }
    let (before, after) = shape.own(p);
    let mut events: Vec<(f64, Ev)> = Vec::new();
    let mut k = 0;
    for &s in before.iter().chain(after) {
        events.push((s, Ev::Switch(shape.d, k)));
        k += 1;
    }
    for &s in shape.other(p) {
        events.push((s, Ev::Switch(1 - shape.d, k)));
        k += 1;
    }
    events.push((te, Ev::Entry));
    events.push((tx, Ev::Exit));
    events.push((t_final, Ev::End));
    events.sort_by(|a, b| a.0.total_cmp(&b.0));
    let x0 = e.x0();
    let mut z = [x0[0], x0[1], x0[2], x0[3], p[0], p[1], p[2], p[3]];
    let xf = e.x_target();
    let mut r = vec![0.0; shape.n()];
    let m0 = shape.torque(p, 0.0);
    let m_first = [m0[0].unwrap_or(0.0), m0[1].unwrap_or(0.0)];
    r[4] = hamiltonian(
        arm,
        &[z[0], z[1], z[2], z[3]],
        &[z[4], z[5], z[6], z[7]],
        &m_first,
    ) - 1.0;
    let mut samples = Vec::new();
    let mut t = 0.0;
    let mut h = 0.0;
    for &(te_k, ev) in &events {
        if te_k > t {
            let m = shape.torque(p, 0.5 * (t + te_k));
            let rhs = ZFlow::of(arm, shape, m);
            let opts = z_options(tol, h);
            let mut next_sample = if dt > 0.0 { t } else { f64::INFINITY };
            let end = dop853::integrate(&rhs, t, z, te_k, opts, dt > 0.0, |_, _, _, _, step| {
                if let Some(st) = step {
                    while next_sample < st.t1() && next_sample < te_k {
                        samples.push((next_sample, st.at(next_sample), m));
                        next_sample += dt;
                    }
                }
                Flow::Continue
            })
            .ok()?;
            h = end.h_next;
            z = end.y;
            if dt > 0.0 {
                samples.push((te_k, z, m));
            }
            t = te_k;
        }
        match ev {
            Ev::Switch(drive, k) => r[7 + k] = sigma(arm, &z, drive),
            Ev::Entry => {
                r[5] = sigma(arm, &z, shape.d);
                let m = shape.torque(p, te + 1e-12 * t_final.max(1.0));
                let mm = [m[0].unwrap_or(0.0), m[1].unwrap_or(0.0)];
                r[6] = sigma_dot(arm, &z, &mm, shape.d);
            }
            Ev::Exit => {}
            Ev::End => {
                for i in 0..4 {
                    r[i] = z[i] - xf[i];
                }
            }
        }
    }
    Some(Pass {
        residual: r,
        samples,
    })
}

/// The shooting layout and unknowns of a solved singular control.
fn layout(c: &SingularControl) -> (Shape, Vec<f64>) {
    let d = c.arc.drive - 1;
    let own = &c.switches[d];
    let n_before = own.iter().filter(|&&s| s < c.arc.t_entry).count();
    let shape = Shape {
        d,
        first: c.first_sign,
        exit_sign: c.arc.sign_after,
        limits: c.limits,
        n_before,
        n_after: own.len() - n_before,
        n_other: c.switches[1 - d].len(),
    };
    let mut p: Vec<f64> = c.lambda0.to_vec();
    p.extend([c.t_final, c.arc.t_entry, c.arc.t_exit]);
    p.extend_from_slice(own);
    p.extend_from_slice(&c.switches[1 - d]);
    (shape, p)
}

/// One row of a simulated singular control: time, state, torques applied.
pub(crate) type Row = (f64, [f64; 4], [f64; 2]);

/// A simulated singular control: rows, and the torques at the end of each piece between
/// consecutive boundaries (before what happens there).
struct Simulation {
    rows: Vec<Row>,
    ends: Vec<(f64, [f64; 2])>,
}

/// Integrates `(x, λ)` with the singular torque as feedback over the arcs of `c`, with a
/// row at every arc boundary (torques just after it; at T those of the last arcs) and at
/// each of `times` strictly inside an arc.
fn simulate(
    arm: &Arm,
    e: &Endpoints,
    c: &SingularControl,
    times: &[f64],
    tol: Tolerance,
) -> Result<Simulation, IntegrationError> {
    let (shape, p) = layout(c);
    let mut cuts: Vec<f64> = vec![0.0, c.arc.t_entry, c.arc.t_exit, c.t_final];
    cuts.extend(c.switches.iter().flatten().copied());
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let x0 = e.x0();
    let mut z = [x0[0], x0[1], x0[2], x0[3], p[0], p[1], p[2], p[3]];
    let mut rows = Vec::new();
    let mut ends = Vec::new();
    let mut h = 0.0;
    let state = |z: &[f64; 8]| [z[0], z[1], z[2], z[3]];
    let mut last = [0.0; 2];
    for w in cuts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let rhs = ZFlow::of(arm, &shape, shape.torque(&p, 0.5 * (a + b)));
        rows.push((a, state(&z), rhs.torques(&z).0));
        let inner: Vec<f64> = times.iter().copied().filter(|&t| t > a && t < b).collect();
        let mut next = 0;
        let opts = z_options(tol, h);
        let end = dop853::integrate(&rhs, a, z, b, opts, true, |_, _, _, _, step| {
            if let Some(st) = step {
                while next < inner.len() && inner[next] <= st.t1() {
                    let zt = st.at(inner[next]);
                    rows.push((inner[next], state(&zt), rhs.torques(&zt).0));
                    next += 1;
                }
            }
            Flow::Continue
        })?;
        h = end.h_next;
        z = end.y;
        last = rhs.torques(&z).0;
        ends.push((b, last));
    }
    rows.push((c.t_final, state(&z), last));
    Ok(Simulation { rows, ends })
}

impl SingularSolution {
    /// The singular extremal at the mirrored target (from the start (0, 0)).
    pub fn mirrored(&self) -> Self {
        let mut certificate = self.certificate.mirrored();
        let [from, to] = self.control.arc.singular_range_texts();
        certificate.reason = certificate.reason.map(|r| r.replace(&from, &to));
        Self {
            control: self.control.mirrored(),
            certificate,
            ..self.clone()
        }
    }

    /// The time histories of the singular extremal (rotated frame of (1.6)): rows at
    /// `0, dt, 2dt, …`, at every switching instant, at the arc's entry and exit and at T;
    /// on the arc the torque is the singular feedback `−A/B` at that instant, elsewhere
    /// the bang value just after each switch (at T, that of the last arc).
    pub fn rows(
        &self,
        arm: &Arm,
        e: &Endpoints,
        dt: f64,
        tol: Tolerance,
    ) -> Result<Vec<Row>, IntegrationError> {
        let n = (self.control.t_final / dt).floor() as usize;
        let times: Vec<f64> = (1..=n).map(|k| k as f64 * dt).collect();
        simulate(arm, e, &self.control, &times, tol).map(|s| s.rows)
    }

    /// The control as data: bang arcs, and the singular arc's torque tabulated at `n + 1`
    /// evenly spaced instants, `n` doubled (from 32) until integrating the state under the
    /// linear interpolant of the table meets the target within `aim` (or `n = 8192`).
    /// Returns the control and the end-point error it reaches.
    pub fn tabulated(
        &self,
        arm: &Arm,
        e: &Endpoints,
        tol: Tolerance,
        aim: f64,
    ) -> Result<(Control, f64), IntegrationError> {
        let c = &self.control;
        let (te, tx) = (c.arc.t_entry, c.arc.t_exit);
        let mut n = 32;
        loop {
            let times: Vec<f64> = (1..n)
                .map(|k| te + (tx - te) * k as f64 / n as f64)
                .collect();
            let sim = simulate(arm, e, c, &times, tol)?;
            let control = control_of(c, &sim);
            let x = crate::integrate::end_state(arm, e.x0(), &control, tol)?;
            let err = e.miss(&x);
            if err <= aim || n >= 8192 {
                return Ok((control, err));
            }
            n *= 2;
        }
    }
}

/// The [`Control`] of `c`, its singular torque tabulated at the rows on the arc (and the
/// torque reached at its exit).
fn control_of(c: &SingularControl, sim: &Simulation) -> Control {
    let (shape, p) = layout(c);
    let d = shape.d;
    let (te, tx) = (c.arc.t_entry, c.arc.t_exit);
    let mut arcs = Vec::new();
    for k in 0..2 {
        let mut cuts: Vec<f64> = vec![0.0, c.t_final];
        cuts.extend(c.switches[k].iter().copied());
        if k == d {
            cuts.extend([te, tx]);
        }
        cuts.sort_by(f64::total_cmp);
        cuts.dedup();
        for w in cuts.windows(2) {
            let (a, b) = (w[0], w[1]);
            let kind = match shape.torque(&p, 0.5 * (a + b))[k] {
                Some(torque) => ArcKind::Bang { torque },
                None => {
                    // Where the other drive switches on the arc the singular torque
                    // jumps: both values, the one before first.
                    let end_at = |t: f64| sim.ends.iter().find(|e| e.0 == t).map(|e| e.1[d]);
                    let mut samples: Vec<[f64; 2]> = Vec::new();
                    for r in sim.rows.iter().filter(|r| r.0 >= a && r.0 < b) {
                        if let Some(m) = end_at(r.0).filter(|_| r.0 > a) {
                            samples.push([r.0, m]);
                        }
                        samples.push([r.0, r.2[d]]);
                    }
                    if let Some(m) = end_at(b) {
                        samples.push([b, m]);
                    }
                    ArcKind::Singular { samples }
                }
            };
            arcs.push(DriveArc {
                drive: k + 1,
                from: a,
                to: b,
                kind,
            });
        }
    }
    Control::new(c.limits, c.t_final, arcs)
}

/// Newton iterations of the shooting.
const MAX_NEWTON: usize = 15;

/// Consecutive Newton steps that each leave more than a quarter of the residual after
/// which the shooting gives up, from a bunch of switchings: a slow start there means the
/// bunch is no singular arc of that structure (or the guess is off).
const SLOW_STEPS: usize = 3;

/// [`SLOW_STEPS`] for a structure repaired from a solved one ([`with_saturated_ends`]):
/// its guess is that solution with an end of the arc moved to where the torque crosses
/// its bound, and Newton may take several damped steps before its quadratic phase
/// (l = 0.2, (3.770, −6.074) on the 61×61 lattice: six steps that each keep 0.14 … 0.46
/// of the residual, then four of quadratic convergence).
const REPAIR_SLOW_STEPS: usize = 8;

/// Step limit of one arc of the shooting (a regular one takes a few hundred).
const MAX_STEPS: usize = 5000;

/// The run of `drive`'s switchings around `t` whose gaps are below `0.1·T`, when it has
/// at least two switchings: `(first index, last index)`.
pub(super) fn cluster(u: &Relay, drive: usize, t: f64) -> Option<(usize, usize)> {
    let sw = u.switches(drive);
    if sw.len() < 2 {
        return None;
    }
    let gap = 0.1 * u.t_final();
    // The switching nearest to t.
    let mid = (0..sw.len()).min_by(|&a, &b| (sw[a] - t).abs().total_cmp(&(sw[b] - t).abs()))?;
    let (mut lo, mut hi) = (mid, mid);
    while lo > 0 && sw[lo] - sw[lo - 1] < gap {
        lo -= 1;
    }
    while hi + 1 < sw.len() && sw[hi + 1] - sw[hi] < gap {
        hi += 1;
    }
    (hi > lo).then_some((lo, hi))
}

/// How much longer than the median gap of the rest a gap at an end of a [`cluster`] must
/// be for [`tight_cluster`] to cut it off.
const LONE_GAP: f64 = 4.0;

/// The [`cluster`] `(lo, hi)` of `drive`'s switchings around `t`, without switchings at
/// its ends that lie apart from the rest (a gap more than [`LONE_GAP`] times the median
/// of the others: a bang arc between them, not part of the bunch); `t`'s nearest
/// switching stays in. At least three switchings remain.
fn tight_cluster(
    u: &Relay,
    drive: usize,
    t: f64,
    (mut lo, mut hi): (usize, usize),
) -> (usize, usize) {
    let sw = u.switches(drive);
    let near = |k: usize| (sw[k] - t).abs();
    let median = |a: usize, b: usize| {
        let mut g: Vec<f64> = (a..b).map(|k| sw[k + 1] - sw[k]).collect();
        g.sort_by(f64::total_cmp);
        g[g.len() / 2]
    };
    while hi - lo >= 3 {
        if sw[lo + 1] - sw[lo] > LONE_GAP * median(lo + 1, hi) && near(lo) > near(lo + 1) {
            lo += 1;
        } else if sw[hi] - sw[hi - 1] > LONE_GAP * median(lo, hi - 1) && near(hi) > near(hi - 1) {
            hi -= 1;
        } else {
            break;
        }
    }
    (lo, hi)
}

/// Tries to replace the chattering part of the relay control `u` (switchings bunching
/// up where its certificate `c` finds the largest violation) by a singular arc, and
/// solves for the singular extremal, starting from the certificate's costate; where
/// that gives no extremal, again with the run's lone end switchings left out of the arc
/// (a gap more than 4 times the median of the rest), and where the whole run gives an
/// arc that is no extremal, with one switching left out at either end or both
/// (the private `cuts`). `None` when there is no such cluster, Newton fails, or the
/// ordering of the times breaks. The result carries its own certificate; check its
/// status.
/// [`super::optimize`] calls this where its relay search ends in chattering (not where
/// the switchings bunch on an arc of order 2).
///
/// ```
/// use regionmap::{model::{Arm, Endpoints}, optimal, pipeline::Problem};
/// // At l = 0.5, target (1, −3), M1 is singular on about [1.17, 1.48].
/// let arm = Arm::paper().with_l(0.5).unwrap();
/// let e = Endpoints::from_origin([1.0, -3.0]);
/// let t = Problem::builder().arm(arm).build().unwrap().solve(e.target).unwrap();
/// let best = t.answer.best().cloned().unwrap();
/// let u = best.mode.relay(&arm, best.times).unwrap();
/// let o = optimal::optimize(&arm, &e, &u, &Default::default()).unwrap();
/// let s = o.singular.as_ref().unwrap();
/// assert_eq!(s.control.arc.drive, 1);
/// assert_eq!(s.certificate.status, optimal::PmpStatus::Extremal);
/// assert!(o.t_final < o.control.t_final()); // below every relay control found
/// ```
pub fn singular_extremal(
    arm: &Arm,
    e: &Endpoints,
    u: &Relay,
    c: &Certificate,
    opts: &OptimumOptions,
) -> Option<SingularSolution> {
    let (drive, at) = c.violation_at?;
    let drive = drive - 1;
    let wide = cluster(u, drive, at)?;
    if c.hamiltonian.is_nan() || c.hamiltonian <= 0.0 {
        return None;
    }
    let certified = |s: &Option<SingularSolution>| {
        s.as_ref()
            .is_some_and(|s| s.certificate.status == PmpStatus::Extremal)
    };
    let first = extremal_on(arm, e, u, c, drive, wide, opts);
    if certified(&first) {
        return first;
    }
    // The bunch without its lone end switchings, where the whole run gave no extremal.
    let tight = tight_cluster(u, drive, at, wide);
    if tight != wide {
        let second = extremal_on(arm, e, u, c, drive, tight, opts);
        if certified(&second) {
            return second;
        }
    }
    // Where the whole run does give an arc, only not an extremal: its ends one by one.
    if first.is_some() {
        for run in cuts(wide, tight) {
            let s = extremal_on(arm, e, u, c, drive, run, opts);
            if certified(&s) {
                return s;
            }
        }
    }
    first
}

/// The runs of switchings `(lo, hi)` a singular arc is tried in place of after the
/// `wide` run and its `tight` part: `wide` with one switching left out at its start, at
/// its end, at both (a bang arc next to the singular one whose gap to the bunch is short
/// of [`LONE_GAP`] times the median), at least three switchings each, none of the two
/// tried already.
fn cuts(wide: (usize, usize), tight: (usize, usize)) -> Vec<(usize, usize)> {
    let (lo, hi) = wide;
    [(lo + 1, hi), (lo, hi - 1), (lo + 1, hi - 1)]
        .into_iter()
        .filter(|&run| run.1 >= run.0 + 2 && run != tight)
        .collect()
}

/// [`singular_extremal`] with the arc in place of `drive`'s switchings `lo..=hi` of `u`.
fn extremal_on(
    arm: &Arm,
    e: &Endpoints,
    u: &Relay,
    c: &Certificate,
    drive: usize,
    (lo, hi): (usize, usize),
    opts: &OptimumOptions,
) -> Option<SingularSolution> {
    let (lambda0, h0) = (c.lambda0, c.hamiltonian);
    let sw = u.switches(drive);
    let spacing = (sw[hi] - sw[lo]) / (hi - lo) as f64;
    let te = (sw[lo] - 0.5 * spacing).max(0.5 * sw[lo]);
    // Generically a short bang arc follows the exit even when the chattering runs up to T.
    let tx = (sw[hi] + 0.5 * spacing).min(0.5 * (sw[hi] + u.t_final()));
    let first = u.first_sign();
    let shape = Shape {
        d: drive,
        first,
        exit_sign: flipped(first[drive], hi + 1),
        limits: u.limits(),
        n_before: lo,
        n_after: sw.len() - hi - 1,
        n_other: u.switches(1 - drive).len(),
    };
    let mut p: Vec<f64> = lambda0.iter().map(|v| v / h0).collect();
    p.push(u.t_final());
    p.push(te);
    p.push(tx);
    p.extend_from_slice(&sw[..lo]);
    p.extend_from_slice(&sw[hi + 1..]);
    p.extend_from_slice(u.switches(1 - drive));
    if !shape.ordered(&p) {
        return None;
    }
    let s = solve_shape(arm, e, &shape, p, opts, SLOW_STEPS)?;
    Some(with_saturated_ends(arm, e, s, opts))
}

/// A bang sign `s` after `k` switchings.
fn flipped(s: i8, k: usize) -> i8 {
    if k.is_multiple_of(2) { s } else { -s }
}

/// The spacing of the samples a checking pass records over `[0, t_final]`.
fn sample_step(t_final: f64, opts: &OptimumOptions) -> f64 {
    t_final / (opts.certify.samples_per_unit * t_final).max(64.0)
}

/// Rounds in which a singular solution whose torque leaves its bounds is re-solved with
/// its saturated ends cut ([`saturated_ends`]).
const SATURATION_REPAIRS: usize = 2;

/// Where the singular torque of `s` leaves `±M_d⁰` at an end of its arc, that end is cut
/// off the arc ([`saturated_ends`]) and the shape re-solved, for up to
/// [`SATURATION_REPAIRS`] rounds: the first extremal found, else `s` as it was.
fn with_saturated_ends(
    arm: &Arm,
    e: &Endpoints,
    s: SingularSolution,
    opts: &OptimumOptions,
) -> SingularSolution {
    let mut current = s.clone();
    for _ in 0..SATURATION_REPAIRS {
        let (shape, p) = layout(&current.control);
        let mut next = None;
        for (shape, p) in saturated_ends(arm, e, &shape, &p, opts) {
            let Some(n) = solve_shape(arm, e, &shape, p, opts, REPAIR_SLOW_STEPS) else {
                continue;
            };
            if n.certificate.status == PmpStatus::Extremal {
                return n;
            }
            next.get_or_insert(n);
        }
        let Some(n) = next else { break };
        current = n;
    }
    s
}

/// Shapes and unknowns of `p` with each end of its arc where the singular torque lies
/// beyond `±M_d⁰` cut off the arc, which then begins (ends) where the torque crosses into
/// the bounds: first with the cut part a bang arc at that bound (the drive switches at
/// the old entry or exit where the signs differ), then with it a bang arc of the
/// neighbouring arc's sign, then at the bound again with that switch started halfway
/// along the cut part (at the old entry or exit σ_d = σ_d' = 0: a double zero, from
/// which Newton can fail to place the switch). None where neither end is saturated, or
/// the whole arc is.
fn saturated_ends(
    arm: &Arm,
    e: &Endpoints,
    shape: &Shape,
    p: &[f64],
    opts: &OptimumOptions,
) -> Vec<(Shape, Vec<f64>)> {
    let (t_final, te, tx) = (p[4], p[5], p[6]);
    let dt = sample_step(t_final, opts);
    let Some(pass) = shoot(arm, e, shape, p, opts.tol, dt) else {
        return Vec::new();
    };
    let d = shape.d;
    let lim = shape.limits[d];
    let arc: Vec<(f64, f64)> = pass
        .samples
        .iter()
        .filter(|(_, _, m)| m[d].is_none())
        .map(|(t, z, m)| (*t, ZFlow::of(arm, shape, *m).torques(z).2))
        .collect();
    let inside = |u: f64| u.abs() <= lim;
    let (Some(first_in), Some(last_in)) = (
        arc.iter().position(|&(_, u)| inside(u)),
        arc.iter().rposition(|&(_, u)| inside(u)),
    ) else {
        return Vec::new();
    };
    let (entry_out, exit_out) = (first_in > 0, last_in + 1 < arc.len());
    if !entry_out && !exit_out {
        return Vec::new();
    }
    let (before, after) = shape.own(p);
    let sign_before = shape.entry_sign();
    let sign = |u: f64| if u >= 0.0 { 1i8 } else { -1i8 };
    // Where the cut part's bound differs from the neighbouring arc's sign, the drive
    // switches between them.
    let entry_switch = entry_out && sign(arc[0].1) != sign_before;
    let exit_sign_cut = sign(arc[arc.len() - 1].1);
    let exit_switch = exit_out && exit_sign_cut != shape.exit_sign;
    // The cut part a bang arc at the bound (`at_bound`), such a switch the fraction `w`
    // of the way from the old end of the arc to the new.
    let cut = |at_bound: bool, w: f64| {
        let (mut before, mut after) = (before.to_vec(), after.to_vec());
        let (mut new_te, mut new_tx, mut exit_sign) = (te, tx, shape.exit_sign);
        if entry_out {
            new_te = arc[first_in].0;
            if at_bound && entry_switch {
                before.push(te + w * (new_te - te));
            }
        }
        if exit_out {
            new_tx = arc[last_in].0;
            if at_bound && exit_switch {
                after.insert(0, tx + w * (new_tx - tx));
                exit_sign = exit_sign_cut;
            }
        }
        let new_shape = Shape {
            exit_sign,
            n_before: before.len(),
            n_after: after.len(),
            ..shape.clone()
        };
        let mut q = p[..4].to_vec();
        q.extend([t_final, new_te, new_tx]);
        q.extend(before);
        q.extend(after);
        q.extend_from_slice(shape.other(p));
        new_shape.ordered(&q).then_some((new_shape, q))
    };
    let mut shapes: Vec<_> = [cut(true, 0.0), cut(false, 0.0)]
        .into_iter()
        .flatten()
        .collect();
    if entry_switch || exit_switch {
        shapes.extend(cut(true, 0.5));
    }
    shapes
}

/// The singular extremal `s` of a neighbouring target, continued to `e` by Newton from its
/// own unknowns (same structure). `None` where Newton fails; check the certificate.
pub fn continued_singular(
    arm: &Arm,
    e: &Endpoints,
    s: &SingularSolution,
    opts: &OptimumOptions,
) -> Option<SingularSolution> {
    let (shape, p) = layout(&s.control);
    if !shape.ordered(&p) {
        return None;
    }
    solve_shape(arm, e, &shape, p, opts, SLOW_STEPS)
}

/// The shooting unknowns `(λ(0), times)` with `λ(0)`, odd under the central symmetry,
/// times `o`: with `o` = [`Endpoints::orientation`], mirrored targets see the same
/// numbers (an involution).
fn oriented_unknowns(mut p: Vec<f64>, o: f64) -> Vec<f64> {
    p[..4].iter_mut().for_each(|x| *x *= o);
    p
}

/// The shooting residual (end state, `H − 1`, values of σ) with its entries odd under the
/// central symmetry, all but `H − 1` (index 4), times `o`, as [`oriented_unknowns`].
fn oriented_residual(mut r: Vec<f64>, o: f64) -> Vec<f64> {
    for (i, x) in r.iter_mut().enumerate() {
        if i != 4 {
            *x *= o;
        }
    }
    r
}

/// Newton on the shooting residual of `shape` from the unknowns `p`
/// ([`newton_on_shape`]), then the check; where the check's re-simulation misses the end
/// conditions, Newton again at the re-simulation's tolerance, and the better of the two.
/// `None` where the first Newton fails or is slow (`slow_steps`, [`SLOW_STEPS`]).
fn solve_shape(
    arm: &Arm,
    e: &Endpoints,
    shape: &Shape,
    p: Vec<f64>,
    opts: &OptimumOptions,
    slow_steps: usize,
) -> Option<SingularSolution> {
    let aim = 1e-2 * opts.residual_tol;
    let root = newton_on_shape(arm, e, shape, p, opts.tol, aim, slow_steps)?;
    let s = check(arm, e, shape, &root, opts)?;
    if s.residual <= opts.residual_tol {
        return Some(s);
    }
    // The re-simulation misses: solved again at its own tolerance (as `verified` restores
    // a relay there; near the mass matrix's bound the integration at 1e-12 ends some
    // 1e-8 off), aiming at a tenth of the bound.
    let tight = verification_tol(opts.tol);
    let polish = newton_on_shape(
        arm,
        e,
        shape,
        root.p,
        tight,
        0.1 * opts.residual_tol,
        slow_steps,
    );
    let better = polish.and_then(|mut q| {
        q.iterations += root.iterations;
        check(arm, e, shape, &q, opts)
    });
    Some(match better {
        Some(b) if b.residual < s.residual => b,
        _ => s,
    })
}

/// A root of a [`Shape`]'s shooting residual: its unknowns, the Newton iterations it took,
/// the Jacobian's conditioning and the largest switching-function residual.
struct ShapeRoot {
    p: Vec<f64>,
    iterations: usize,
    cond: f64,
    switch_residual: f64,
}

/// Newton on `shape`'s shooting residual from `p`, integrating at `tol`, to `aim`
/// (accepted within [`RESTORE_SLACK`] of it where it stalls); `None` where it fails or
/// converges slowly (`slow_steps` steps in a row that do not quarter the residual). It
/// works on the [`oriented_unknowns`] and [`oriented_residual`], so that its differences
/// and steps are the same for mirrored targets.
fn newton_on_shape(
    arm: &Arm,
    e: &Endpoints,
    shape: &Shape,
    p: Vec<f64>,
    tol: Tolerance,
    aim: f64,
    slow_steps: usize,
) -> Option<ShapeRoot> {
    let o = e.orientation();
    let eval = |p: &[f64]| -> Option<Vec<f64>> {
        if !shape.ordered(p) {
            return None;
        }
        let pass = shoot(arm, e, shape, &oriented_unknowns(p.to_vec(), o), tol, 0.0)?;
        Some(oriented_residual(pass.residual, o))
    };
    let mut p = oriented_unknowns(p, o);
    let mut r = eval(&p)?;
    let mut iterations = 0;
    let mut cond = f64::NAN;
    // Newton from a good guess converges in a few steps; a slow start means the cluster
    // is not a singular arc of this structure (or the guess is off): give up early.
    let mut slow = 0;
    for _ in 0..MAX_NEWTON {
        if max_abs(&r) <= aim {
            break;
        }
        iterations += 1;
        let jac = forward_jacobian(&eval, &p, &r)?;
        let (step, c) = min_norm_solve(&jac, &(-DVector::from_column_slice(&r)), 1e-14)?;
        cond = c;
        let r0 = max_abs(&r);
        // No step that lowers the residual: stalled (judged below).
        let Some((_, (q, rq))) = backtrack(11, |alpha| {
            let q: Vec<f64> = p
                .iter()
                .zip(step.iter())
                .map(|(a, b)| a + alpha * b)
                .collect();
            let rq = eval(&q)?;
            (max_abs(&rq) < r0).then_some((q, rq))
        }) else {
            break;
        };
        p = q;
        r = rq;
        slow = if max_abs(&r) > 0.25 * r0 { slow + 1 } else { 0 };
        if slow >= slow_steps {
            break;
        }
    }
    if max_abs(&r) > RESTORE_SLACK * aim {
        return None;
    }
    let switch_residual = max_abs(&r[4..]);
    Some(ShapeRoot {
        p: oriented_unknowns(p, o),
        iterations,
        cond,
        switch_residual,
    })
}

/// Forward-difference Jacobian of `eval` at `p` (where `eval(p) = r`), backward in a
/// column whose forward point breaks the ordering.
fn forward_jacobian(
    eval: &impl Fn(&[f64]) -> Option<Vec<f64>>,
    p: &[f64],
    r: &[f64],
) -> Option<DMatrix<f64>> {
    let n = p.len();
    let mut jac = DMatrix::zeros(r.len(), n);
    for j in 0..n {
        let h = 1e-7 * p[j].abs().max(1.0);
        let mut q = p.to_vec();
        q[j] += h;
        let (rq, sign) = match eval(&q) {
            Some(v) => (v, 1.0),
            None => {
                q[j] = p[j] - h;
                (eval(&q)?, -1.0)
            }
        };
        for i in 0..r.len() {
            jac[(i, j)] = sign * (rq[i] - r[i]) / h;
        }
    }
    Some(jac)
}

/// Re-simulates the shooting solution at the verification tolerance and certifies it.
#[allow(clippy::too_many_arguments)]
fn check(
    arm: &Arm,
    e: &Endpoints,
    shape: &Shape,
    root: &ShapeRoot,
    opts: &OptimumOptions,
) -> Option<SingularSolution> {
    let ShapeRoot {
        ref p,
        iterations,
        cond: conditioning,
        switch_residual,
    } = *root;
    let t_final = p[4];
    let dt = sample_step(t_final, opts);
    let pass = shoot(arm, e, shape, p, verification_tol(opts.tol), dt)?;
    let residual = max_abs(&pass.residual[..4]);
    let d = shape.d;
    let (te, tx) = (p[5], p[6]);
    let along = Along::of(arm, shape, &pass.samples);
    let signs = SignScan::of(&along, &switch_windows(shape, p), d);
    let hamiltonian_end = signs.samples.last().map_or(0.0, |s| s.h);
    let hamiltonian_drift = hamiltonian_drift(&signs.samples, hamiltonian_end);
    let kelley_n = along.kelley_min / along.scale;
    let verdict = SingularVerdict {
        d,
        residual,
        max_violation: signs.max_violation,
        violation_at: signs.violation_at,
        torque_range: along.torque_range,
        limit: shape.limits[d],
        kelley_n,
        sing_sigma: signs.sing_sigma,
        hamiltonian_end,
        hamiltonian_drift,
    };
    let (status, reason) = verdict.judge(opts.residual_tol, opts.certify.violation_tol);
    let certificate = Certificate {
        status,
        singular_drive: None,
        max_violation: signs.max_violation,
        violation_at: signs.violation_at,
        reason,
        null_residual: switch_residual,
        conditioning,
        null_dimension: 1,
        hamiltonian: hamiltonian_end,
        hamiltonian_drift,
        residual,
        lambda0: [p[0], p[1], p[2], p[3]].map(|v| v / along.scale),
        lambda_end: pass.samples.last().map_or([0.0; 4], |s| {
            std::array::from_fn(|i| s.1[4 + i] / along.scale)
        }),
        samples: signs.samples,
    };
    Some(SingularSolution {
        control: SingularControl {
            limits: shape.limits,
            first_sign: shape.first,
            switches: shape.switches(p),
            arc: SingularArc {
                drive: d + 1,
                t_entry: te,
                t_exit: tx,
                sign_before: shape.entry_sign(),
                sign_after: shape.exit_sign,
                torque_range: along.torque_range,
                kelley_min: kelley_n,
            },
            t_final,
            lambda0: [p[0], p[1], p[2], p[3]],
        },
        residual,
        certificate,
        iterations,
    })
}

/// One sample of a shot: time, `(σ1, σ2)`, `H`, the torques, and whether it lies on the
/// singular arc.
type ShotPoint = (f64, [f64; 2], f64, [f64; 2], bool);

/// What the check reads off the samples of a shot.
struct Along {
    points: Vec<ShotPoint>,
    /// The singular torque's range on the arc (unsaturated: a converged arc needs no
    /// saturation).
    torque_range: [f64; 2],
    /// The smallest `∂σ''/∂M` on the arc (unnormalised).
    kelley_min: f64,
    /// `max |σ_d|` over the shot.
    scale: f64,
}

impl Along {
    fn of(arm: &Arm, shape: &Shape, samples: &[ShotSample]) -> Self {
        let d = shape.d;
        let mut points = Vec::with_capacity(samples.len());
        let mut torque_range = [f64::INFINITY, f64::NEG_INFINITY];
        let mut kelley_min = f64::INFINITY;
        for (t, z, m) in samples {
            let rhs = ZFlow::of(arm, shape, *m);
            let (mm, b, raw) = rhs.torques(z);
            if m[d].is_none() {
                torque_range[0] = torque_range[0].min(raw);
                torque_range[1] = torque_range[1].max(raw);
                kelley_min = kelley_min.min(b);
            }
            let sig = [sigma(arm, z, 0), sigma(arm, z, 1)];
            let x = [z[0], z[1], z[2], z[3]];
            let lam = [z[4], z[5], z[6], z[7]];
            points.push((*t, sig, hamiltonian(arm, &x, &lam, &mm), mm, m[d].is_none()));
        }
        let scale = points
            .iter()
            .flat_map(|p| [p.1[0].abs(), p.1[1].abs()])
            .fold(0.0f64, f64::max)
            .max(1e-300);
        Self {
            points,
            torque_range,
            kelley_min,
            scale,
        }
    }
}

/// The windows around the switchings of a shot (the singular drive's with the arc's entry
/// and exit), inside which σ's sign is not read.
fn switch_windows(shape: &Shape, p: &[f64]) -> SwitchWindows {
    let mut at = shape.switches(p);
    at[shape.d].extend([p[5], p[6]]);
    SwitchWindows::new(at, p[4])
}

/// The normalised costate samples of a shot and its sign checks.
struct SignScan {
    samples: Vec<CostateSample>,
    /// The largest wrong-sign `|σ|` off the arc and the windows, and where.
    max_violation: f64,
    violation_at: Option<(usize, f64)>,
    /// `max |σ_d|` on the singular arc, off the windows.
    sing_sigma: f64,
}

impl SignScan {
    fn of(along: &Along, windows: &SwitchWindows, d: usize) -> Self {
        let scale = along.scale;
        let mut max_violation = 0.0f64;
        let mut violation_at = None;
        let mut sing_sigma = 0.0f64;
        let mut samples = Vec::with_capacity(along.points.len());
        for &(t, sig, h, mm, on_arc) in &along.points {
            let sig_n = [sig[0] / scale, sig[1] / scale];
            for dr in 0..2 {
                if windows.near(dr, t) {
                    continue;
                }
                if dr == d && on_arc {
                    sing_sigma = sing_sigma.max(sig_n[dr].abs());
                    continue;
                }
                let wrong = -sig_n[dr] * mm[dr].signum();
                if wrong > max_violation {
                    max_violation = wrong;
                    violation_at = Some((dr + 1, t));
                }
            }
            samples.push(CostateSample {
                t,
                sigma: sig_n,
                h: h / scale,
                m: mm,
            });
        }
        Self {
            samples,
            max_violation,
            violation_at,
            sing_sigma,
        }
    }
}

/// The measures the verdict on a singular extremal is read from.
struct SingularVerdict {
    /// The singular drive (0 or 1).
    d: usize,
    residual: f64,
    max_violation: f64,
    violation_at: Option<(usize, f64)>,
    torque_range: [f64; 2],
    limit: f64,
    /// `∂σ''/∂M` at its smallest, normalised.
    kelley_n: f64,
    sing_sigma: f64,
    hamiltonian_end: f64,
    hamiltonian_drift: f64,
}

impl SingularVerdict {
    /// The status and, where it is not `extremal`, why: the first condition that fails.
    fn judge(&self, residual_tol: f64, violation_tol: f64) -> (PmpStatus, Option<String>) {
        let (d, lim, [lo, hi]) = (self.d + 1, self.limit, self.torque_range);
        let (residual, kelley_n) = (self.residual, self.kelley_n);
        let (sing_sigma, drift, h) = (
            self.sing_sigma,
            self.hamiltonian_drift,
            self.hamiltonian_end,
        );
        let reason = if residual > residual_tol {
            format!("misses its target: max |(3.2)| = {residual:.3e}")
        } else if self.max_violation > violation_tol {
            let (dr, t) = self.violation_at.expect("a violation has a place");
            format!("σ{dr} has the wrong sign at t = {t:.6}")
        } else if lo < -lim * (1.0 + 1e-9) || hi > lim * (1.0 + 1e-9) {
            format!("the singular torque of M{d} leaves [−{lim}, {lim}]: [{lo:.4}, {hi:.4}]")
        } else if kelley_n.is_nan() || kelley_n < 0.0 {
            format!(
                "the generalised Legendre–Clebsch condition fails: ∂σ''/∂M = {kelley_n:.3e} < 0"
            )
        } else if sing_sigma > 1e-6 || drift > 1e-6 || h.is_nan() || h <= 0.0 {
            format!(
                "σ{d} drifts off zero on its singular arc ({sing_sigma:.1e}) or H is not constant and positive ({drift:.1e})"
            )
        } else {
            return (PmpStatus::Extremal, None);
        };
        (PmpStatus::NotExtremal, Some(reason))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cuts_leave_out_one_end_switching_or_both_and_keep_three() {
        assert_eq!(cuts((3, 9), (3, 8)), vec![(4, 9), (4, 8)]);
        assert_eq!(cuts((3, 9), (3, 9)), vec![(4, 9), (3, 8), (4, 8)]);
        // Three switchings at least: from four, only one end goes.
        assert_eq!(cuts((0, 3), (0, 3)), vec![(1, 3), (0, 2)]);
        assert!(cuts((0, 2), (0, 2)).is_empty());
    }

    #[test]
    fn sigma_derivatives_match_finite_differences_along_the_flow() {
        let arm = Arm::paper().with_l(0.5).unwrap();
        let z = [0.3, -0.7, 1.9, 0.4, 0.2, -1.1, 0.5, 0.9];
        let m = [1.3, -0.6];
        let h = 1e-5;
        let step = |z: &[f64; 8], s: f64| {
            // RK4 step of z' = flow(z, m).
            let f = |y: &[f64; 8]| flow(&arm, y, &m);
            let add = |a: &[f64; 8], b: &[f64; 8], c: f64| -> [f64; 8] {
                std::array::from_fn(|i| a[i] + c * b[i])
            };
            let k1 = f(z);
            let k2 = f(&add(z, &k1, s / 2.0));
            let k3 = f(&add(z, &k2, s / 2.0));
            let k4 = f(&add(z, &k3, s));
            std::array::from_fn(|i| z[i] + s / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
        };
        for d in 0..2 {
            let (zp, zm) = (step(&z, h), step(&z, -h));
            let (sp, s0, sm) = (sigma(&arm, &zp, d), sigma(&arm, &z, d), sigma(&arm, &zm, d));
            let d1 = (sp - sm) / (2.0 * h);
            let d2 = (sp - 2.0 * s0 + sm) / (h * h);
            assert!((d1 - sigma_dot(&arm, &z, &m, d)).abs() < 1e-8);
            assert!(
                (d2 - sigma_ddot(&arm, &z, &m, d)).abs() < 1e-4,
                "{d2} vs {}",
                sigma_ddot(&arm, &z, &m, d)
            );
        }
        // σ_d' does not depend on M_d.
        let mut m2 = m;
        m2[0] = -1.7;
        assert!((sigma_dot(&arm, &z, &m, 0) - sigma_dot(&arm, &z, &m2, 0)).abs() < 1e-13);
    }
}
