//! The true time-optimal relay control: switching-time optimisation with structure
//! changes driven by the certificate.
//!
//! Unknowns are the arc durations of each drive, `d_{i,k} ≥ 0` (simple bounds keep the
//! ordering), with `T = Σ_k d_{1,k}`. Constraints: the end conditions (3.2),
//! `x(T) = x_f`, and `Σ_k d_{2,k} = T`. The objective is T. Each iteration restores
//! feasibility by minimum-norm Gauss–Newton steps, then takes a Newton step on T in the
//! null space of the constraint Jacobian (reduced Hessian of the Lagrangian by finite
//! differences of exact gradients from the variational equations). An arc that shrinks
//! to zero is removed. At a stationary point the certificate decides: an extremal ends
//! the search; otherwise a needle of the opposite sign is inserted where a switching
//! function disagrees most with its control (first-order gain `2 M_i⁰ |σ_i|`), and the
//! optimisation continues with the richer structure.

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

use super::bunch::{Bunch, bunch};
use super::certificate::{Certificate, PmpStatus, SwitchWindows, certify, normalized};
use super::options::{OptimumOptions, RESTORE_SLACK};
use super::second_order::{SecondOrder, SecondOrderStatus, second_order};
use super::singular::{SingularSolution, continued_singular, singular_extremal};
use super::switching::{Durations, constraints};
use crate::control::{Control, Relay, Structure};
use crate::integrate::{self, IntegrationError, Tolerance};
use crate::integrate::{Sample, samples, verification_tol};
use crate::model::{Arm, Endpoints};
use crate::numerics::{backtrack, min_norm_solve};
use crate::status::{OptimumFailureKind, ShortReason};

/// Why no optimum could be reported.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum OptimumFailure {
    /// The integrator failed.
    #[error("integration failed: {0}")]
    Integration(#[from] IntegrationError),
    /// Feasibility could not be restored.
    #[error("the end conditions could not be restored: max |(3.2)| = {residual:.3e}")]
    Restoration {
        /// Residual reached.
        residual: f64,
    },
}

impl OptimumFailure {
    /// The kind of failure (the `optimal_failure.status` of JSON).
    pub fn kind(&self) -> OptimumFailureKind {
        match self {
            OptimumFailure::Integration(IntegrationError::BudgetExhausted { .. }) => {
                OptimumFailureKind::BudgetExhausted
            }
            OptimumFailure::Integration(_) => OptimumFailureKind::IntegrationFailed,
            OptimumFailure::Restoration { .. } => OptimumFailureKind::Restoration,
        }
    }
}

/// The result: the best relay control found and its certificate.
#[derive(Debug, Clone, PartialEq)]
pub struct Optimum {
    /// The control (normalised: no switches at 0 or T).
    pub control: Relay,
    /// Its T.
    pub t_final: f64,
    /// `max |(3.2)|` by re-simulation at the verification tolerance.
    pub residual: f64,
    /// Its certificate (`extremal` when the search succeeded).
    pub certificate: Certificate,
    /// Needles inserted.
    pub needles: usize,
    /// Why the search stopped short of an extremal, when it did (e.g. the pattern of a
    /// singular arc: ever more switchings bunching up for ever smaller gains).
    pub note: Option<String>,
    /// Why the search ended short of a certified extremal (`None` where it did not).
    pub short: Option<ShortReason>,
    /// Iterations of the switching-time optimisation, all structures together.
    pub iterations: usize,
    /// When the relay search ended in chattering (switchings bunching up): the singular
    /// extremal that replaces the chattering part by a singular arc. `t_final`,
    /// `residual` and `certificate` are then its own; `control` stays the best relay,
    /// which only approaches it.
    pub singular: Option<SingularSolution>,
    /// The second-order sufficient conditions (bang-bang optima only).
    pub second_order: SecondOrder,
    /// Where the search ended short with switchings bunching up and no singular extremal
    /// replaced them: what the bunch approaches.
    pub bunch: Option<Bunch>,
}

impl Optimum {
    /// The optimum at the mirrored target `(φ, M) → (−φ, −M)` from the start (0, 0): the
    /// mirrored relay and singular extremal, the same times and verdicts (the note's
    /// torques negated).
    pub fn mirrored(&self) -> Self {
        let mut note = self.note.clone();
        if let Some(b) = &self.bunch {
            let (from, to) = (b.describe(), b.mirrored().describe());
            note = note.map(|n| n.replace(&from, &to));
        }
        if let Some(s) = &self.singular {
            let [from, to] = s.control.arc.torque_texts();
            note = note.map(|n| n.replace(&from, &to));
        }
        Self {
            control: self.control.mirrored(),
            certificate: self.certificate.mirrored(),
            note,
            singular: self.singular.as_ref().map(SingularSolution::mirrored),
            bunch: self.bunch.as_ref().map(Bunch::mirrored),
            second_order: self.second_order.mirrored(),
            ..self.clone()
        }
    }

    /// The gradient of the minimum time in the target angles, `∂T/∂φᵢᵀ = λ_{φᵢ}(T)/H`
    /// (the certificate's end costate over its Hamiltonian, the multipliers of the end
    /// conditions), at a certified optimum (bang-bang or singular); `None` for an
    /// uncertified one or where `H` is not positive.
    ///
    /// ```
    /// use regionmap::model::{Arm, Endpoints};
    /// use regionmap::optimal;
    /// use regionmap::pipeline::Problem;
    /// let arm = Arm::paper().with_l(0.5).unwrap();
    /// let e = Endpoints::from_origin([1.0, 2.0]);
    /// let t = Problem::builder().arm(arm).build().unwrap().solve(e.target).unwrap();
    /// let best = t.answer.best().cloned().unwrap();
    /// let u = best.mode.relay(&arm, best.times).unwrap();
    /// let o = optimal::optimize(&arm, &e, &u, &Default::default()).unwrap();
    /// let g = o.time_gradient().unwrap();
    /// // A step of 0.01 in φ1ᵀ: T to first order, within the step squared.
    /// let near = Endpoints::from_origin([1.01, 2.0]);
    /// let q = optimal::optimize(&arm, &near, &o.control, &Default::default()).unwrap();
    /// assert!((o.t_final + 0.01 * g[0] - q.t_final).abs() < 1e-4);
    /// assert!((o.t_final - q.t_final).abs() > 1e-3);
    /// ```
    pub fn time_gradient(&self) -> Option<[f64; 2]> {
        let c = &self.certificate;
        let h = c.hamiltonian;
        (c.status.is_certified() && h > 0.0).then(|| [c.lambda_end[0] / h, c.lambda_end[2] / h])
    }

    /// Certified, and meeting the end conditions within `opts.residual_tol`.
    pub fn settled(&self, opts: &OptimumOptions) -> bool {
        self.certificate.status.is_certified() && self.residual <= opts.residual_tol
    }

    /// A certified relay whose switchings bunch on a singular arc of order 2: it meets the
    /// certificate's tolerance as an approximation of that arc's chattering optimum, which
    /// T bounds from above; the arc itself (with its chattering junctions) is not computed.
    pub fn approximates_order_two_arc(&self) -> bool {
        self.certificate.status.is_certified() && self.bunch.as_ref().is_some_and(|b| b.order == 2)
    }

    /// Drops the dense costate samples (for grids).
    pub fn compact(&mut self) {
        self.certificate.samples = Vec::new();
        if let Some(s) = &mut self.singular {
            s.certificate.samples = Vec::new();
        }
    }

    /// Sign changes of each drive (for a singular optimum, of its bang parts, counting a
    /// passage through the singular arc from one sign to the other as one).
    pub fn switch_counts(&self) -> [usize; 2] {
        match &self.singular {
            Some(s) => s.control.switch_counts(),
            None => self.control.switch_counts(),
        }
    }

    /// The switching structure (from the bang signs and the singular arc; no integration).
    pub fn structure(&self) -> Structure {
        match &self.singular {
            Some(s) => s.control.structure(),
            None => Control::from_relay(&self.control).structure(),
        }
    }

    /// First sign of each drive.
    pub fn first_sign(&self) -> [i8; 2] {
        match &self.singular {
            Some(s) => s.control.first_sign,
            None => self.control.first_sign(),
        }
    }

    /// Bang switching instants of drive `d` (0 or 1).
    pub fn switches(&self, d: usize) -> &[f64] {
        match &self.singular {
            Some(s) => &s.control.switches[d],
            None => self.control.switches(d),
        }
    }

    /// The optimum as a [`Control`]: the relay's bang arcs, or for a singular optimum its
    /// bang arcs and the singular torque tabulated densely enough that integrating the
    /// state under its linear interpolant meets the target within [`TABLE_AIM`].
    pub fn control_data(
        &self,
        arm: &Arm,
        e: &Endpoints,
        tol: Tolerance,
    ) -> Result<Control, IntegrationError> {
        match &self.singular {
            Some(s) => s.tabulated(arm, e, tol, TABLE_AIM).map(|(c, _)| c),
            None => Ok(Control::from_relay(&self.control)),
        }
    }

    /// The time histories of the optimum (rotated frame of (1.6)): samples at
    /// `0, dt, 2dt, …`, at every switching instant, singular arc entry and exit, and at T,
    /// the torques just after each (on a singular arc the singular torque there; at T the
    /// last arcs'). Relay optima are integrated at `tol`, singular ones (state and costate,
    /// the singular torque as feedback) at the verification tolerance of `tol`.
    pub fn samples(
        &self,
        arm: &Arm,
        e: &Endpoints,
        dt: f64,
        tol: Tolerance,
    ) -> Result<Vec<Sample>, IntegrationError> {
        match &self.singular {
            Some(s) => Ok(s
                .rows(arm, e, dt, verification_tol(tol))?
                .into_iter()
                .map(|(t, x, m)| Sample { t, x, m })
                .collect()),
            None => samples(arm, e.x0(), &self.control, dt, tol),
        }
    }
}

/// How closely the tabulated singular torque of [`Optimum::control_data`] must reproduce
/// the target (max over the state's components, by integration of its interpolant).
pub const TABLE_AIM: f64 = 1e-7;

fn inf_norm(v: &DVector<f64>) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Minimum-norm Gauss–Newton restoration of `c = 0` with `d ≥ 0`; the durations listed in
/// `frozen` keep their values, and a duration at its bound that a step would push below it
/// is frozen too (active set).
fn restore(
    arm: &Arm,
    e: &Endpoints,
    dur: &Durations,
    tol: Tolerance,
    aim: f64,
    frozen: &[usize],
    max_iter: usize,
) -> Result<(Durations, DMatrix<f64>), OptimumFailure> {
    let goal = Goal { shift: None, aim };
    restore_toward(arm, e, dur, tol, goal, frozen, max_iter)
}

/// What a restoration solves: `c(d) = shift` (`c = 0` without one) to within `aim`.
#[derive(Clone, Copy)]
struct Goal<'a> {
    shift: Option<&'a DVector<f64>>,
    aim: f64,
}

/// The homotopy's first step in λ, its largest step, and the factor a step grows by after
/// a stage that converged.
const HOMOTOPY_STEPS: (f64, f64, f64) = (0.125, 0.25, 1.5);

/// The residual each intermediate stage of the homotopy is restored to (its final stage
/// aims at the restoration's own aim).
const HOMOTOPY_STAGE_AIM: f64 = 1e-6;

/// [`restore`] from a start whose end state is far from the target, along the Newton
/// homotopy `c(d) = (1 − λ) c(d₀)`, λ from 0 (where the start `d₀` solves it) to 1:
/// near the mass matrix's bound the end state is so sensitive to the switchings that one
/// Gauss–Newton restoration from a start some way off stalls (l = 0.6, (2π, 2π/15):
/// direct transcription's control rounded to its mesh misses the target by 1.65, and
/// Gauss–Newton stops at 0.47), while stages of at most a quarter of the way converge.
/// A stage that fails halves the step once; a second failure gives up (the path ends
/// where a duration reaches 0, or at a fold). At most 17 stages.
fn restore_by_homotopy(
    arm: &Arm,
    e: &Endpoints,
    dur: &Durations,
    tol: Tolerance,
    aim: f64,
) -> Result<(Durations, DMatrix<f64>), OptimumFailure> {
    let (c0, _) = constraints(arm, e, dur, tol)?;
    let (first, largest, growth) = HOMOTOPY_STEPS;
    let (mut cur, mut lambda, mut step, mut halved) = (dur.clone(), 0.0_f64, first, false);
    loop {
        let next = (lambda + step).min(1.0);
        let shift = &c0 * (1.0 - next);
        let goal = if next < 1.0 {
            Goal {
                shift: Some(&shift),
                aim: HOMOTOPY_STAGE_AIM.max(aim),
            }
        } else {
            Goal { shift: None, aim }
        };
        match restore_toward(arm, e, &cur, tol, goal, &[], 15) {
            Ok(done) if next >= 1.0 => return Ok(done),
            Ok((d, _)) => {
                (cur, lambda) = (d, next);
                step = (step * growth).min(largest);
            }
            Err(err) if halved => return Err(err),
            Err(_) => (step, halved) = (0.5 * step, true),
        }
    }
}

/// [`restore`] toward `goal`.
fn restore_toward(
    arm: &Arm,
    e: &Endpoints,
    dur: &Durations,
    tol: Tolerance,
    goal: Goal,
    frozen: &[usize],
    max_iter: usize,
) -> Result<(Durations, DMatrix<f64>), OptimumFailure> {
    let Goal { shift, aim } = goal;
    let constraints = |d: &Durations| {
        constraints(arm, e, d, tol).map(|(c, j)| match shift {
            Some(s) => (c - s, j),
            None => (c, j),
        })
    };
    let mut cur = dur.clone();
    let (mut c, mut j) = constraints(&cur)?;
    for _ in 0..max_iter {
        let res = inf_norm(&c);
        if res <= aim {
            return Ok((cur, j));
        }
        let base = cur.flat();
        let mut fixed: Vec<bool> = (0..base.len()).map(|i| frozen.contains(&i)).collect();
        let mut step = DVector::zeros(base.len());
        for _ in 0..base.len() {
            let mut jf = j.clone();
            for (col, f) in fixed.iter().enumerate() {
                if *f {
                    jf.column_mut(col).fill(0.0);
                }
            }
            step = min_norm_solve(&jf, &(-&c), 1e-12)
                .map(|(x, _)| x)
                .ok_or(OptimumFailure::Restoration { residual: res })?;
            let newly: Vec<usize> = (0..base.len())
                .filter(|&i| !fixed[i] && base[i] <= 0.0 && step[i] < 0.0)
                .collect();
            if newly.is_empty() {
                break;
            }
            for i in newly {
                fixed[i] = true;
            }
        }
        // Backtrack until the residual drops (bounds clamp negative durations to 0).
        let mut failure = None;
        let accepted = backtrack(7, |alpha| {
            let trial: Vec<f64> = base
                .iter()
                .zip(step.iter())
                .map(|(v, s)| (v + alpha * s).max(0.0))
                .collect();
            let cand = cur.with_flat(&trial);
            match constraints(&cand) {
                Ok((c2, j2)) => (inf_norm(&c2) < res).then_some((cand, c2, j2)),
                Err(err) => {
                    failure = Some(err);
                    None
                }
            }
        });
        if let Some(err) = failure {
            return Err(err.into());
        }
        match accepted {
            Some((_, (cand, c2, j2))) => {
                cur = cand;
                c = c2;
                j = j2;
            }
            None => break,
        }
    }
    let res = inf_norm(&c);
    // Stalled within RESTORE_SLACK of the aim (see there).
    if res <= RESTORE_SLACK * aim {
        return Ok((cur, j));
    }
    Err(OptimumFailure::Restoration { residual: res })
}

/// The structure without arcs of drive durations at most `eps` (normalised relay).
fn without_short_arcs(dur: &Durations, eps: f64) -> Durations {
    let mut d = dur.clone();
    for drive in 0..2 {
        for v in d.d[drive].iter_mut() {
            if *v <= eps {
                *v = 0.0;
            }
        }
    }
    Durations::from_relay(&normalized_exact(&d.relay()))
}

/// [`normalized`] with exact coincidence (zero-length arcs only).
fn normalized_exact(u: &Relay) -> Relay {
    let t_final = u.t_final();
    let mut first = u.first_sign();
    let switches = std::array::from_fn(|d| {
        let mut out: Vec<f64> = Vec::new();
        for &s in u.switches(d) {
            if s <= 0.0 {
                first[d] = -first[d];
            } else if s < t_final {
                if out.last() == Some(&s) {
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

/// A step of [`optimise_structure`] whose predicted gain is at most this fraction of T is
/// not taken: a few units in the last place of T, a gain binary64 cannot show. The line
/// search of such a step (predicted gains of 1e-20·T are common at the end of a search)
/// fails on round-off after ten restorations. (At 1e-13 seven targets of the 61×61 map
/// at l = 0.2 changed their verdict, both ways; at 1e-15 one does: (5.6549, 3.3510)
/// ends 3.3e-10 slower and uncertified, while its mirror stays certified.)
const NEGLIGIBLE_GAIN: f64 = 1e-15;

/// Integration tolerance (never tighter than asked) of the shifted points whose Jacobians
/// give [`optimise_structure`] its reduced Hessian by differences (step `1e-6·T`): an
/// error of 1e-4 of the Hessian, which only steers the steps (restoration and the
/// reduced gradient use the full tolerance). On the 150 comparison targets the searches
/// take as many steps as with the full tolerance (24,750 against 24,738) for 4.7 % less
/// integration work in all.
const HESSIAN_TOL: f64 = 1e-10;

/// Minimises T for a structure (first signs and switch counts), starting from a
/// feasible point; arcs are removed when a step is blocked by their bound. Returns the
/// best feasible point reached and the iterations.
fn optimise_structure(
    arm: &Arm,
    e: &Endpoints,
    start: (Durations, DMatrix<f64>),
    opts: &OptimumOptions,
) -> Result<(Durations, usize), OptimumFailure> {
    let aim = 1e-2 * opts.residual_tol;
    let hessian_tol = opts.tol.at_least(HESSIAN_TOL);
    let (mut cur, mut j) = start;
    let mut iterations = 0;
    // Step length that worked last time (grown after a success): far from the optimum
    // the first trial is not wasted on a full step.
    let mut reach: f64 = 1.0;
    for _ in 0..opts.max_iter {
        iterations += 1;
        let n = cur.len();
        let n0 = cur.d[0].len();
        let g = DVector::from_fn(n, |k, _| if k < n0 { 1.0 } else { 0.0 });
        let svd = j.clone().svd(false, false);
        let s_max = svd.singular_values.max();
        let rank = svd
            .singular_values
            .iter()
            .filter(|&&v| v > 1e-10 * s_max)
            .count();
        if rank >= n {
            break;
        }
        let all_v = full_right_basis(&j);
        let z = all_v.columns(rank, n - rank).into_owned();
        let r = z.transpose() * &g;
        if r.norm() <= 1e-10 {
            break;
        }
        // Multipliers μ with Jᵀμ ≈ −g, and the reduced Hessian of μᵀc by differences.
        let mu = j
            .transpose()
            .svd(true, true)
            .solve(&(-&g), 1e-12 * s_max)
            .unwrap_or_else(|_| DVector::zeros(5));
        let base_gl = j.transpose() * &mu;
        let h = 1e-6 * cur.t_final().max(1.0);
        let k = z.ncols();
        // The shifted points' Jacobians, in parallel (the same as one after another).
        let columns: Vec<usize> = (0..k).collect();
        let jacobians = integrate::par_try_map(&columns, |&col| {
            let shifted: Vec<f64> = cur
                .flat()
                .iter()
                .enumerate()
                .map(|(i, v)| v + h * z[(i, col)])
                .collect();
            constraints(arm, e, &cur.with_flat(&shifted), hessian_tol).map(|(_, jp)| jp)
        })?;
        let mut wz = DMatrix::zeros(n, k);
        for (col, jp) in jacobians.iter().enumerate() {
            wz.set_column(col, &((jp.transpose() * &mu - &base_gl) / h));
        }
        let hr = z.transpose() * &wz;
        let hr = (&hr + hr.transpose()) * 0.5;
        let t_now = cur.t_final();
        let step_red = reduced_step(&hr, &r, t_now);
        let step = &z * &step_red;
        let predicted = -r.dot(&step_red);
        if predicted <= NEGLIGIBLE_GAIN * t_now {
            break;
        }
        // Largest step keeping every duration ≥ 0, and the arcs that block it.
        let base = cur.flat();
        let mut alpha_max: f64 = 1.0;
        for (v, s) in base.iter().zip(step.iter()) {
            if *s < 0.0 {
                alpha_max = alpha_max.min(-v / s);
            }
        }
        let alpha0 = alpha_max.min(reach);
        let accepted = backtrack(9, |a| {
            let alpha = alpha0 * a;
            let trial: Vec<f64> = base
                .iter()
                .zip(step.iter())
                .map(|(v, s)| (v + alpha * s).max(0.0))
                .collect();
            let mut cand = cur.with_flat(&trial);
            // A step that reaches a bound removes that arc (the structure changes).
            if alpha == alpha_max && alpha_max < 1.0 && alpha_max <= reach {
                cand = without_short_arcs(&cand, 1e-12 * t_now);
            }
            let (restored, jr) = restore(arm, e, &cand, opts.tol, aim, &[], 6).ok()?;
            let t_new = restored.t_final();
            (t_new < t_now && t_now - t_new >= 1e-4 * alpha * predicted.max(0.0))
                .then_some((restored, jr))
        });
        let Some((a, (restored, jr))) = accepted else {
            break;
        };
        cur = restored;
        j = jr;
        reach = (2.0 * alpha0 * a).min(1.0);
    }
    Ok((cur, iterations))
}

/// The step in the null-space coordinates from the reduced gradient `r` and Hessian `hr`:
/// Newton where `hr` is positive definite; where it is indefinite, Newton with each
/// eigenvalue replaced by its magnitude (floored at `1e-8` of the largest), a descent
/// direction scaled by the curvature along each eigenvector (steepest descent alone
/// creeps where the curvatures differ widely). A step longer than `T/2` is replaced by
/// steepest descent of length `T/20`.
fn reduced_step(hr: &DMatrix<f64>, r: &DVector<f64>, t_now: f64) -> DVector<f64> {
    let steepest = || -r * (0.05 * t_now / r.norm().max(1e-300));
    let newton = match hr.clone().cholesky() {
        Some(ch) => -ch.solve(r),
        None => {
            let eig = hr.clone().symmetric_eigen();
            let scale = eig.eigenvalues.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if scale == 0.0 || !scale.is_finite() {
                return steepest();
            }
            let mut s = DVector::zeros(r.len());
            for (i, lam) in eig.eigenvalues.iter().enumerate() {
                let v = eig.eigenvectors.column(i);
                s -= v * (v.dot(r) / lam.abs().max(1e-8 * scale));
            }
            s
        }
    };
    if newton.norm() <= 0.5 * t_now && newton.iter().all(|x| x.is_finite()) {
        newton
    } else {
        steepest()
    }
}

/// All right singular vectors of `j` (columns), ordered by decreasing singular value,
/// completed to a basis of Rⁿ.
fn full_right_basis(j: &DMatrix<f64>) -> DMatrix<f64> {
    let n = j.ncols();
    // The SVD of the square JᵀJ gives a full orthonormal basis.
    let jtj = j.transpose() * j;
    let eig = jtj.symmetric_eigen();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    DMatrix::from_fn(n, n, |r, c| eig.eigenvectors[(r, order[c])])
}

/// Inserts a needle of the opposite sign for `drive` (0 or 1) at time `t`, of width `w`
/// (inside the arc of that drive that holds t). Returns the durations and the index of
/// the needle's own duration among them.
fn with_needle(u: &Relay, drive: usize, t: f64, w: f64) -> (Durations, usize) {
    let t_final = u.t_final();
    let mut sw: [Vec<f64>; 2] = [u.switches(0).to_vec(), u.switches(1).to_vec()];
    let list = &sw[drive];
    let lo = list.iter().copied().filter(|&s| s <= t).fold(0.0, f64::max);
    let hi = list
        .iter()
        .copied()
        .filter(|&s| s > t)
        .fold(t_final, f64::min);
    let w = w.min(0.5 * (hi - lo));
    let a = (t - 0.5 * w).clamp(lo, hi - w);
    // `(hi − w) + w` can round past hi (= T): keep the needle inside its arc.
    let b = (a + w).min(hi);
    sw[drive].push(a);
    sw[drive].push(b);
    sw[drive].sort_by(f64::total_cmp);
    let relay = normalized_exact(
        &Relay::new(u.limits(), u.first_sign(), sw, t_final).expect("inside [0, T]"),
    );
    let dur = Durations::from_relay(&relay);
    // The needle is the arc of `drive` that starts at a (or the first arc if a = 0).
    let mut start = 0.0;
    let mut index = 0;
    for (k, d) in dur.d[drive].iter().enumerate() {
        if (start - a).abs() <= 1e-12 * t_final.max(1.0) {
            index = k;
            break;
        }
        start += d;
    }
    let offset = if drive == 0 { 0 } else { dur.d[0].len() };
    (dur, offset + index)
}

/// Searches the time-optimal relay control from `start` (e.g. the best three-switch
/// control): optimise the switching times, certify, insert a needle where the maximum
/// principle is violated, repeat until the certificate says `extremal`.
///
/// ```
/// use regionmap::{model::{Arm, Endpoints}, optimal, pipeline::Problem};
/// // NOTES: at l = 0.5, target (1, 2), the optimum (≈ 2.054) beats the best three-switch
/// // control (≈ 2.1317), with two switchings on each drive.
/// let arm = Arm::paper().with_l(0.5).unwrap();
/// let e = Endpoints::from_origin([1.0, 2.0]);
/// let t = Problem::builder().arm(arm).build().unwrap().solve(e.target).unwrap();
/// let best = t.answer.best().cloned().unwrap();
/// let u = best.mode.relay(&arm, best.times).unwrap();
/// let opt = optimal::optimize(&arm, &e, &u, &Default::default()).unwrap();
/// assert_eq!(opt.certificate.status, optimal::PmpStatus::Extremal);
/// assert!(opt.t_final < 2.06 && opt.control.switch_counts() == [2, 2]);
/// ```
pub fn optimize(
    arm: &Arm,
    e: &Endpoints,
    start: &Relay,
    opts: &OptimumOptions,
) -> Result<Optimum, OptimumFailure> {
    search(arm, e, start, opts, true)
}

/// [`optimize`] from a start that a plain restoration (Gauss–Newton, at most `max_iter`
/// iterations, no homotopy) brings to the end conditions, else the restoration's failure:
/// for starts built by guesswork, most of which fail (the search's pulsed starts).
pub(crate) fn optimize_if_restored(
    arm: &Arm,
    e: &Endpoints,
    start: &Relay,
    max_iter: usize,
    opts: &OptimumOptions,
) -> Result<Optimum, OptimumFailure> {
    let (start, aim) = (start_durations(start), start_aim(opts));
    let point = restore(arm, e, &start, opts.tol, aim, &[], max_iter)?;
    search_from(arm, e, point, opts, true, Limits::default_for(opts))
}

/// The optimum `parent` of a neighbouring target, continued to `e`: a singular extremal
/// by Newton on its own shooting unknowns (with its relay continued in its own structure,
/// no needles), else, or where that fails, [`optimize`] from the parent's relay.
pub fn continue_optimum(
    arm: &Arm,
    e: &Endpoints,
    parent: &Optimum,
    opts: &OptimumOptions,
) -> Result<Optimum, OptimumFailure> {
    if let Some(ps) = &parent.singular
        && let Some(s) = continued_singular(arm, e, ps, opts)
        && s.certificate.status == PmpStatus::Extremal
        && s.residual <= opts.residual_tol
    {
        let mut best = search(arm, e, &parent.control, &opts.without_needles(), false)?;
        if best.residual <= opts.residual_tol && s.control.t_final <= best.t_final + 1e-9 {
            attach_singular(&mut best, s);
            best.second_order = second_order_of(arm, e, &best, opts)?;
            return Ok(best);
        }
    }
    optimize(arm, e, &parent.control, opts)
}

/// [`optimize`]; with `singular`, a search that ends short in chattering is completed by
/// the singular extremal.
fn search(
    arm: &Arm,
    e: &Endpoints,
    start: &Relay,
    opts: &OptimumOptions,
    singular: bool,
) -> Result<Optimum, OptimumFailure> {
    let point = restored_start(arm, e, start, opts)?;
    search_from(arm, e, point, opts, singular, Limits::default_for(opts))
}

/// `start` (normalised) restored to the end conditions of `e`, with the Jacobian there: by
/// [`restore`], else, where that stalls, by [`restore_by_homotopy`] (the failure reported
/// is the first one's).
fn restored_start(
    arm: &Arm,
    e: &Endpoints,
    start: &Relay,
    opts: &OptimumOptions,
) -> Result<(Durations, DMatrix<f64>), OptimumFailure> {
    let (start, aim) = (start_durations(start), start_aim(opts));
    match restore(arm, e, &start, opts.tol, aim, &[], 15) {
        Err(plain @ OptimumFailure::Restoration { .. }) => {
            restore_by_homotopy(arm, e, &start, opts.tol, aim).map_err(|_| plain)
        }
        done => done,
    }
}

/// The durations of a start (normalised).
fn start_durations(start: &Relay) -> Durations {
    Durations::from_relay(&normalized(start))
}

/// The residual a start is restored to: 1 % of the verification's.
fn start_aim(opts: &OptimumOptions) -> f64 {
    1e-2 * opts.residual_tol
}

/// [`optimize`] in the structure of `start` (no needles, no singular completion), given
/// up (`None`) where `start`, restored to the end conditions of `e`, is slower than
/// `bound`: the optimisation from a point restored one grid step away gains little more,
/// so such a start cannot beat `bound` (the lateral repair of the optimal sweep).
pub fn optimize_below(
    arm: &Arm,
    e: &Endpoints,
    start: &Relay,
    bound: f64,
    opts: &OptimumOptions,
) -> Option<Result<Optimum, OptimumFailure>> {
    let point = match restored_start(arm, e, start, opts) {
        Ok(p) => p,
        Err(err) => return Some(Err(err)),
    };
    if point.0.t_final() > bound {
        return None;
    }
    let opts = opts.without_needles();
    Some(search_from(
        arm,
        e,
        point,
        &opts,
        false,
        Limits::default_for(&opts),
    ))
}

/// `u` with its residual `max |(3.2)|` by re-simulation at the verification tolerance;
/// where that exceeds `opts.residual_tol` (the search integrates at `opts.tol`, whose
/// error can exceed it near the mass matrix's bound: 3.4e-9 at l = 0.6), `u` restored to
/// the end conditions at the verification tolerance instead, where that meets them better.
fn verified(
    arm: &Arm,
    e: &Endpoints,
    u: Relay,
    opts: &OptimumOptions,
) -> Result<(Relay, f64), OptimumFailure> {
    let verify_tol = verification_tol(opts.tol);
    let residual = integrate::end_residual(arm, e, &u, verify_tol)?;
    if residual <= opts.residual_tol {
        return Ok((u, residual));
    }
    // Aimed at a tenth of the bound (the integration's own error at the verification
    // tolerance is some 1e-11 there); `restore` accepts up to RESTORE_SLACK times that,
    // i.e. the bound itself, so the re-simulated residual below is what decides.
    let aim = 0.1 * opts.residual_tol;
    let Ok((p, _)) = restore(arm, e, &Durations::from_relay(&u), verify_tol, aim, &[], 15) else {
        return Ok((u, residual));
    };
    let v = normalized(&p.relay());
    let r = integrate::end_residual(arm, e, &v, verify_tol)?;
    Ok(if r < residual { (v, r) } else { (u, residual) })
}

/// The search of [`search`] from a restored point, within `limits`.
fn search_from(
    arm: &Arm,
    e: &Endpoints,
    mut point: (Durations, DMatrix<f64>),
    opts: &OptimumOptions,
    singular: bool,
    limits: Limits,
) -> Result<Optimum, OptimumFailure> {
    let aim = 1e-2 * opts.residual_tol;
    let finish = |u: Relay, needles: usize, iterations: usize| -> Result<Optimum, OptimumFailure> {
        let (u, residual) = verified(arm, e, u, opts)?;
        let certificate = certify(arm, e, &u, &opts.certify)?;
        Ok(Optimum {
            t_final: u.t_final(),
            control: u,
            residual,
            certificate,
            needles,
            iterations,
            note: None,
            short: None,
            singular: None,
            second_order: SecondOrder::bare(SecondOrderStatus::NotApplicable, "not tested"),
            bunch: None,
        })
    };
    let mut iterations = 0;
    // The start itself is verified and certified only where no optimised point beats it.
    let start = normalized(&point.0.relay());
    let mut best: Option<Optimum> = None;
    let settled = |o: &Optimum| o.settled(opts);
    let (mut needles, mut tried) = (0, 0);
    loop {
        let (found, it) = optimise_pruned(arm, e, point, opts, aim)?;
        iterations += it;
        let candidate = finish(normalized(&found.relay()), needles, iterations)?;
        let gain = best.as_ref().map_or(start.t_final(), |b| b.t_final) - candidate.t_final;
        let missed = candidate.residual;
        let usable = missed <= opts.residual_tol;
        let best = match best {
            _ if usable && gain >= -1e-12 => best.insert(candidate),
            Some(ref mut b) => b,
            None => best.insert(finish(start.clone(), 0, 0)?),
        };
        // Stop when certified, out of needles, or when a needle bought (next to) nothing:
        // ever smaller gains from ever more switches mark a singular arc, where relay
        // controls only approach the optimum.
        let switches = best.control.switch_counts().iter().sum::<usize>();
        let gained = usable && gain > limits.min_gain * best.t_final;
        let mut negligible = needles > 0 && !gained;
        // On an order-2 arc, a needle that gains nothing is tried at the next site.
        let sites = (limits.sites > 1).then(|| needle_sites(&best.control, &best.certificate));
        if let Some(sites) = &sites {
            if needles > 0 && gained {
                tried = 0;
            } else if negligible && tried + 1 < limits.sites.min(sites.len()) {
                tried += 1;
                negligible = false;
            }
        }
        if settled(best) || needles >= limits.needles || negligible {
            if !settled(best) {
                let (short, note) = why_stopped(best, needles, negligible, usable, gain, missed);
                (best.short, best.note) = (Some(short), Some(note));
            }
            break;
        }
        // A needle where the maximum principle is violated most; narrower if the end
        // conditions cannot be restored after it.
        let site = match &sites {
            Some(sites) => sites.get(tried).copied(),
            None => best.certificate.violation_at,
        };
        let Some((drive, t)) = site else {
            best.short = Some(ShortReason::Unlocated);
            best.note = Some("stopped: the certificate names no time for a needle".into());
            break;
        };
        if switches + 2 > limits.switches {
            best.short = Some(ShortReason::MaxSwitchings);
            best.note = Some(format!("stopped: more than {} switchings", limits.switches));
            break;
        }
        let Some(p) = needled(arm, e, best, drive - 1, t, opts.tol, aim) else {
            best.short = Some(ShortReason::NeedleInfeasible);
            best.note = Some("stopped: no needle could be inserted feasibly".into());
            break;
        };
        point = p;
        needles += 1;
    }
    let mut best = best.expect("the loop runs at least once");
    best.iterations = iterations;
    if singular && !settled(&best) {
        try_singular(arm, e, &mut best, opts);
    }
    best.second_order = second_order_of(arm, e, &best, opts)?;
    Ok(best)
}

/// [`optimise_structure`] from `point`, and again without the arcs it leaves far shorter
/// than the motion where dropping them costs nothing (they are round-off). Without such an
/// arc the structure is not optimised again: pruning only round-trips the durations
/// through switching times, the same point up to the last bits.
fn optimise_pruned(
    arm: &Arm,
    e: &Endpoints,
    point: (Durations, DMatrix<f64>),
    opts: &OptimumOptions,
    aim: f64,
) -> Result<(Durations, usize), OptimumFailure> {
    let (found, it) = optimise_structure(arm, e, point, opts)?;
    let short = 1e-6 * found.t_final();
    if found.d.iter().flatten().any(|&v| v <= short)
        && let Ok((p, jp)) = restore(
            arm,
            e,
            &without_short_arcs(&found, short),
            opts.tol,
            aim,
            &[],
            15,
        )
        && p.t_final() <= found.t_final() + 1e-10
    {
        return Ok((optimise_structure(arm, e, (p, jp), opts)?.0, it));
    }
    Ok((found, it))
}

/// Why the needle search of [`search_from`] ended at `best` short of a certified
/// extremal, after `needles` needles: the last one bought (next to) nothing
/// (`negligible`, by `gain`), with a usable optimum or one that `missed` the target; or
/// the needles ran out.
fn why_stopped(
    best: &Optimum,
    needles: usize,
    negligible: bool,
    usable: bool,
    gain: f64,
    missed: f64,
) -> (ShortReason, String) {
    let (d, t) = best.certificate.violation_at.unwrap_or((0, 0.0));
    let violation = best.certificate.max_violation;
    match (negligible, usable) {
        (false, _) => (
            ShortReason::MaxNeedles,
            format!("stopped after {needles} needles"),
        ),
        (true, true) => (
            ShortReason::NegligibleGain,
            format!(
                "stopped: the last needle gained {gain:.1e} in T; remaining violation {violation:.1e} of σ{d} near t = {t:.4} \
                 (switchings bunching up there suggest a singular arc, which relay controls only approach)"
            ),
        ),
        (true, false) => (
            ShortReason::NeedleInfeasible,
            format!(
                "stopped: the optimum after the last needle misses the target by {missed:.1e}, \
                 restored at the verification tolerance too; remaining violation {violation:.1e} of σ{d} near t = {t:.4}"
            ),
        ),
    }
}

/// `best`'s control with a needle of drive `drive` (0 or 1) at `t`, restored to the end
/// conditions: of width 1e-3·T, else 1e-4·T, else 1e-5·T. The needle's width is held in
/// the restoration, so that feasibility is not bought by undoing it; the optimisation
/// then grows or drops it.
fn needled(
    arm: &Arm,
    e: &Endpoints,
    best: &Optimum,
    drive: usize,
    t: f64,
    tol: Tolerance,
    aim: f64,
) -> Option<(Durations, DMatrix<f64>)> {
    [1e-3, 1e-4, 1e-5].into_iter().find_map(|width| {
        let (dur, needle) = with_needle(&best.control, drive, t, width * best.t_final);
        restore(arm, e, &dur, tol, aim, &[needle], 15).ok()
    })
}

/// The second-order verdict on `best`: tested for certified bang-bang optima.
fn second_order_of(
    arm: &Arm,
    e: &Endpoints,
    best: &Optimum,
    opts: &OptimumOptions,
) -> Result<SecondOrder, IntegrationError> {
    if !opts.second_order {
        return Ok(SecondOrder::bare(
            SecondOrderStatus::NotApplicable,
            "not tested (OptimumOptions::second_order is off)",
        ));
    }
    if best.singular.is_some() {
        return Ok(SecondOrder::bare(
            SecondOrderStatus::NotApplicable,
            "a singular arc: the bang-bang sufficient conditions do not apply",
        ));
    }
    if let (PmpStatus::Singular, Some(d)) =
        (best.certificate.status, best.certificate.singular_drive)
        && best.residual <= opts.residual_tol
    {
        // The first-order conditions hold; they leave M_d free (l = 0, inside Φ1 and Φ2).
        return Ok(SecondOrder::bare(
            SecondOrderStatus::NotApplicable,
            format!(
                "σ{d} vanishes identically (the maximum principle leaves M{d} undetermined): \
                 the bang-bang sufficient conditions do not apply"
            ),
        ));
    }
    if best.certificate.status != PmpStatus::Extremal || best.residual > opts.residual_tol {
        return Ok(SecondOrder::bare(
            SecondOrderStatus::NotApplicable,
            "not a certified extremal (the first-order conditions fail)",
        ));
    }
    second_order(arm, e, &best.control, &best.certificate.samples, opts)
}

/// Where the relay search ended short with switchings bunching up, solves for the
/// singular extremal they approach and reports it instead when it is certified and no
/// slower. Not where the bunch reads as an arc of order 2 ([`order_two_bunch`]): there
/// `∂σ_d''/∂M_d` vanishes, and with it the order-1 singular torque `−A/B` that the
/// shooting integrates (on the 61×61 maps such shootings, 248 at l = 0.5 and 231 at
/// l = 0.2, gave no arc at all; leaving them out cut the sweeps' CPU time by 18 % and
/// 25 %, their outputs byte-identical).
fn try_singular(arm: &Arm, e: &Endpoints, best: &mut Optimum, opts: &OptimumOptions) {
    if order_two_bunch(arm, e, best, opts) {
        return;
    }
    let Some(s) = singular_extremal(arm, e, &best.control, &best.certificate, opts) else {
        return;
    };
    let ok = s.certificate.status == PmpStatus::Extremal
        && s.residual <= opts.residual_tol
        && s.control.t_final <= best.t_final + 1e-9;
    if ok {
        attach_singular(best, s);
    }
}

/// Where the search of `best` ended short with switchings bunching up (no singular
/// extremal in their place): reads what they approach ([`bunch`]) into `best.bunch`, adds
/// it to the note, and names an arc of order 2 as the reason
/// ([`ShortReason::OrderTwoArc`]). Where `best` is a certified relay whose switchings
/// bunch on an arc of order 2 (within the certificate's tolerance, it approximates that
/// arc's chattering optimum), the bunch and the note say so. The pipeline applies it to
/// every final answer (the sweep's and `solve`'s alike) and [`super::analyse`] to its
/// own; [`optimize`] leaves it to the caller. Nothing else of `best` changes.
///
/// ```
/// use regionmap::{model::{Arm, Endpoints}, optimal, pipeline::Problem};
/// let arm = Arm::paper().with_l(0.5).unwrap();
/// let e = Endpoints::from_origin([-2.5132741228718345, -5.654866776461628]);
/// let t = Problem::builder().arm(arm).grid(61).build().unwrap().solve(e.target).unwrap();
/// let best = t.answer.best().cloned().unwrap();
/// let u = best.mode.relay(&arm, best.times).unwrap();
/// // Stopped at 12 switchings: short, on an arc of order 2.
/// let stop = optimal::OptimumOptions { chatter_switches: 0, ..Default::default() };
/// let mut o = optimal::optimize(&arm, &e, &u, &stop).unwrap();
/// assert!(o.bunch.is_none());
/// optimal::read_bunch(&arm, &e, &mut o, &stop);
/// assert_eq!(o.bunch.as_ref().map(|b| (b.drive, b.order)), Some((2, 2)));
/// assert_eq!(o.short, Some(regionmap::status::ShortReason::OrderTwoArc));
/// // Going on along the arc (the default): a relay within the certificate's tolerance,
/// // read as what it approximates.
/// let opts = optimal::OptimumOptions::default();
/// let mut o = optimal::optimize(&arm, &e, &u, &opts).unwrap();
/// optimal::go_on_chattering(&arm, &e, &mut o, &opts);
/// optimal::read_bunch(&arm, &e, &mut o, &opts);
/// assert!(o.certificate.status.is_certified());
/// assert_eq!(o.bunch.as_ref().map(|b| (b.drive, b.order)), Some((2, 2)));
/// ```
pub fn read_bunch(arm: &Arm, e: &Endpoints, best: &mut Optimum, opts: &OptimumOptions) {
    if best.singular.is_some() || best.bunch.is_some() {
        return;
    }
    if best.settled(opts) {
        return read_certified_bunch(arm, e, best, opts);
    }
    let stop = best.note.clone().unwrap_or_else(|| "stopped".into());
    match bunch(arm, e, &best.control, &best.certificate, opts.tol) {
        Ok(None) => {}
        Ok(Some(b)) => {
            best.note = Some(if b.order == 2 {
                best.short = Some(ShortReason::OrderTwoArc);
                format!(
                    "{stop}; {}: a singular arc of order 2, whose junctions with bang arcs \
                     chatter (Fuller); not solved (regionmap's singular arcs are of order 1)",
                    b.describe()
                )
            } else {
                format!("{stop}; {}", b.describe())
            });
            best.bunch = Some(b);
        }
        Err(err) => {
            best.note = Some(format!(
                "{stop}; the bunch of switchings was not read: {err}"
            ))
        }
    }
}

/// [`read_bunch`] of a certified relay: where its switchings bunch on a singular arc of
/// order 2 (it meets the certificate's tolerance as an approximation of that arc's
/// chattering optimum), the bunch and a note say so; nothing else changes.
fn read_certified_bunch(arm: &Arm, e: &Endpoints, best: &mut Optimum, opts: &OptimumOptions) {
    if best.certificate.violation_at.is_none() {
        return;
    }
    let Ok(Some(b)) = bunch(arm, e, &best.control, &best.certificate, opts.tol) else {
        return;
    };
    if b.order != 2 {
        return;
    }
    let read = format!(
        "an extremal within the certificate's tolerance (largest wrong-sign σ {:.1e}) whose {} \
         switchings approximate a singular arc of order 2; {}; its junctions with bang arcs \
         chatter (Fuller), so no relay attains that arc's optimum, and T bounds it from above",
        best.certificate.max_violation,
        best.control.switch_counts().iter().sum::<usize>(),
        b.describe()
    );
    best.note = Some(match best.note.take() {
        Some(n) => format!("{n}; {read}"),
        None => read,
    });
    best.bunch = Some(b);
}

/// Reports the singular extremal `s` as `best`'s optimum (its relay control stays, as the
/// best relay approach).
fn attach_singular(best: &mut Optimum, s: SingularSolution) {
    let a = &s.control.arc;
    best.short = None;
    best.note = Some(format!(
        "singular arc of M{} on [{:.6}, {:.6}] (torque {:.4} … {:.4}); the best relay control, with {} switchings, approaches it with T = {:.9}",
        a.drive,
        a.t_entry,
        a.t_exit,
        a.torque_range[0],
        a.torque_range[1],
        best.control.switch_counts().iter().sum::<usize>(),
        best.t_final
    ));
    best.t_final = s.control.t_final;
    best.residual = s.residual;
    best.certificate = s.certificate.clone();
    best.singular = Some(s);
}

/// Largest total number of switchings the search builds (beyond it, it stops);
/// [`go_on_chattering`] goes on past it on an order-2 arc.
pub const MAX_SWITCHES: usize = 12;

/// The smallest gain in T, relative to T, for which a needle counts: below it the search
/// calls further gains negligible and stops.
const MIN_GAIN: f64 = 1e-8;
/// [`MIN_GAIN`] where the search goes on along an order-2 arc
/// ([`OptimumOptions::chatter_switches`]): any gain above round-off.
const CHATTER_MIN_GAIN: f64 = 1e-12;

/// How far the needle search goes: needles, switchings, the smallest gain it goes on for.
struct Limits {
    needles: usize,
    switches: usize,
    min_gain: f64,
    /// How many sites of violation ([`needle_sites`]) a needle is tried at before a
    /// needle that gains nothing ends the search.
    sites: usize,
}

/// Sites a needle is tried at on an order-2 arc, one after the other while none gains.
const CHATTER_SITES: usize = 12;

/// The largest wrong-sign σ_d on every arc of every drive (away from its switchings, as
/// the certificate reads it), largest first: `(drive, t)`, drive 1 or 2.
fn needle_sites(u: &Relay, c: &Certificate) -> Vec<(usize, f64)> {
    let windows = SwitchWindows::of_relay(u);
    let mut best: Vec<(f64, usize, f64)> = Vec::new();
    for d in 0..2 {
        let sw = u.switches(d);
        let mut arc = usize::MAX;
        for s in &c.samples {
            if windows.near(d, s.t) {
                continue;
            }
            let wrong = -s.sigma[d] * s.m[d].signum();
            if wrong <= 0.0 {
                continue;
            }
            let k = sw.partition_point(|&st| st < s.t);
            if k != arc {
                best.push((wrong, d + 1, s.t));
                arc = k;
            } else if let Some(last) = best.last_mut().filter(|l| wrong > l.0) {
                *last = (wrong, d + 1, s.t);
            }
        }
    }
    best.sort_by(|a, b| b.0.total_cmp(&a.0));
    best.into_iter().map(|(_, d, t)| (d, t)).collect()
}

impl Limits {
    fn default_for(opts: &OptimumOptions) -> Self {
        Self {
            needles: opts.max_needles,
            switches: MAX_SWITCHES,
            min_gain: MIN_GAIN,
            sites: 1,
        }
    }

    /// On an order-2 arc: needles enough for `chatter_switches`, any gain above round-off.
    fn chattering(opts: &OptimumOptions) -> Self {
        Self {
            needles: opts.max_needles + opts.chatter_switches.div_ceil(2),
            switches: opts.chatter_switches,
            min_gain: CHATTER_MIN_GAIN,
            sites: CHATTER_SITES,
        }
    }
}

/// Where the search of `best` ended short with its switchings bunching on a singular arc
/// of order 2 ([`bunch()`]), goes on from its relay with needles up to
/// [`OptimumOptions::chatter_switches`] switchings in all, while a needle gains anything
/// (a needle that gains nothing is tried at the next of up to 12 sites of violation), and
/// reports that relay instead where it is no slower: relays approach the arc's
/// chattering optimum from above, and one may meet the certificate's tolerance. Applied
/// once per reported answer, before [`read_bunch`] (the sweep's and `solve`'s alike, and
/// [`super::analyse`]'s); the search along the chain stops at [`MAX_SWITCHES`].
///
/// ```
/// use regionmap::{model::{Arm, Endpoints}, optimal, pipeline::Problem};
/// let arm = Arm::paper().with_l(0.5).unwrap();
/// let e = Endpoints::from_origin([-2.5132741228718345, -5.654866776461628]);
/// let t = Problem::builder().arm(arm).grid(61).build().unwrap().solve(e.target).unwrap();
/// let best = t.answer.best().cloned().unwrap();
/// let u = best.mode.relay(&arm, best.times).unwrap();
/// let opts = optimal::OptimumOptions::default();
/// let mut o = optimal::optimize(&arm, &e, &u, &opts).unwrap();
/// assert!(!o.certificate.status.is_certified());
/// let t12 = o.t_final;
/// optimal::go_on_chattering(&arm, &e, &mut o, &opts);
/// assert!(o.certificate.status.is_certified() && o.t_final <= t12);
/// ```
pub fn go_on_chattering(arm: &Arm, e: &Endpoints, best: &mut Optimum, opts: &OptimumOptions) {
    let asked = opts.chatter_switches > MAX_SWITCHES && opts.max_needles > 0;
    if !asked || best.settled(opts) || best.singular.is_some() {
        return;
    }
    if best.residual > opts.residual_tol || !order_two_bunch(arm, e, best, opts) {
        return;
    }
    let Ok(point) = restored_start(arm, e, &best.control, opts) else {
        return;
    };
    let Ok(mut next) = search_from(arm, e, point, opts, false, Limits::chattering(opts)) else {
        return;
    };
    if next.residual <= opts.residual_tol && next.t_final <= best.t_final + 1e-12 {
        next.needles += best.needles;
        next.iterations += best.iterations;
        *best = next;
    }
}

/// Whether `best`'s switchings bunch on a singular arc of order 2 ([`bunch()`]).
fn order_two_bunch(arm: &Arm, e: &Endpoints, best: &Optimum, opts: &OptimumOptions) -> bool {
    matches!(
        bunch(arm, e, &best.control, &best.certificate, opts.tol),
        Ok(Some(b)) if b.order == 2
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reduced_step_is_newton_where_positive_definite() {
        let hr = DMatrix::from_row_slice(2, 2, &[4.0, 1.0, 1.0, 3.0]);
        let r = DVector::from_vec(vec![1e-3, -2e-3]);
        let s = reduced_step(&hr, &r, 2.0);
        // Newton: hr · s = −r.
        assert!((&hr * &s + &r).norm() <= 1e-15);
    }

    #[test]
    fn the_reduced_step_descends_and_follows_curvature_where_indefinite() {
        // Curvatures 1e4, 1 and −1e-2 along the axes.
        let hr = DMatrix::from_diagonal(&DVector::from_vec(vec![1e4, 1.0, -1e-2]));
        let r = DVector::from_vec(vec![1e-3, 1e-3, 1e-3]);
        let s = reduced_step(&hr, &r, 2.0);
        assert!(r.dot(&s) < 0.0, "a descent direction");
        // Each component is −r_i / |λ_i|: the stiff direction does not dictate the step
        // (steepest descent would move all three alike).
        for (i, lam) in [1e4, 1.0, 1e-2].iter().enumerate() {
            assert!(
                (s[i] + r[i] / lam).abs() <= 1e-15,
                "component {i}: {}",
                s[i]
            );
        }
    }

    #[test]
    fn an_overlong_reduced_step_falls_back_to_steepest_descent() {
        let hr = DMatrix::from_diagonal(&DVector::from_vec(vec![1e-9, 1.0]));
        let r = DVector::from_vec(vec![1.0, 0.0]);
        let s = reduced_step(&hr, &r, 2.0);
        assert!((s.norm() - 0.1).abs() <= 1e-15 && s[0] < 0.0);
    }

    #[test]
    fn a_needle_at_the_end_stays_inside_t() {
        // From an l = 0.2 sweep: the needle's end `(T − w) + w` rounded past T.
        let t_final = 2.652_005_133_046_319_2;
        let u = Relay::new(
            [2.0, 1.0],
            [1, 1],
            [
                vec![
                    0.166_430_760_958_110_44,
                    1.487_862_010_299_255_2,
                    2.647_433_815_864,
                ],
                vec![],
            ],
            t_final,
        )
        .unwrap();
        let (dur, index) = with_needle(&u, 0, 2.6519, 0.01);
        let relay = dur.relay();
        assert!(relay.switches(0).iter().all(|&s| s <= t_final));
        assert!(index < dur.d[0].len());
    }
}
