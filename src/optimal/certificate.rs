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
use crate::numerics::{IDENTITY, Mat4, dot, invert, mat_mul, mat_vec, transpose};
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

/// Half-width of the window around each switching of a relay ending at `t_final` inside
/// which the certificate does not read the sign of that drive's σ (σ crosses zero there).
pub(crate) fn near_switch_window(t_final: f64) -> f64 {
    1e-9 + 1e-6 * t_final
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
    let x0 = e.x0();
    let (flows, samples) = integrate::stm_samples(arm, x0, &u, opts.samples_per_unit, opts.tol)?;
    let n_arcs = flows.stms.len();
    let mut suffix = vec![IDENTITY; n_arcs + 1];
    for k in (0..n_arcs).rev() {
        suffix[k] = mat_mul(&suffix[k + 1], &flows.stms[k]);
    }
    let x_end = *flows.states.last().expect("non-empty");
    let mut residual = e.miss(&x_end);
    if residual > opts.residual_tol {
        // Judged, as every reported residual, by the verifying re-simulation: the error
        // of the integration at `opts.tol` can exceed the bound (l = 0.6: 3.4e-9).
        residual = integrate::end_residual(arm, e, &u, verification_tol(opts.tol))?;
    }
    // Rows g_d(τ) = Φ(T, τ) b_d(x(τ)) of the switching conditions.
    let mut rows: Vec<State> = Vec::new();
    let mut switch_list: Vec<(usize, f64)> = Vec::new();
    for d in 0..2 {
        for &tau in u.switches(d) {
            let k = flows
                .times
                .binary_search_by(|b| b.total_cmp(&tau))
                .expect("switching time is a boundary");
            rows.push(mat_vec(&suffix[k], &b_of(arm, &flows.states[k], d)));
            switch_list.push((d, tau));
        }
    }
    // Null space of the rows (an SVD of the rows, padded to at least 4, keeps the small
    // singular values accurate to round-off).
    let m_rows = rows.len().max(4);
    let mat = DMatrix::from_fn(m_rows, 4, |i, j| rows.get(i).map_or(0.0, |r| r[j]));
    let svd = mat.svd(false, true);
    let v_t = svd.v_t.expect("V requested");
    let mut order: Vec<usize> = (0..4).collect();
    order.sort_by(|&a, &b| svd.singular_values[a].total_cmp(&svd.singular_values[b]));
    let s: Vec<f64> = order.iter().map(|&i| svd.singular_values[i]).collect();
    let s_max = s[3].max(1e-300);
    let null_dimension = s.iter().filter(|&&v| v <= 1e-10 * s_max).count().max(1);
    let null_residual = if rows.is_empty() { 0.0 } else { s[0] / s_max };
    let conditioning = if null_dimension < 4 {
        s_max / s[null_dimension].max(1e-300)
    } else {
        f64::INFINITY
    };
    let basis: Vec<State> = order[..null_dimension]
        .iter()
        .map(|&i| std::array::from_fn(|c| v_t[(i, c)]))
        .collect();
    // g_d(t) at every sample: Φ(T, t) = suffix[k] Φ(t, b_k)⁻¹.
    struct Point {
        t: f64,
        g: [State; 2],
        m: [f64; 2],
        x: State,
        lam_map: Mat4, // λ(t) = lam_map · λ(T)
    }
    let mut points = Vec::with_capacity(samples.len());
    for smp in &samples {
        let StmSample { t, arc, x, phi } = *smp;
        let Some(inv) = invert(&phi) else { continue };
        let phi_t = mat_mul(&suffix[arc], &inv);
        let g = [
            mat_vec(&phi_t, &b_of(arm, &x, 0)),
            mat_vec(&phi_t, &b_of(arm, &x, 1)),
        ];
        // λ(t) = Φ(T, t)ᵀ λ(T).
        let lam_map: Mat4 = transpose(&phi_t);
        // The torques of the arc the sample belongs to.
        let mid = 0.5 * (flows.times[arc] + flows.times[arc + 1]);
        points.push(Point {
            t,
            g,
            m: u.torque(mid),
            x,
            lam_map,
        });
    }
    let near_switch = |d: usize, t: f64| {
        let w = near_switch_window(u.t_final());
        switch_list
            .iter()
            .any(|&(sd, st)| sd == d && (st - t).abs() <= w)
    };
    // Score of a candidate λ(T): the smallest normalised sign margin of σ_d·M_d.
    let evaluate = |lam: &State| {
        let scale = points
            .iter()
            .flat_map(|p| [dot(&p.g[0], lam).abs(), dot(&p.g[1], lam).abs()])
            .fold(0.0f64, f64::max)
            .max(1e-300);
        let mut worst = f64::INFINITY;
        for p in &points {
            for d in 0..2 {
                if near_switch(d, p.t) {
                    continue;
                }
                worst = worst.min(dot(&p.g[d], lam) * p.m[d].signum() / scale);
            }
        }
        (worst, scale)
    };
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
    // The maximum principle fixes the sign of λ by H = λᵀf ≥ 0 (λ₀ ≥ 0): among the
    // candidates with H > 0 (relative to their σ range) take the best sign agreement;
    // only when none has (abnormal, H ≈ 0) may agreement alone decide.
    let h_of = |lam: &State| {
        let p = points.last().expect("samples");
        let l: State = std::array::from_fn(|i| (0..4).map(|j| p.lam_map[i][j] * lam[j]).sum());
        dot(&l, &arm.rhs(&p.x, p.m))
    };
    // Each candidate scored once: (λ(T), worst sign margin, σ scale, H).
    let scored: Vec<(State, f64, f64, f64)> = candidates
        .iter()
        .map(|c| {
            let (worst, scale) = evaluate(c);
            (*c, worst, scale, h_of(c))
        })
        .collect();
    let any_positive = scored.iter().any(|s| s.3 > opts.violation_tol * s.2);
    let lam_t = scored
        .iter()
        .filter(|s| !any_positive || s.3 > opts.violation_tol * s.2)
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|s| s.0)
        .expect("candidates");
    let (_, scale) = evaluate(&lam_t);
    let lam_t: State = lam_t.map(|v| v / scale);
    let mut out_samples = Vec::with_capacity(points.len());
    let mut max_abs = [0.0f64; 2];
    let mut h_end = 0.0;
    for p in &points {
        let sigma = [dot(&p.g[0], &lam_t), dot(&p.g[1], &lam_t)];
        let lam: State = std::array::from_fn(|i| (0..4).map(|j| p.lam_map[i][j] * lam_t[j]).sum());
        let h = dot(&lam, &arm.rhs(&p.x, p.m));
        h_end = h;
        max_abs[0] = max_abs[0].max(sigma[0].abs());
        max_abs[1] = max_abs[1].max(sigma[1].abs());
        out_samples.push(CostateSample {
            t: p.t,
            sigma,
            h,
            m: p.m,
        });
    }
    let hamiltonian = h_end;
    let h_scale = hamiltonian.abs().max(1.0);
    let hamiltonian_drift = out_samples
        .iter()
        .map(|c| (c.h - hamiltonian).abs())
        .fold(0.0, f64::max)
        / h_scale;
    let singular: Vec<usize> = (0..2)
        .filter(|&d| max_abs[d] <= opts.singular_rtol)
        .collect();
    let mut max_violation = 0.0f64;
    let mut violation_at = None;
    for c in &out_samples {
        for d in 0..2 {
            if singular.contains(&d) || near_switch(d, c.t) {
                continue;
            }
            let wrong = -c.sigma[d] * c.m[d].signum();
            if wrong > max_violation {
                max_violation = wrong;
                violation_at = Some((d + 1, c.t));
            }
        }
    }
    let mut reason = None;
    let mut singular_drive = None;
    let status = if residual > opts.residual_tol {
        reason = Some(format!(
            "the control misses its target: max |(3.2)| = {residual:.3e}"
        ));
        PmpStatus::NotExtremal
    } else if null_residual > 1e-6 {
        reason = Some(format!(
            "no costate makes every switching function vanish at its switching times (s_min/s_max = {null_residual:.3e})"
        ));
        PmpStatus::NotExtremal
    } else if max_violation > opts.violation_tol {
        let (d, t) = violation_at.expect("a violation has a place");
        reason = Some(format!(
            "σ{d} has the wrong sign at t = {t:.6} (|σ{d}| = {max_violation:.3e} of its range)"
        ));
        PmpStatus::NotExtremal
    } else if hamiltonian < -opts.violation_tol {
        reason = Some(format!("H = {hamiltonian:.3e} < 0"));
        PmpStatus::NotExtremal
    } else if singular.len() == 1 {
        reason = Some(format!(
            "σ{} vanishes identically: the maximum principle leaves M{} undetermined",
            singular[0] + 1,
            singular[0] + 1
        ));
        singular_drive = Some(singular[0] + 1);
        PmpStatus::Singular
    } else if singular.len() == 2 {
        reason = Some("both switching functions vanish identically".into());
        PmpStatus::NotExtremal
    } else {
        PmpStatus::Extremal
    };
    let lambda0 = {
        let p = &points[0];
        std::array::from_fn(|i| (0..4).map(|j| p.lam_map[i][j] * lam_t[j]).sum())
    };
    Ok(Certificate {
        status,
        singular_drive,
        max_violation,
        violation_at,
        reason,
        null_residual,
        conditioning,
        null_dimension,
        hamiltonian,
        hamiltonian_drift,
        residual,
        lambda0,
        samples: out_samples,
    })
}
