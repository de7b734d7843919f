//! The Pontryagin certificate of a relay control.
//!
//! With `H = λᵀ f(x, M)` and `f` affine in `M`, `f = f₀(x) + Σ b_i(x) M_i`, the switching
//! functions are `σ_i = b_iᵀ λ = (Sᵀ D⁻¹ (λ₂, λ₄))_i`, and a time-optimal relay control has
//! `M_i = M_i⁰ sign σ_i`. The costate obeys `λ' = −(∂f/∂x)ᵀ λ`, so
//! `σ_i(t) = g_i(t)ᵀ λ(T)` with `g_i(t) = Φ(T, t) b_i(x(t))`. "σ_i vanishes at each of
//! its switching times τ" is then `λ(T) ⊥ g_i(τ)`: λ(T) is the null vector of the
//! matrix of these rows (the rows are the sensitivities `∂x(T)/∂τ` up to the jump size).
//! The control is an extremal when, with that λ and `H ≥ 0`, every `σ_i` has the sign of
//! `M_i` everywhere and vanishes only at its switching times.

use nalgebra::DMatrix;

use super::options::CertifyOptions;
use crate::control::Relay;
use crate::integrate::{self, IntegrationError, StmSample, verification_tol};
use crate::model::{Arm, Endpoints, State, dynamics};
use crate::numerics::{Mat4, dot, invert, mat_mul, mat_vec, transpose};
pub use crate::status::PmpStatus;

/// One sample of the costate side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostateSample {
    /// Time.
    pub t: f64,
    /// `(σ1, σ2)`, normalised so that the larger `max |σ_i|` is 1.
    pub sigma: [f64; 2],
    /// `H = λᵀ f` (same normalisation).
    pub h: f64,
    /// Torques applied at `t`.
    pub m: [f64; 2],
}

/// The certificate of one relay control.
#[derive(Debug, Clone, PartialEq)]
pub struct Certificate {
    /// The verdict.
    pub status: PmpStatus,
    /// The drive (1 or 2) whose switching function vanishes identically, when the status
    /// is `singular`.
    pub singular_drive: Option<usize>,
    /// Largest wrong-sign `|σ_i|` (normalised), 0 when the signs agree everywhere.
    pub max_violation: f64,
    /// Where it occurs: drive (1 or 2) and time.
    pub violation_at: Option<(usize, f64)>,
    /// Why the status is not `extremal`, in words.
    pub reason: Option<String>,
    /// `s_min / s_max` of the switching-condition matrix: how well λ(T) ⊥ all `g_i(τ)`
    /// is met (about 1e-16 for an exact null vector; large means inconsistent).
    pub null_residual: f64,
    /// `s_max / s_next` of the same matrix: the conditioning of the null vector.
    pub conditioning: f64,
    /// Dimension of the null space (1 generically; 2 on Φ0 at `l = 0`).
    pub null_dimension: usize,
    /// `H` (normalised), which must be `≥ 0`.
    pub hamiltonian: f64,
    /// `max |H(t) − H(T)| / max(|H|, max|σ|)`: constancy of H, a self-test.
    pub hamiltonian_drift: f64,
    /// Boundary residual `max |(3.2)|` of the control.
    pub residual: f64,
    /// `λ(0)` (normalised).
    pub lambda0: State,
    /// `λ(T)` (normalised as `λ(0)`). With `H` > 0 its angle components over `H` are the
    /// gradient of the minimum time in the target angles, `∂T/∂φᵢᵀ = λ_{φᵢ}(T)/H`.
    pub lambda_end: State,
    /// Dense samples of σ and H.
    pub samples: Vec<CostateSample>,
}

impl CostateSample {
    /// The sample of the mirrored relay at the mirrored target: `σ` and the torques
    /// negated, `H` the same.
    pub fn mirrored(&self) -> Self {
        Self {
            sigma: self.sigma.map(|v| -v),
            m: self.m.map(|v| -v),
            ..*self
        }
    }
}

impl Certificate {
    /// The certificate of the mirrored relay at the mirrored target (from the start
    /// (0, 0)): `λ` and `σ` negated, every measure of the verdict the same.
    pub fn mirrored(&self) -> Self {
        Self {
            lambda0: self.lambda0.map(|v| -v),
            lambda_end: self.lambda_end.map(|v| -v),
            samples: self.samples.iter().map(CostateSample::mirrored).collect(),
            ..self.clone()
        }
    }
}

/// The control without switches at 0 or T and without coincident pairs (within
/// `1e-9·T`: arcs that short are round-off of a degenerate solution).
pub fn normalized(u: &Relay) -> Relay {
    let t_final = u.t_final();
    let eps = 1e-9 * t_final;
    let mut first = u.first_sign();
    let switches = std::array::from_fn(|d| {
        let mut out: Vec<f64> = Vec::new();
        for &s in u.switches(d) {
            if s <= eps {
                first[d] = -first[d];
            } else if s < t_final - eps {
                if out.last().is_some_and(|&p| s - p <= eps) {
                    out.pop();
                } else {
                    out.push(s);
                }
            }
        }
        out
    });
    Relay::new(u.limits(), first, switches, t_final).expect("a subset of valid switches")
}

/// `b_d(x) = ∂f/∂M_d`.
fn b_of(arm: &Arm, x: &State, d: usize) -> State {
    dynamics::control_field(arm, x, d)
}

/// The switching instants of each drive of a control ending at `t_final`, and the window
/// around them inside which the sign of that drive's σ is not read (σ crosses zero
/// there): half-width `1e-9 + 1e-6·t_final`.
pub(crate) struct SwitchWindows {
    at: [Vec<f64>; 2],
    width: f64,
}

impl SwitchWindows {
    /// The windows around `at[d]`, the instants of drive `d`.
    pub(crate) fn new(at: [Vec<f64>; 2], t_final: f64) -> Self {
        Self {
            at,
            width: 1e-9 + 1e-6 * t_final,
        }
    }

    /// The windows around the switchings of the relay `u`.
    pub(crate) fn of_relay(u: &Relay) -> Self {
        Self::new(
            [u.switches(0).to_vec(), u.switches(1).to_vec()],
            u.t_final(),
        )
    }

    /// Whether `t` lies within the window of an instant of drive `d`.
    pub(crate) fn near(&self, d: usize, t: f64) -> bool {
        self.at[d].iter().any(|&s| (s - t).abs() <= self.width)
    }
}

/// Certifies a relay control from `e.start` with the maximum principle.
///
/// ```
/// use regionmap::{model::{Arm, Endpoints}, optimal, pipeline::Problem};
/// // The paper's example: its three-switch control is an extremal (NOTES).
/// let (arm, e) = (Arm::paper(), Endpoints::from_origin([1.0, 2.0]));
/// let t = Problem::builder().arm(arm).build().unwrap().solve(e.target).unwrap();
/// let best = t.answer.best().cloned().unwrap();
/// let u = best.mode.relay(&arm, best.times).unwrap();
/// let c = optimal::certify(&arm, &e, &u, &Default::default()).unwrap();
/// assert_eq!(c.status, optimal::PmpStatus::Extremal);
/// assert!(c.hamiltonian_drift < 1e-8);
/// ```
pub fn certify(
    arm: &Arm,
    e: &Endpoints,
    u: &Relay,
    opts: &CertifyOptions,
) -> Result<Certificate, IntegrationError> {
    let u = normalized(u);
    let (flows, samples) =
        integrate::stm_samples(arm, e.x0(), &u, opts.samples_per_unit, opts.tol)?;
    let suffix = flows.to_end();
    let residual = end_residual(arm, e, &u, &flows, opts)?;
    let null = NullSpace::of(&switching_rows(arm, &u, &flows, &suffix));
    let windows = SwitchWindows::of_relay(&u);
    let points = sample_points(arm, &u, &flows, &samples, &suffix, &windows);
    let lam_t = costate_at_end(arm, &points, &null.basis, opts);
    let costate = Costate::along(arm, &points, &lam_t);
    let singular: Vec<usize> = (0..2)
        .filter(|&d| costate.max_abs[d] <= opts.singular_rtol)
        .collect();
    let (max_violation, violation_at) = worst_violation(&points, &costate.samples, &singular);
    let verdict = Verdict {
        residual,
        null_residual: null.residual,
        max_violation,
        violation_at,
        hamiltonian: costate.hamiltonian,
        singular: &singular,
    }
    .judge(opts);
    Ok(Certificate {
        status: verdict.status,
        singular_drive: verdict.singular_drive,
        max_violation,
        violation_at,
        reason: verdict.reason,
        null_residual: null.residual,
        conditioning: null.conditioning,
        null_dimension: null.basis.len(),
        hamiltonian: costate.hamiltonian,
        hamiltonian_drift: costate.drift,
        residual,
        lambda0: points[0].lambda(&lam_t),
        lambda_end: lam_t,
        samples: costate.samples,
    })
}

/// `max |(3.2)|` at the end of `flows`, judged, as every reported residual, by the
/// verifying re-simulation where it exceeds the bound (the error of the integration at
/// `opts.tol` can: 3.4e-9 at `l = 0.6`).
fn end_residual(
    arm: &Arm,
    e: &Endpoints,
    u: &Relay,
    flows: &integrate::ArcFlows,
    opts: &CertifyOptions,
) -> Result<f64, IntegrationError> {
    let residual = e.miss(flows.states.last().expect("non-empty"));
    if residual > opts.residual_tol {
        return integrate::end_residual(arm, e, u, verification_tol(opts.tol));
    }
    Ok(residual)
}

/// The rows `g_d(τ) = Φ(T, τ) b_d(x(τ))` of the switching conditions.
fn switching_rows(
    arm: &Arm,
    u: &Relay,
    flows: &integrate::ArcFlows,
    suffix: &[Mat4],
) -> Vec<State> {
    let mut rows = Vec::new();
    for d in 0..2 {
        for &tau in u.switches(d) {
            let k = flows.boundary_index(tau);
            rows.push(mat_vec(&suffix[k], &b_of(arm, &flows.states[k], d)));
        }
    }
    rows
}

/// The null space of the switching rows: where λ(T) lies.
struct NullSpace {
    /// Orthonormal basis (at least one vector).
    basis: Vec<State>,
    /// `s_min / s_max`.
    residual: f64,
    /// `s_max / s_next`.
    conditioning: f64,
}

impl NullSpace {
    /// By an SVD of the rows, padded to at least 4, which keeps the small singular values
    /// accurate to round-off.
    fn of(rows: &[State]) -> Self {
        let m_rows = rows.len().max(4);
        let mat = DMatrix::from_fn(m_rows, 4, |i, j| rows.get(i).map_or(0.0, |r| r[j]));
        let svd = mat.svd(false, true);
        let v_t = svd.v_t.expect("V requested");
        let mut order: Vec<usize> = (0..4).collect();
        order.sort_by(|&a, &b| svd.singular_values[a].total_cmp(&svd.singular_values[b]));
        let s: Vec<f64> = order.iter().map(|&i| svd.singular_values[i]).collect();
        let s_max = s[3].max(1e-300);
        let dimension = s.iter().filter(|&&v| v <= 1e-10 * s_max).count().max(1);
        let residual = if rows.is_empty() { 0.0 } else { s[0] / s_max };
        let conditioning = if dimension < 4 {
            s_max / s[dimension].max(1e-300)
        } else {
            f64::INFINITY
        };
        let basis = order[..dimension]
            .iter()
            .map(|&i| std::array::from_fn(|c| v_t[(i, c)]))
            .collect();
        Self {
            basis,
            residual,
            conditioning,
        }
    }
}

/// One sample of the relay with what the costate side needs there.
struct Point {
    t: f64,
    /// `g_d(t) = Φ(T, t) b_d(x(t))`.
    g: [State; 2],
    /// The torques of the arc the sample belongs to.
    m: [f64; 2],
    x: State,
    /// `λ(t) = lam_map · λ(T)`.
    lam_map: Mat4,
    /// Whether `t` is within the window of a switching of drive `d`, where the sign of
    /// `σ_d` is not read.
    near: [bool; 2],
}

impl Point {
    /// `λ(t)` from `λ(T)`.
    fn lambda(&self, lam_t: &State) -> State {
        std::array::from_fn(|i| (0..4).map(|j| self.lam_map[i][j] * lam_t[j]).sum())
    }

    /// `H = λᵀ f` at the sample, from `λ(T)`.
    fn hamiltonian(&self, arm: &Arm, lam_t: &State) -> f64 {
        dot(&self.lambda(lam_t), &arm.rhs(&self.x, self.m))
    }
}

/// The points of `samples` (those whose `Φ(t, b_k)` is invertible): `Φ(T, t) =
/// suffix[k] Φ(t, b_k)⁻¹`.
fn sample_points(
    arm: &Arm,
    u: &Relay,
    flows: &integrate::ArcFlows,
    samples: &[StmSample],
    suffix: &[Mat4],
    windows: &SwitchWindows,
) -> Vec<Point> {
    let mut points = Vec::with_capacity(samples.len());
    for smp in samples {
        let StmSample { t, arc, x, phi } = *smp;
        let Some(inv) = invert(&phi) else { continue };
        let phi_t = mat_mul(&suffix[arc], &inv);
        let mid = 0.5 * (flows.times[arc] + flows.times[arc + 1]);
        points.push(Point {
            t,
            g: [
                mat_vec(&phi_t, &b_of(arm, &x, 0)),
                mat_vec(&phi_t, &b_of(arm, &x, 1)),
            ],
            m: u.torque(mid),
            x,
            // λ(t) = Φ(T, t)ᵀ λ(T).
            lam_map: transpose(&phi_t),
            near: [windows.near(0, t), windows.near(1, t)],
        });
    }
    points
}

/// Score of a candidate λ(T): the smallest normalised sign margin of `σ_d·M_d` off the
/// switching windows, and the σ scale (`max |σ_d|`).
fn sign_margin(points: &[Point], lam: &State) -> (f64, f64) {
    let scale = points
        .iter()
        .flat_map(|p| [dot(&p.g[0], lam).abs(), dot(&p.g[1], lam).abs()])
        .fold(0.0f64, f64::max)
        .max(1e-300);
    let mut worst = f64::INFINITY;
    for p in points {
        for d in 0..2 {
            if p.near[d] {
                continue;
            }
            worst = worst.min(dot(&p.g[d], lam) * p.m[d].signum() / scale);
        }
    }
    (worst, scale)
}

/// λ(T) in the null space, normalised so that the larger `max |σ_d|` is 1.
///
/// The maximum principle fixes the sign of λ by `H = λᵀf ≥ 0` (`λ₀ ≥ 0`): among the
/// candidates with `H > 0` (relative to their σ range) the best sign agreement is taken;
/// only when none has (abnormal, `H ≈ 0`) may agreement alone decide. A plane of
/// candidates is sampled at 720 angles.
fn costate_at_end(arm: &Arm, points: &[Point], basis: &[State], opts: &CertifyOptions) -> State {
    let mut candidates: Vec<State> = Vec::new();
    match basis.len() {
        1 => {
            candidates.push(basis[0]);
            candidates.push(basis[0].map(|v| -v));
        }
        _ => {
            for k in 0..720 {
                let th = std::f64::consts::TAU * k as f64 / 720.0;
                candidates.push(std::array::from_fn(|i| {
                    th.cos() * basis[0][i] + th.sin() * basis[1][i]
                }));
            }
        }
    }
    let last = points.last().expect("samples");
    // Each candidate scored once: (λ(T), worst sign margin, σ scale, H).
    let scored: Vec<(State, f64, f64, f64)> = candidates
        .iter()
        .map(|c| {
            let (worst, scale) = sign_margin(points, c);
            (*c, worst, scale, last.hamiltonian(arm, c))
        })
        .collect();
    let any_positive = scored.iter().any(|s| s.3 > opts.violation_tol * s.2);
    let (lam_t, scale) = scored
        .iter()
        .filter(|s| !any_positive || s.3 > opts.violation_tol * s.2)
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|s| (s.0, s.2))
        .expect("candidates");
    lam_t.map(|v| v / scale)
}

/// σ and H along the relay for one λ(T).
struct Costate {
    samples: Vec<CostateSample>,
    /// `max |σ_d|`.
    max_abs: [f64; 2],
    /// `H` at T.
    hamiltonian: f64,
    /// `max |H(t) − H(T)| / max(|H(T)|, 1)`.
    drift: f64,
}

impl Costate {
    fn along(arm: &Arm, points: &[Point], lam_t: &State) -> Self {
        let mut samples = Vec::with_capacity(points.len());
        let mut max_abs = [0.0f64; 2];
        let mut hamiltonian = 0.0;
        for p in points {
            let sigma = [dot(&p.g[0], lam_t), dot(&p.g[1], lam_t)];
            let h = p.hamiltonian(arm, lam_t);
            hamiltonian = h;
            max_abs[0] = max_abs[0].max(sigma[0].abs());
            max_abs[1] = max_abs[1].max(sigma[1].abs());
            samples.push(CostateSample {
                t: p.t,
                sigma,
                h,
                m: p.m,
            });
        }
        let drift = hamiltonian_drift(&samples, hamiltonian);
        Self {
            samples,
            max_abs,
            hamiltonian,
            drift,
        }
    }
}

/// `max |H(t) − H(T)| / max(|H(T)|, 1)` over `samples`, `h_end = H(T)`: the constancy of
/// H, a self-test of a certificate.
pub(crate) fn hamiltonian_drift(samples: &[CostateSample], h_end: f64) -> f64 {
    samples
        .iter()
        .map(|c| (c.h - h_end).abs())
        .fold(0.0, f64::max)
        / h_end.abs().max(1.0)
}

/// The largest wrong-sign `|σ_d|` off the switching windows and the singular drives,
/// and where it is (drive 1 or 2, time).
fn worst_violation(
    points: &[Point],
    samples: &[CostateSample],
    singular: &[usize],
) -> (f64, Option<(usize, f64)>) {
    let mut max_violation = 0.0f64;
    let mut violation_at = None;
    for (p, c) in points.iter().zip(samples) {
        for d in 0..2 {
            if singular.contains(&d) || p.near[d] {
                continue;
            }
            let wrong = -c.sigma[d] * c.m[d].signum();
            if wrong > max_violation {
                max_violation = wrong;
                violation_at = Some((d + 1, c.t));
            }
        }
    }
    (max_violation, violation_at)
}

/// The measures a verdict is read from.
struct Verdict<'a> {
    residual: f64,
    null_residual: f64,
    max_violation: f64,
    violation_at: Option<(usize, f64)>,
    hamiltonian: f64,
    /// Drives (0 or 1) whose σ vanishes identically.
    singular: &'a [usize],
}

/// The status, why it is not `extremal`, and the singular drive (1 or 2).
struct Judged {
    status: PmpStatus,
    reason: Option<String>,
    singular_drive: Option<usize>,
}

impl Verdict<'_> {
    /// The first condition that fails names the status.
    fn judge(&self, opts: &CertifyOptions) -> Judged {
        let not_extremal = |reason: String| Judged {
            status: PmpStatus::NotExtremal,
            reason: Some(reason),
            singular_drive: None,
        };
        let (residual, hamiltonian) = (self.residual, self.hamiltonian);
        if residual > opts.residual_tol {
            not_extremal(format!(
                "the control misses its target: max |(3.2)| = {residual:.3e}"
            ))
        } else if self.null_residual > 1e-6 {
            not_extremal(format!(
                "no costate makes every switching function vanish at its switching times (s_min/s_max = {:.3e})",
                self.null_residual
            ))
        } else if self.max_violation > opts.violation_tol {
            let (d, t) = self.violation_at.expect("a violation has a place");
            not_extremal(format!(
                "σ{d} has the wrong sign at t = {t:.6} (|σ{d}| = {:.3e} of its range)",
                self.max_violation
            ))
        } else if hamiltonian < -opts.violation_tol {
            not_extremal(format!("H = {hamiltonian:.3e} < 0"))
        } else if let [d] = self.singular {
            Judged {
                status: PmpStatus::Singular,
                reason: Some(format!(
                    "σ{} vanishes identically: the maximum principle leaves M{} undetermined",
                    d + 1,
                    d + 1
                )),
                singular_drive: Some(d + 1),
            }
        } else if self.singular.len() == 2 {
            not_extremal("both switching functions vanish identically".into())
        } else {
            Judged {
                status: PmpStatus::Extremal,
                reason: None,
                singular_drive: None,
            }
        }
    }
}
