//! Levenberg–Marquardt on the four residuals of (3.2) for one mode, with the exact
//! Jacobian from the variational equations, steps projected onto `0 ≤ t1 ≤ T`,
//! `0 ≤ t2 ≤ t3 ≤ T`; continuation along a path of targets and in `l` from `l = 0`, where
//! the closed form of section 2 is exact; and a fixed multi-start grid.
//!
//! Three unknowns remain after the momentum law for the four equations (3.2), of which one
//! velocity condition is then implied.

use std::convert::Infallible;

use nalgebra::{Matrix3, Vector3};

use super::{Linearization, ModeSolution, Seed, SolveFailure, SolverOptions};
use crate::integrate::{self, IntegrationError, Tolerance, verification_tol};
use crate::linear;
use crate::model::{Arm, Endpoints, State};
use crate::modes::{Mode, OneSwitch, SwitchTimes};
use crate::numerics::max_abs;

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

/// An iteration that converged.
struct Converged {
    times: SwitchTimes,
    iterations: usize,
    lin: Linearization,
    /// `max |(3.2)|` when the last evaluation ran at the verification tolerance.
    verified: Option<f64>,
}

fn sum_sq(r: &[f64; 4]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

fn residual_vec(x: &State, target: &State) -> [f64; 4] {
    std::array::from_fn(|i| x[i] - target[i])
}

/// Switching times that are no relay (non-finite, e.g. on an extreme arm): an
/// integration failure of that mode, not a panic.
fn invalid_control(e: crate::control::ControlError) -> IntegrationError {
    IntegrationError::InvalidControl {
        reason: e.to_string(),
    }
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
    let u = mode.relay(arm, t).map_err(invalid_control)?;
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
        .map_err(invalid_control)?;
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
    integrate::end_residual(arm, e, &u, tol)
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
    let Ok(c) = lm_run(arm, e, mode, guess, known, opts, |_| None::<Infallible>)?;
    Ok(c)
}

/// Relative distance (max norm, over `1 + |p|`) from a known root within which an
/// iterate is taken to converge to it ([`solve_unless_near`]).
pub const NEAR_KNOWN_ROOT: f64 = 1e-4;

/// How an iterate's residual was evaluated: loosely, at the solve tolerance, or at the
/// verification tolerance (the re-simulation that certifies a solution).
#[derive(Clone, Copy, PartialEq)]
enum Level {
    Loose,
    Solve,
    Verified,
}

/// The integration tolerances of [`lm_run`]. Far from the root the integration runs
/// looser (1e-6 above a residual of 1e-2, 1e-7 above 1e-3, 1e-9 above 1e-5, never looser
/// than asked). Near the root a point is evaluated (state only, the Jacobian kept) at the
/// solve tolerance and the next one at the verification tolerance: that last evaluation
/// is the re-simulation that certifies the solution, and convergence is judged on it
/// alone.
struct Ladder {
    loosest: Tolerance,
    looser: Tolerance,
    loose: Tolerance,
    solve: Tolerance,
    verify: Tolerance,
}

impl Ladder {
    fn new(tol: Tolerance) -> Self {
        Self {
            loosest: tol.at_least(1e-6),
            looser: tol.at_least(1e-7),
            loose: tol.at_least(1e-9),
            solve: tol,
            verify: verification_tol(tol),
        }
    }

    /// The tolerance of a full evaluation (state and tangents) of a step from a point
    /// with residual `res` (above 1e-5).
    fn far(&self, res: f64) -> Tolerance {
        if res > 1e-2 {
            self.loosest
        } else if res > 1e-3 {
            self.looser
        } else {
            self.loose
        }
    }
}

/// The first evaluation of [`lm_run`] at `p` (from `x0`, for the end state `target`): a
/// seed's own linearization gives it without an integration (its end state was verified).
fn first_eval(
    arm: &Arm,
    (x0, target): (State, &State),
    mode: Mode,
    p: &Vector3<f64>,
    known: Option<&Linearization>,
    ladder: &Ladder,
) -> Result<(Eval, Level), IntegrationError> {
    Ok(match known {
        Some(lin) if unknowns_of(mode.kind, &lin.times) == *p => (
            Eval {
                r: residual_vec(&lin.x_final, target),
                jac: lin.jac,
                x_final: lin.x_final,
            },
            Level::Verified,
        ),
        _ => (
            evaluate(arm, x0, target, mode, p, ladder.loosest)?,
            Level::Loose,
        ),
    })
}

/// Whether `p`, on an active bound, is stationary there (projected gradient `g` ≈ 0): no
/// root of this mode nearby.
fn stationary_on_bound(kind: OneSwitch, p: &Vector3<f64>, g: &Vector3<f64>) -> bool {
    if on_bound(kind, p).is_none() {
        return false;
    }
    let eps = 1e-7 * (1.0 + p.norm()) / g.amax().max(1e-300);
    let mut q = p - eps * g;
    project(kind, &mut q);
    (q - p).norm() <= 1e-3 * eps * g.norm()
}

/// The Levenberg–Marquardt step `−(JᵀJ + μ I)⁻¹ Jᵀr` with `μ = max(m, 1e-15·scale)`;
/// `None` where the damped matrix is not positive definite.
fn damped_step(jtj: &Matrix3<f64>, g: &Vector3<f64>, m: f64, scale: f64) -> Option<Vector3<f64>> {
    let mut a = *jtj;
    for k in 0..3 {
        a[(k, k)] += m.max(1e-15 * scale);
    }
    a.cholesky().map(|ch| -ch.solve(g))
}

/// The evaluation of a trial point (from `x0`, for `target`) from an iterate with residual
/// `res` and evaluation `ev`: near the root the state alone, with the current Jacobian, at the verification
/// tolerance; farther out state and tangents, loosely.
fn evaluate_trial(
    arm: &Arm,
    (x0, target): (State, &State),
    mode: Mode,
    trial: &Vector3<f64>,
    ev: &Eval,
    res: f64,
    ladder: &Ladder,
) -> Result<(Eval, Level), IntegrationError> {
    Ok(if res <= 1e-5 {
        (
            evaluate_state(arm, x0, target, mode, trial, ev, ladder.verify)?,
            Level::Verified,
        )
    } else {
        (
            evaluate(arm, x0, target, mode, trial, ladder.far(res))?,
            Level::Loose,
        )
    })
}

/// [`levenberg_marquardt`], left with `Ok(Err(a))` at the first accepted iterate `p`
/// (the unknowns of (3.2)) for which `abandon(p)` is `Some(a)`.
fn lm_run<A>(
    arm: &Arm,
    e: &Endpoints,
    mode: Mode,
    guess: SwitchTimes,
    known: Option<&Linearization>,
    opts: &SolverOptions,
    abandon: impl Fn(&Vector3<f64>) -> Option<A>,
) -> Result<Result<Converged, A>, SolveFailure> {
    let kind = mode.kind;
    let mut p = unknowns_of(kind, &guess);
    project(kind, &mut p);
    let ladder = Ladder::new(opts.tol);
    let (x0, target) = (e.x0(), e.x_target());
    let (mut ev, mut level) = first_eval(arm, (x0, &target), mode, &p, known, &ladder)?;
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
            return Ok(Ok(converged(kind, &p, iter, &ev, true)));
        }
        // Sharpen the current point before the final steps.
        let sharpen = if res <= aim {
            Some(ladder.verify)
        } else if res <= 1e-5 && level == Level::Loose {
            Some(ladder.solve)
        } else {
            None
        };
        if let Some(tol) = sharpen {
            ev = evaluate_state(arm, x0, &target, mode, &p, &ev, tol)?;
            cost = sum_sq(&ev.r);
            level = if tol == ladder.verify {
                Level::Verified
            } else {
                Level::Solve
            };
            continue;
        }
        if iter % 8 == 7 {
            if cost > 0.5 * cost_mark && res > 1e3 * opts.residual_tol {
                return stop(kind, &p, &ev, iter, opts).map(Ok);
            }
            cost_mark = cost;
        }
        let j = nalgebra::Matrix4x3::from_fn(|r, c| ev.jac[r][c]);
        let rv = nalgebra::Vector4::from_column_slice(&ev.r);
        let jtj: Matrix3<f64> = j.transpose() * j;
        let g: Vector3<f64> = j.transpose() * rv;
        let scale = jtj.diagonal().max().max(1e-300);
        if res > opts.residual_tol && stationary_on_bound(kind, &p, &g) {
            return stop(kind, &p, &ev, iter, opts).map(Ok);
        }
        let m = *mu.get_or_insert(1e-8 * scale);
        let Some(step) = damped_step(&jtj, &g, m, scale) else {
            mu = Some(m * nu.max(10.0));
            nu *= 2.0;
            continue;
        };
        let mut trial = p + step;
        project(kind, &mut trial);
        let moved = (trial - p).norm();
        if moved <= 1e-15 * (1.0 + p.norm()) {
            return stop(kind, &p, &ev, iter, opts).map(Ok);
        }
        let (ev_new, trial_level) =
            evaluate_trial(arm, (x0, &target), mode, &trial, &ev, res, &ladder)?;
        let cost_new = sum_sq(&ev_new.r);
        let d = trial - p;
        let predicted = -(2.0 * g.dot(&d) + (j * d).norm_squared());
        let rho = if predicted > 0.0 {
            (cost - cost_new) / predicted
        } else {
            -1.0
        };
        if cost_new < cost && rho > 0.0 {
            if let Some(a) = abandon(&trial) {
                return Ok(Err(a));
            }
            p = trial;
            ev = ev_new;
            cost = cost_new;
            level = trial_level;
            mu = Some(m * (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3)));
            nu = 2.0;
        } else {
            if m > 1e10 * scale {
                return stop(kind, &p, &ev, iter, opts).map(Ok);
            }
            mu = Some(m * nu);
            nu *= 2.0;
        }
    }
    let res = max_abs(&ev.r);
    if res <= opts.residual_tol && level == Level::Verified {
        return Ok(Ok(converged(kind, &p, opts.max_iter, &ev, true)));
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
            times: times_of(kind, p),
        },
        None => SolveFailure::Stalled { residual: res },
    })
}

/// Solves one mode from `guess` (default: the closed form of section 2), verifies it by
/// re-simulation, and falls back to continuation in `l` and multi-start if enabled.
///
/// ```
/// use regionmap::{model::{Arm, Endpoints}, modes::{Mode, OneSwitch}, three_switch as solve};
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
    if opts.multistart
        && let Some(s) = multistart(arm, e, mode, opts)
    {
        return Ok(s);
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

/// One seed, directly (no path, no fallbacks): [`solve_from_seeds`] from that seed
/// alone with `path_halvings = 0`, unless the iteration heads for `root`, a solution of
/// this mode at this target known already: `Ok(None)` once an accepted iterate lies
/// within [`NEAR_KNOWN_ROOT`] of it (Levenberg–Marquardt would converge to it). A
/// lateral repair re-solves from a neighbour's solution that mostly lies on the own
/// solution's sheet: this skips only the re-solves that would find the own root again,
/// at a fraction of their work. Without `root`, never `Ok(None)`.
///
/// ```
/// use regionmap::{model::{Arm, Endpoints}, modes::{Mode, OneSwitch}, three_switch::{self, Seed}};
/// let (arm, mode) = (Arm::paper(), Mode::new(OneSwitch::M1, 0, 0));
/// let opts = Default::default();
/// let (a, b) = ([1.0, 2.0], [1.1, 2.1]);
/// let own = three_switch::solve_mode(&arm, &Endpoints::from_origin(a), mode, None, &opts).unwrap();
/// let nb = three_switch::solve_mode(&arm, &Endpoints::from_origin(b), mode, None, &opts).unwrap();
/// let seed = Seed::from_solution(b, &nb);
/// let e = Endpoints::from_origin(a);
/// // From the neighbour's solution of the same sheet the iteration finds the own root again.
/// let again = three_switch::solve_unless_near(&arm, &e, mode, &seed, Some(&own.times), &opts);
/// assert!(again.unwrap().is_none());
/// // Without a known root it converges to it.
/// let s = three_switch::solve_unless_near(&arm, &e, mode, &seed, None, &opts).unwrap().unwrap();
/// assert!((s.times.t_final - own.times.t_final).abs() <= 1e-9);
/// ```
pub fn solve_unless_near(
    arm: &Arm,
    e: &Endpoints,
    mode: Mode,
    seed: &Seed,
    root: Option<&SwitchTimes>,
    opts: &SolverOptions,
) -> Result<Option<ModeSolution>, SolveFailure> {
    let r = root.map(|t| unknowns_of(mode.kind, t));
    let near = |p: &Vector3<f64>| {
        r.filter(|r| (p - r).amax() <= NEAR_KNOWN_ROOT * (1.0 + r.amax()))
            .map(|_| ())
    };
    let lin = seed.linearization.as_ref();
    match lm_run(arm, e, mode, seed.times, lin, opts, near)? {
        Ok(c) => verify(arm, e, mode, c, opts).map(Some),
        Err(()) => Ok(None),
    }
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
pub(crate) fn multistart_any(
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
