//! Switching-time solvers for one target: the three-switch modes (3.1), system (3.2).
//!
//! The momentum law of NOTES (`K' = M1`, `K(0) = K(T) = 0`) fixes one unknown exactly:
//! `t1 = T/2` in mode (3.1)(1) and `t3 − t2 = T/2` in mode (3.1)(2). Three unknowns
//! remain for the four equations (3.2), of which one velocity condition is then implied.
//! They are found by Levenberg–Marquardt on all four residuals, with the exact Jacobian
//! from the variational equations, steps projected onto `0 ≤ t1 ≤ T`, `0 ≤ t2 ≤ t3 ≤ T`,
//! and, should that fail from the linear guess, continuation in `l` from `l = 0` where
//! the closed form of section 2 is exact.

use std::fmt;

use nalgebra::{Matrix3, Vector3};
use thiserror::Error;

use crate::integrate::{self, IntegrationError, Tolerance};
use crate::linear;
use crate::model::{Arm, Endpoints, State};
use crate::modes::{Mode, OneSwitch, Region, SwitchTimes};

/// Largest `max |residual of (3.2)|` of a converged solution.
pub const RESIDUAL_TOL: f64 = 1e-10;

/// Options of the switching-time solvers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverOptions {
    /// Integration tolerance.
    pub tol: Tolerance,
    /// Converged means `max |(3.2)| ≤ residual_tol`, checked by re-simulation at a
    /// tolerance 100 times tighter.
    pub residual_tol: f64,
    /// Iteration limit of one Levenberg–Marquardt run.
    pub max_iter: usize,
    /// Try continuation in `l` when the direct solve fails.
    pub continuation: bool,
    /// Continuation from a seed at another target halves its step at most this many
    /// times (0: only the direct step).
    pub path_halvings: u32,
    /// Last resort when nothing else converged: a fixed grid of starting guesses around
    /// the closed form (see [`multistart_guesses`]); the first converged solution is kept.
    pub multistart: bool,
}

impl Default for SolverOptions {
    fn default() -> Self {
        Self {
            tol: integrate::DEFAULT_TOL,
            residual_tol: RESIDUAL_TOL,
            max_iter: 60,
            continuation: true,
            path_halvings: 5,
            multistart: true,
        }
    }
}

/// Why a mode has no reported solution.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SolveFailure {
    /// The iteration ran into a constraint of (3.1) and could not lower the residual:
    /// the target lies outside this mode's region.
    #[error(
        "no solution in this mode: the constraint {bound} is active at max |(3.2)| = {residual:.3e}"
    )]
    ConstraintActive {
        /// The active constraint, e.g. `t3 ≤ T`.
        bound: &'static str,
        /// Residual where it stopped.
        residual: f64,
    },
    /// No step lowers the residual and no constraint is active (a local minimum).
    #[error("stalled at a local minimum, max |(3.2)| = {residual:.3e}")]
    Stalled {
        /// Residual where it stopped.
        residual: f64,
    },
    /// The iteration limit was reached.
    #[error("no convergence in {iterations} iterations, max |(3.2)| = {residual:.3e}")]
    MaxIterations {
        /// Iterations done.
        iterations: usize,
        /// Residual where it stopped.
        residual: f64,
    },
    /// The integrator failed.
    #[error("integration failed: {0}")]
    Integration(#[from] IntegrationError),
    /// Re-simulation at a tighter tolerance does not confirm the solution.
    #[error("re-simulation at a tighter tolerance gives max |(3.2)| = {residual:.3e}")]
    Verification {
        /// The re-simulated residual.
        residual: f64,
    },
}

impl SolveFailure {
    /// Short machine-readable name (the `status` field of JSON and CSV).
    pub fn status(&self) -> &'static str {
        match self {
            SolveFailure::ConstraintActive { .. } => "constraint_active",
            SolveFailure::Stalled { .. } => "stalled",
            SolveFailure::MaxIterations { .. } => "max_iterations",
            SolveFailure::Integration(_) => "integration_failed",
            SolveFailure::Verification { .. } => "verification_failed",
        }
    }
}

/// A converged three-switch solution.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeSolution {
    /// The mode.
    pub mode: Mode,
    /// Its switching times and T (dimensionless).
    pub times: SwitchTimes,
    /// `max |(3.2)|` by re-simulation at the tighter tolerance.
    pub residual: f64,
    /// Levenberg–Marquardt iterations (all continuation steps included).
    pub iterations: usize,
    /// End state and Jacobian at the solution (a warm start for neighbours); boxed, and
    /// dropped by the grid sweep once no neighbour needs it.
    pub linearization: Option<Box<Linearization>>,
}

/// The unknowns `p` of a kind and the times they stand for.
fn times_of(kind: OneSwitch, p: &Vector3<f64>) -> SwitchTimes {
    match kind {
        OneSwitch::M1 => SwitchTimes {
            t1: 0.5 * p[2],
            t2: p[0],
            t3: p[1],
            t_final: p[2],
        },
        OneSwitch::M2 => SwitchTimes {
            t1: p[0],
            t2: p[1],
            t3: p[1] + 0.5 * p[2],
            t_final: p[2],
        },
    }
}

fn unknowns_of(kind: OneSwitch, t: &SwitchTimes) -> Vector3<f64> {
    match kind {
        OneSwitch::M1 => Vector3::new(t.t2, t.t3, t.t_final),
        OneSwitch::M2 => Vector3::new(t.t1, t.t2, t.t_final),
    }
}

const T_MIN: f64 = 1e-9;

/// Projects onto the constraints of (3.1); returns the active ones.
fn project(kind: OneSwitch, p: &mut Vector3<f64>) -> Option<&'static str> {
    let mut active = None;
    if p[2] < T_MIN {
        p[2] = T_MIN;
        active = Some("T > 0");
    }
    let t = p[2];
    match kind {
        OneSwitch::M1 => {
            if p[1] > t {
                p[1] = t;
                active = Some("t3 ≤ T");
            }
            if p[1] < 0.0 {
                p[1] = 0.0;
                active = Some("t3 ≥ 0");
            }
            if p[0] > p[1] {
                p[0] = p[1];
                active = Some("t2 ≤ t3");
            }
            if p[0] < 0.0 {
                p[0] = 0.0;
                active = Some("t2 ≥ 0");
            }
        }
        OneSwitch::M2 => {
            if p[0] > t {
                p[0] = t;
                active = Some("t1 ≤ T");
            }
            if p[0] < 0.0 {
                p[0] = 0.0;
                active = Some("t1 ≥ 0");
            }
            if p[1] > 0.5 * t {
                p[1] = 0.5 * t;
                active = Some("t3 ≤ T");
            }
            if p[1] < 0.0 {
                p[1] = 0.0;
                active = Some("t2 ≥ 0");
            }
        }
    }
    active
}

/// Which constraints hold with equality at `p` (up to round-off).
fn on_bound(kind: OneSwitch, p: &Vector3<f64>) -> Option<&'static str> {
    let eps = 1e-12 * p[2].abs().max(1.0);
    let t = p[2];
    match kind {
        OneSwitch::M1 => {
            if (t - p[1]).abs() <= eps {
                Some("t3 ≤ T")
            } else if p[0].abs() <= eps {
                Some("t2 ≥ 0")
            } else if (p[1] - p[0]).abs() <= eps {
                Some("t2 ≤ t3")
            } else {
                None
            }
        }
        OneSwitch::M2 => {
            if (0.5 * t - p[1]).abs() <= eps {
                Some("t3 ≤ T")
            } else if p[1].abs() <= eps {
                Some("t2 ≥ 0")
            } else if p[0].abs() <= eps {
                Some("t1 ≥ 0")
            } else if (t - p[0]).abs() <= eps {
                Some("t1 ≤ T")
            } else {
                None
            }
        }
    }
}

struct Eval {
    r: [f64; 4],
    jac: [[f64; 3]; 4],
    x_final: State,
}

impl Eval {
    fn linearization(&self, times: SwitchTimes) -> Linearization {
        Linearization {
            times,
            x_final: self.x_final,
            jac: self.jac,
        }
    }
}

/// End state and Jacobian of (3.2) with respect to the unknowns of a mode, at given
/// times: a solution's linearization, which warm-starts a neighbouring target without
/// a new integration (the residual there is `x(T) − target`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Linearization {
    /// The times it was computed at.
    pub times: SwitchTimes,
    /// `x(T)` in the rotated frame of (1.6).
    pub x_final: State,
    /// `∂x(T)/∂p`, `p = (t2, t3, T)` for (3.1)(1), `(t1, t2, T)` for (3.1)(2).
    pub jac: [[f64; 3]; 4],
}

/// An iteration that converged.
struct Converged {
    times: SwitchTimes,
    iterations: usize,
    lin: Linearization,
    /// `max |(3.2)|` when the last evaluation ran at the verification tolerance.
    verified: Option<f64>,
}

fn max_abs(r: &[f64; 4]) -> f64 {
    r.iter().fold(0.0, |m, v| m.max(v.abs()))
}

fn sum_sq(r: &[f64; 4]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

fn residual_vec(x: &State, target: &State) -> [f64; 4] {
    std::array::from_fn(|i| x[i] - target[i])
}

fn evaluate(
    arm: &Arm,
    x0: State,
    target: &State,
    mode: Mode,
    p: &Vector3<f64>,
    tol: Tolerance,
) -> Result<Eval, IntegrationError> {
    let t = times_of(mode.kind, p);
    let u = mode.relay(arm, t).expect("projected times are feasible");
    let s = integrate::sensitivity(arm, x0, &u, tol)?;
    let r = residual_vec(&s.x_final, target);
    // Columns: ∂x(T)/∂p_k, with the momentum law's t1 = T/2 or t3 = t2 + T/2 built in.
    let col: [State; 3] = match mode.kind {
        OneSwitch::M1 => {
            let (d1, d2) = (&s.d_switch[0], &s.d_switch[1]);
            [
                d2[0],
                d2[1],
                std::array::from_fn(|i| s.d_final_time[i] + 0.5 * d1[0][i]),
            ]
        }
        OneSwitch::M2 => {
            let (d1, d2) = (&s.d_switch[0], &s.d_switch[1]);
            [
                d2[0],
                std::array::from_fn(|i| d1[0][i] + d1[1][i]),
                std::array::from_fn(|i| s.d_final_time[i] + 0.5 * d1[1][i]),
            ]
        }
    };
    let jac = std::array::from_fn(|i| [col[0][i], col[1][i], col[2][i]]);
    Ok(Eval {
        r,
        jac,
        x_final: s.x_final,
    })
}

/// The state alone at `p` (tight evaluations near the root), keeping the Jacobian of
/// `jac_from`: the next step, if one is needed, is a chord step.
fn evaluate_state(
    arm: &Arm,
    x0: State,
    target: &State,
    mode: Mode,
    p: &Vector3<f64>,
    jac_from: &Eval,
    tol: Tolerance,
) -> Result<Eval, IntegrationError> {
    let u = mode
        .relay(arm, times_of(mode.kind, p))
        .expect("projected times are feasible");
    let x = integrate::final_state(arm, x0, &u, tol)?;
    Ok(Eval {
        r: residual_vec(&x, target),
        jac: jac_from.jac,
        x_final: x,
    })
}

/// Residual `max |(3.2)|` of mode `mode` with times `t`, simulated at `tol`.
pub fn residual(
    arm: &Arm,
    e: &Endpoints,
    mode: Mode,
    t: SwitchTimes,
    tol: Tolerance,
) -> Result<f64, IntegrationError> {
    let u = match mode.relay(arm, t) {
        Ok(u) => u,
        Err(_) => return Ok(f64::INFINITY),
    };
    let x = integrate::final_state(arm, e.x0(), &u, tol)?;
    Ok(max_abs(&residual_vec(&x, &e.x_target())))
}

/// The tolerance of the verifying re-simulation.
pub fn verification_tol(tol: Tolerance) -> Tolerance {
    Tolerance {
        rtol: (tol.rtol * 1e-2).max(1e-14),
        atol: (tol.atol * 1e-2).max(1e-14),
    }
}

/// Levenberg–Marquardt from `guess` (with its linearization if known); returns the
/// (unverified) times.
fn levenberg_marquardt(
    arm: &Arm,
    e: &Endpoints,
    mode: Mode,
    guess: SwitchTimes,
    known: Option<&Linearization>,
    opts: &SolverOptions,
) -> Result<Converged, SolveFailure> {
    let x0 = e.x0();
    let target = e.x_target();
    let kind = mode.kind;
    let mut p = unknowns_of(kind, &guess);
    project(kind, &mut p);
    // Far from the root the integration runs looser (1e-6 above a residual of 1e-2, 1e-7
    // above 1e-3, 1e-9 above 1e-5, never looser than asked). Near the root a point is evaluated (state
    // only, the Jacobian kept) at the solve tolerance and the next one at the
    // verification tolerance: that last evaluation is the re-simulation that certifies
    // the solution, and convergence is judged on it alone.
    let at_least = |t: f64| Tolerance {
        rtol: opts.tol.rtol.max(t),
        atol: opts.tol.atol.max(t),
    };
    let (loosest, looser, loose) = (at_least(1e-6), at_least(1e-7), at_least(1e-9));
    let verify_tol = verification_tol(opts.tol);
    #[derive(Clone, Copy, PartialEq, PartialOrd)]
    enum Level {
        Loose,
        Solve,
        Verified,
    }
    // A seed's own linearization gives the first residual without an integration (its
    // end state was verified).
    let (mut ev, mut level) = match known {
        Some(lin) if unknowns_of(kind, &lin.times) == p => (
            Eval {
                r: residual_vec(&lin.x_final, &target),
                jac: lin.jac,
                x_final: lin.x_final,
            },
            Level::Verified,
        ),
        _ => (evaluate(arm, x0, &target, mode, &p, loosest)?, Level::Loose),
    };
    let mut cost = sum_sq(&ev.r);
    let mut mu: Option<f64> = None;
    let mut nu: f64 = 2.0;
    // Iterate past the bound, towards the floor set by the integration error.
    let aim = 1e-1 * opts.residual_tol;
    // A crawl (cost not halved in 8 iterations) far from a root is a local minimum.
    let mut cost_mark = cost;
    for iter in 0..opts.max_iter {
        let res = max_abs(&ev.r);
        if res <= aim && level == Level::Verified {
            return Ok(converged(kind, &p, iter, &ev, true));
        }
        // Sharpen the current point before the final steps.
        let sharpen = if res <= aim {
            Some(verify_tol)
        } else if res <= 1e-5 && level == Level::Loose {
            Some(opts.tol)
        } else {
            None
        };
        if let Some(tol) = sharpen {
            ev = evaluate_state(arm, x0, &target, mode, &p, &ev, tol)?;
            cost = sum_sq(&ev.r);
            level = if tol == verify_tol {
                Level::Verified
            } else {
                Level::Solve
            };
            continue;
        }
        if iter % 8 == 7 {
            if cost > 0.5 * cost_mark && res > 1e3 * opts.residual_tol {
                return stop(kind, &p, &ev, iter, opts);
            }
            cost_mark = cost;
        }
        let j = nalgebra::Matrix4x3::from_fn(|r, c| ev.jac[r][c]);
        let rv = nalgebra::Vector4::from_column_slice(&ev.r);
        let jtj: Matrix3<f64> = j.transpose() * j;
        let g: Vector3<f64> = j.transpose() * rv;
        let scale = jtj.diagonal().max().max(1e-300);
        // Stationary on an active bound (projected gradient ≈ 0): no root of this mode here.
        if on_bound(kind, &p).is_some() && res > opts.residual_tol {
            let eps = 1e-7 * (1.0 + p.norm()) / g.amax().max(1e-300);
            let mut q = p - eps * g;
            project(kind, &mut q);
            if (q - p).norm() <= 1e-3 * eps * g.norm() {
                return stop(kind, &p, &ev, iter, opts);
            }
        }
        let m = *mu.get_or_insert(1e-8 * scale);
        let mut a = jtj;
        for k in 0..3 {
            a[(k, k)] += m.max(1e-15 * scale);
        }
        let step = match a.cholesky() {
            Some(ch) => -ch.solve(&g),
            None => {
                mu = Some(m * nu.max(10.0));
                nu *= 2.0;
                continue;
            }
        };
        let mut trial = p + step;
        project(kind, &mut trial);
        let moved = (trial - p).norm();
        if moved <= 1e-15 * (1.0 + p.norm()) {
            return stop(kind, &p, &ev, iter, opts);
        }
        // Near the root the state alone, with the current Jacobian, at the verification
        // tolerance; farther out state and tangents, loosely.
        let near = res <= 1e-5;
        let (ev_new, trial_level) = if near {
            (
                evaluate_state(arm, x0, &target, mode, &trial, &ev, verify_tol)?,
                Level::Verified,
            )
        } else {
            let tol = if res > 1e-2 {
                loosest
            } else if res > 1e-3 {
                looser
            } else {
                loose
            };
            (evaluate(arm, x0, &target, mode, &trial, tol)?, Level::Loose)
        };
        let cost_new = sum_sq(&ev_new.r);
        let d = trial - p;
        let predicted = -(2.0 * g.dot(&d) + (j * d).norm_squared());
        let rho = if predicted > 0.0 {
            (cost - cost_new) / predicted
        } else {
            -1.0
        };
        if cost_new < cost && rho > 0.0 {
            p = trial;
            ev = ev_new;
            cost = cost_new;
            level = trial_level;
            mu = Some(m * (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3)));
            nu = 2.0;
        } else {
            if m > 1e10 * scale {
                return stop(kind, &p, &ev, iter, opts);
            }
            mu = Some(m * nu);
            nu *= 2.0;
        }
    }
    let res = max_abs(&ev.r);
    if res <= opts.residual_tol && level == Level::Verified {
        return Ok(converged(kind, &p, opts.max_iter, &ev, true));
    }
    Err(SolveFailure::MaxIterations {
        iterations: opts.max_iter,
        residual: res,
    })
}

fn converged(
    kind: OneSwitch,
    p: &Vector3<f64>,
    iterations: usize,
    ev: &Eval,
    verified: bool,
) -> Converged {
    let times = times_of(kind, p);
    Converged {
        times,
        iterations,
        lin: ev.linearization(times),
        verified: verified.then(|| max_abs(&ev.r)),
    }
}

/// No further progress: converged if the bound holds, else a named failure.
fn stop(
    kind: OneSwitch,
    p: &Vector3<f64>,
    ev: &Eval,
    iterations: usize,
    opts: &SolverOptions,
) -> Result<Converged, SolveFailure> {
    let res = max_abs(&ev.r);
    if res <= opts.residual_tol {
        return Ok(converged(kind, p, iterations, ev, false));
    }
    Err(match on_bound(kind, p) {
        Some(bound) => SolveFailure::ConstraintActive {
            bound,
            residual: res,
        },
        None => SolveFailure::Stalled { residual: res },
    })
}

/// A known solution of a mode at another target, to continue from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seed {
    /// The target it solves (absolute angles, same start).
    pub target: [f64; 2],
    /// Its times.
    pub times: SwitchTimes,
    /// Its linearization, when known (same arm and start).
    pub linearization: Option<Linearization>,
}

impl Seed {
    /// A seed from a solution at `target`.
    pub fn from_solution(target: [f64; 2], s: &ModeSolution) -> Self {
        Self {
            target,
            times: s.times,
            linearization: s.linearization.as_deref().copied(),
        }
    }

    /// A bare guess of times at `target`.
    pub fn guess(target: [f64; 2], times: SwitchTimes) -> Self {
        Self {
            target,
            times,
            linearization: None,
        }
    }
}

/// Solves one mode from `guess` (default: the closed form of section 2), verifies it by
/// re-simulation, and falls back to continuation in `l` and multi-start if enabled.
///
/// ```
/// use regionmap::{model::{Arm, Endpoints}, modes::{Mode, OneSwitch}, solve};
/// let e = Endpoints::from_origin([1.0, 2.0]);
/// let s = solve::solve_mode(&Arm::paper(), &e, Mode::new(OneSwitch::M1, 0, 0), None,
///                           &Default::default()).unwrap();
/// assert!((s.times.t_final - 2.146970).abs() < 1e-6); // (4.4), NOTES
/// assert!(s.residual <= 1e-10);
/// ```
pub fn solve_mode(
    arm: &Arm,
    e: &Endpoints,
    mode: Mode,
    guess: Option<SwitchTimes>,
    opts: &SolverOptions,
) -> Result<ModeSolution, SolveFailure> {
    let times = guess.unwrap_or_else(|| linear::frozen_guess(arm, e, mode));
    solve_mode_seeded(arm, e, mode, &[Seed::guess(e.target, times)], opts)
}

/// Solves one mode from each seed in turn (continuing along the straight path from the
/// seed's target to this one when they differ), then the fallbacks of `opts`:
/// continuation in `l` from the closed form, multi-start. The first verified solution
/// is returned; otherwise the failure of the first seed.
pub fn solve_mode_seeded(
    arm: &Arm,
    e: &Endpoints,
    mode: Mode,
    seeds: &[Seed],
    opts: &SolverOptions,
) -> Result<ModeSolution, SolveFailure> {
    let linear_seed = Seed::guess(e.target, linear::frozen_guess(arm, e, mode));
    let extra = (!seeds.contains(&linear_seed)).then_some(linear_seed);
    let all: Vec<Seed> = seeds.iter().copied().chain(extra).collect();
    let err = match solve_from_seeds(arm, e, mode, &all, opts) {
        Ok(s) => return Ok(s),
        Err(err) => err,
    };
    if let Ok(s) = continuation_in_l(arm, e, mode, opts) {
        return Ok(s);
    }
    if opts.multistart {
        if let Some(s) = multistart(arm, e, mode, opts) {
            return Ok(s);
        }
    }
    Err(err)
}

/// Tries the seeds in turn (see [`solve_mode_seeded`]) and nothing else.
pub fn solve_from_seeds(
    arm: &Arm,
    e: &Endpoints,
    mode: Mode,
    seeds: &[Seed],
    opts: &SolverOptions,
) -> Result<ModeSolution, SolveFailure> {
    let mut first_err = None;
    for seed in seeds {
        match along(arm, e, mode, seed, opts).and_then(|c| verify(arm, e, mode, c, opts)) {
            Ok(s) => return Ok(s),
            Err(err) => {
                first_err.get_or_insert(err);
            }
        }
    }
    Err(first_err.unwrap_or(SolveFailure::Stalled {
        residual: f64::INFINITY,
    }))
}

/// Continuation in `l` from 0, where the closed form is exact, if `opts.continuation`
/// and the mode solves the linear problem at this target.
pub fn continuation_in_l(
    arm: &Arm,
    e: &Endpoints,
    mode: Mode,
    opts: &SolverOptions,
) -> Result<ModeSolution, SolveFailure> {
    if !(opts.continuation && arm.l() > 0.0 && linear::exact(arm, e.displacement(), mode)) {
        return Err(SolveFailure::Stalled {
            residual: f64::INFINITY,
        });
    }
    continuation(arm, e, mode, opts).and_then(|c| verify(arm, e, mode, c, opts))
}

/// Levenberg–Marquardt from a seed: directly if the seed solves this target's problem
/// or the full step works, else along the straight path from the seed's target in
/// halving steps (down to `2^-path_halvings` of the way).
fn along(
    arm: &Arm,
    e: &Endpoints,
    mode: Mode,
    seed: &Seed,
    opts: &SolverOptions,
) -> Result<Converged, SolveFailure> {
    let direct = levenberg_marquardt(arm, e, mode, seed.times, seed.linearization.as_ref(), opts);
    if direct.is_ok() || seed.target == e.target || opts.path_halvings == 0 {
        return direct;
    }
    let min_step = 0.5f64.powi(opts.path_halvings as i32);
    let (a, b) = (seed.target, e.target);
    let mut s: f64 = 0.0;
    let mut times = seed.times;
    let mut lin = seed.linearization;
    let mut verified = None;
    let mut step = 0.5;
    let mut iterations = 0;
    while s < 1.0 {
        let s_next = (s + step).min(1.0);
        let mid = Endpoints {
            start: e.start,
            target: [a[0] + s_next * (b[0] - a[0]), a[1] + s_next * (b[1] - a[1])],
        };
        match levenberg_marquardt(arm, &mid, mode, times, lin.as_ref(), opts) {
            Ok(c) => {
                times = c.times;
                lin = Some(c.lin);
                verified = c.verified;
                iterations += c.iterations;
                s = s_next;
                step *= 2.0;
            }
            Err(err @ SolveFailure::ConstraintActive { .. }) if s_next >= 1.0 => return Err(err),
            Err(err) => {
                step *= 0.5;
                if step < min_step {
                    return Err(err);
                }
            }
        }
    }
    Ok(Converged {
        times,
        iterations,
        lin: lin.expect("at least one step converged"),
        verified,
    })
}

/// The fixed starting guesses of the multi-start fallback: `T` at 1, 0.8, 1.25 and 1.6
/// times the closed-form `T*` (in this order), the switching times spread over `[0, T]`.
pub fn multistart_guesses(arm: &Arm, e: &Endpoints, mode: Mode) -> Vec<SwitchTimes> {
    let lin = linear::frozen_guess(arm, e, mode);
    let base = if lin.t_final > 0.0 { lin.t_final } else { 1.0 };
    let mut out = Vec::with_capacity(60);
    for ft in [1.0, 0.8, 1.25, 1.6] {
        let t = base * ft;
        for fa in [0.1, 0.3, 0.5, 0.7, 0.9] {
            for fb in [0.1, 0.5, 0.9] {
                out.push(match mode.kind {
                    OneSwitch::M1 => {
                        let t2 = fa * t;
                        SwitchTimes {
                            t1: 0.5 * t,
                            t2,
                            t3: t2 + fb * (t - t2),
                            t_final: t,
                        }
                    }
                    OneSwitch::M2 => SwitchTimes {
                        t1: fa * t,
                        t2: 0.5 * fb * t,
                        t3: 0.5 * fb * t + 0.5 * t,
                        t_final: t,
                    },
                });
            }
        }
    }
    out
}

/// The multi-start fallback alone for one mode: the first guess of
/// [`multistart_guesses`] that converges, if any.
pub fn multistart(
    arm: &Arm,
    e: &Endpoints,
    mode: Mode,
    opts: &SolverOptions,
) -> Option<ModeSolution> {
    multistart_any(arm, e, &[mode], opts).map(|(_, s)| s)
}

/// Multi-start over several modes at once: guess by guess (nearest the closed form
/// first), every mode in turn; the first converged solution ends the search.
fn multistart_any(
    arm: &Arm,
    e: &Endpoints,
    modes: &[Mode],
    opts: &SolverOptions,
) -> Option<(usize, ModeSolution)> {
    let short = SolverOptions {
        max_iter: opts.max_iter.min(20),
        ..*opts
    };
    let guesses: Vec<Vec<SwitchTimes>> = modes
        .iter()
        .map(|&m| multistart_guesses(arm, e, m))
        .collect();
    #[allow(clippy::needless_range_loop)] // k walks all modes' guess lists in step
    for k in 0..guesses.first().map_or(0, Vec::len) {
        for (i, &mode) in modes.iter().enumerate() {
            let found = levenberg_marquardt(arm, e, mode, guesses[i][k], None, &short)
                .and_then(|c| verify(arm, e, mode, c, opts));
            if let Ok(s) = found {
                return Some((i, s));
            }
        }
    }
    None
}

fn verify(
    arm: &Arm,
    e: &Endpoints,
    mode: Mode,
    c: Converged,
    opts: &SolverOptions,
) -> Result<ModeSolution, SolveFailure> {
    let residual = match c.verified {
        Some(r) => r,
        None => residual(arm, e, mode, c.times, verification_tol(opts.tol))?,
    };
    if residual <= opts.residual_tol {
        Ok(ModeSolution {
            mode,
            times: c.times,
            residual,
            iterations: c.iterations,
            linearization: Some(Box::new(c.lin)),
        })
    } else {
        Err(SolveFailure::Verification { residual })
    }
}

/// Continuation in `l` from 0 (exact closed form) to the arm's `l`, with step halving.
fn continuation(
    arm: &Arm,
    e: &Endpoints,
    mode: Mode,
    opts: &SolverOptions,
) -> Result<Converged, SolveFailure> {
    let d = e.displacement();
    let l_end = arm.l();
    let mut l = 0.0;
    let mut times = linear::mode_times(arm, d, mode);
    let mut last = None;
    let mut verified = None;
    let mut step = 0.25 * l_end;
    let mut iterations = 0;
    let inner = SolverOptions {
        continuation: false,
        multistart: false,
        ..*opts
    };
    while l < l_end {
        let l_next = (l + step).min(l_end);
        let a = arm.with_l(l_next).expect("smaller l keeps the arm valid");
        match levenberg_marquardt(&a, e, mode, times, None, &inner) {
            Ok(c) => {
                times = c.times;
                iterations += c.iterations;
                last = Some(c.lin);
                verified = c.verified;
                l = l_next;
                step *= 1.5;
            }
            // The mode's region has left the target behind: no use in smaller steps.
            Err(err @ SolveFailure::ConstraintActive { .. }) => return Err(err),
            Err(err) => {
                step *= 0.5;
                if step < l_end / 64.0 {
                    return Err(err);
                }
            }
        }
    }
    Ok(Converged {
        times,
        iterations,
        lin: last.expect("l > 0 takes at least one step"),
        verified,
    })
}

/// The outcome of one mode tried for a target.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// The mode.
    pub mode: Mode,
    /// Its solution, or why there is none.
    pub outcome: Result<ModeSolution, SolveFailure>,
}

/// The answer for one target: the region, every mode tried, and the fastest solution.
#[derive(Debug, Clone, PartialEq)]
pub struct Answer {
    /// The region the target was classified into.
    pub region: Region,
    /// Every mode tried, in order.
    pub candidates: Vec<Candidate>,
    /// Index into `candidates` of the fastest converged solution.
    pub best: Option<usize>,
    /// True when the region's kind had no solution and the other kind was used.
    pub fell_back: bool,
}

impl Answer {
    /// Drops the warm-start linearizations (they are only needed while solving).
    pub fn forget_linearizations(&mut self) {
        for c in &mut self.candidates {
            if let Ok(s) = &mut c.outcome {
                s.linearization = None;
            }
        }
    }

    /// Points `best` at the fastest converged candidate again (after candidates changed).
    pub fn recompute_best(&mut self) {
        self.best = fastest(&self.candidates);
    }

    /// The fastest converged solution.
    pub fn best(&self) -> Option<&ModeSolution> {
        self.best
            .and_then(|i| self.candidates[i].outcome.as_ref().ok())
    }

    /// The fastest converged solution of the other β of the same kind and α (the
    /// alternative).
    pub fn alternative(&self) -> Option<&ModeSolution> {
        let best = self.best()?;
        self.candidates
            .iter()
            .filter_map(|c| c.outcome.as_ref().ok())
            .find(|s| {
                s.mode.kind == best.mode.kind
                    && s.mode.alpha == best.mode.alpha
                    && s.mode.beta != best.mode.beta
            })
    }
}

impl fmt::Display for Candidate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.outcome {
            Ok(s) => write!(
                f,
                "{}: t1 = {:.9}, t2 = {:.9}, t3 = {:.9}, T = {:.9}, residual {:.1e}",
                self.mode, s.times.t1, s.times.t2, s.times.t3, s.times.t_final, s.residual
            ),
            Err(err) => write!(f, "{}: {} ({})", self.mode, err.status(), err),
        }
    }
}

/// Solves a target in the region `region`: both β of the region's kind, the faster
/// kept; if neither converges, all four modes of the other kind.
pub fn solve_in_region(
    arm: &Arm,
    e: &Endpoints,
    region: Region,
    opts: &SolverOptions,
    seeds: impl Fn(Mode) -> Vec<Seed>,
) -> Answer {
    let mut candidates: Vec<Candidate> = Vec::new();
    if region == Region::Start {
        let mode = Mode::new(OneSwitch::M1, 0, 0);
        candidates.push(Candidate {
            mode,
            outcome: Ok(ModeSolution {
                mode,
                times: SwitchTimes::default(),
                residual: 0.0,
                iterations: 0,
                linearization: None,
            }),
        });
        return Answer {
            region,
            candidates,
            best: Some(0),
            fell_back: false,
        };
    }
    // Cheapest first: seeds and the closed-form guess; continuation in l only for a kind
    // none of whose modes converged so; multi-start only when nothing converged at all.
    let direct = SolverOptions {
        continuation: false,
        multistart: false,
        ..*opts
    };
    let run = |modes: &[Mode], out: &mut Vec<Candidate>| {
        let start = out.len();
        for &mode in modes {
            out.push(Candidate {
                mode,
                outcome: solve_mode_seeded(arm, e, mode, &seeds(mode), &direct),
            });
        }
        if out[start..].iter().all(|c| c.outcome.is_err()) {
            for c in &mut out[start..] {
                if let Ok(s) = continuation_in_l(arm, e, c.mode, opts) {
                    c.outcome = Ok(s);
                }
            }
        }
    };
    let first = region.modes();
    run(&first, &mut candidates);
    // Both β matter (the faster is kept): a β that failed while the other converged gets
    // the multi-start too.
    if opts.multistart && candidates.iter().any(|c| c.outcome.is_ok()) {
        for c in candidates.iter_mut().filter(|c| c.outcome.is_err()) {
            if let Some(s) = multistart(arm, e, c.mode, opts) {
                c.outcome = Ok(s);
            }
        }
    }
    let mut fell_back = false;
    if candidates.iter().all(|c| c.outcome.is_err()) {
        let kind = region.kind().expect("not the start").other();
        let others: Vec<Mode> = Mode::all().into_iter().filter(|m| m.kind == kind).collect();
        run(&others, &mut candidates);
        fell_back = true;
    }
    if opts.multistart && candidates.iter().all(|c| c.outcome.is_err()) {
        let modes: Vec<Mode> = candidates.iter().map(|c| c.mode).collect();
        if let Some((i, s)) = multistart_any(arm, e, &modes, opts) {
            candidates[i].outcome = Ok(s);
            fell_back = i >= first.len();
        }
    }
    let best = fastest(&candidates);
    candidates.shrink_to_fit();
    Answer {
        region,
        candidates,
        best,
        fell_back: fell_back && best.is_some(),
    }
}

fn fastest(candidates: &[Candidate]) -> Option<usize> {
    candidates
        .iter()
        .enumerate()
        .filter_map(|(i, c)| c.outcome.as_ref().ok().map(|s| (i, s.times.t_final)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

/// Solves a target, classified by the closed-form region of section 2 (erratum 2).
///
/// ```
/// use regionmap::{model::{Arm, Endpoints}, solve};
/// let a = solve::solve(&Arm::paper(), &Endpoints::from_origin([1.0, 2.0]), &Default::default());
/// let best = a.best().unwrap();
/// assert_eq!(a.region.to_string(), "Phi1^(0)");
/// assert!((best.times.t1 - 1.073485).abs() < 1e-6);
/// ```
pub fn solve(arm: &Arm, e: &Endpoints, opts: &SolverOptions) -> Answer {
    let region = linear::region(arm, e.displacement());
    solve_in_region(arm, e, region, opts, |_| Vec::new())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobian_of_reduced_unknowns_matches_finite_differences() {
        let arm = Arm::new(0.3, 0.6, 0.5, 1.4).unwrap();
        let e = Endpoints {
            start: [0.2, -0.3],
            target: [1.1, 0.9],
        };
        for mode in Mode::all() {
            let p = Vector3::new(0.4, 0.7, 1.9);
            let ev = evaluate(
                &arm,
                e.x0(),
                &e.x_target(),
                mode,
                &p,
                Tolerance::uniform(1e-13),
            )
            .unwrap();
            for k in 0..3 {
                let h = 1e-6;
                let (mut pp, mut pm) = (p, p);
                pp[k] += h;
                pm[k] -= h;
                let rp = evaluate(
                    &arm,
                    e.x0(),
                    &e.x_target(),
                    mode,
                    &pp,
                    Tolerance::uniform(1e-13),
                )
                .unwrap()
                .r;
                let rm = evaluate(
                    &arm,
                    e.x0(),
                    &e.x_target(),
                    mode,
                    &pm,
                    Tolerance::uniform(1e-13),
                )
                .unwrap()
                .r;
                for i in 0..4 {
                    let fd = (rp[i] - rm[i]) / (2.0 * h);
                    assert!(
                        (fd - ev.jac[i][k]).abs() < 1e-6,
                        "{mode} k{k} i{i}: {fd} vs {}",
                        ev.jac[i][k]
                    );
                }
            }
        }
    }
}
