//! The boundary Φ0(l) by the semi-inverse method of section 3.1.
//!
//! For each one-switch mode (3.3) the elbow's switching time `t2` is swept; for each `t2`
//! the shoulder's `t1` and `T` are solved from the two velocity conditions of (3.4), and
//! the end point `(φ1ᵀ, φ2ᵀ)` is recorded. The momentum law of NOTES gives `T = 2 t1`
//! exactly, and with `K(T) = 0` the two velocity conditions reduce to one equation in
//! `t1`:
//!
//! ```text
//! g(t1) = [(I2 + l c) φ1'(T) − (J1 + l c) φ2'(T)] / |(J1 + l c, I2 + l c)| = 0,   T = 2 t1,
//! ```
//!
//! which together with `K = (J1 + l c) φ1' + (I2 + l c) φ2' = 0` forces both velocities to
//! zero (the two rows are orthogonal). It is solved by safeguarded Newton with the exact
//! derivative from the variational equations.

use rayon::prelude::*;
use thiserror::Error;

use crate::integrate::{self, IntegrationError, RESIDUAL_TOL, Tolerance, verification_tol};
use crate::model::{Arm, State};
use crate::modes::OneSwitchMode;
use crate::numerics::{distance, illinois};

/// Options of the boundary tracing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceOptions {
    /// Half-width E of the box Φ = start + [−E, E]² of target angles (the paper: 2π, from
    /// the start (0, 0)).
    pub extent: f64,
    /// Largest distance between neighbouring points of a branch, rad.
    pub max_spacing: f64,
    /// Integration tolerance.
    pub tol: Tolerance,
    /// Largest `max(|φ1'(T)|, |φ2'(T)|)` of a reported point, by re-simulation.
    pub residual_tol: f64,
}

impl Default for TraceOptions {
    fn default() -> Self {
        Self {
            extent: 2.0 * std::f64::consts::PI,
            max_spacing: 0.02,
            tol: integrate::DEFAULT_TOL,
            residual_tol: RESIDUAL_TOL,
        }
    }
}

/// Why a boundary point could not be found.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BoundaryFailure {
    /// The integrator failed.
    #[error("integration failed: {0}")]
    Integration(#[from] IntegrationError),
    /// Newton's iteration did not reach a root of g(t1).
    #[error(
        "no root of the velocity condition for t2 = {t2}: |g| = {g:.3e} after {iterations} iterations"
    )]
    NoRoot {
        /// The fixed switching time.
        t2: f64,
        /// The last |g|.
        g: f64,
        /// Iterations done.
        iterations: usize,
    },
    /// The branch needs more points than [`MAX_BRANCH_POINTS`].
    #[error("the branch needs more than {points} points")]
    TooLong {
        /// The limit.
        points: usize,
    },
    /// Re-simulation does not confirm the rest at T.
    #[error("re-simulation gives max |φ'(T)| = {residual:.3e}")]
    Verification {
        /// The re-simulated residual.
        residual: f64,
    },
}

/// One point of a branch Φ0^(α,β)(l).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryPoint {
    /// The swept switching time, `t2` (elbow).
    pub t_fixed: f64,
    /// The solved switching time, `t1` (shoulder).
    pub t_solved: f64,
    /// Final time, `T = 2 t1`.
    pub t_final: f64,
    /// End point `(φ1ᵀ, φ2ᵀ)`, absolute angles.
    pub phi: [f64; 2],
    /// `max(|φ1'(T)|, |φ2'(T)|)` by re-simulation.
    pub residual: f64,
}

/// How a branch ends.
#[derive(Debug, Clone, PartialEq)]
pub enum BranchEnd {
    /// On the edge of the box Φ (the last point lies on it).
    Edge,
    /// A boundary point could not be solved; the branch stops before it.
    Failed {
        /// The swept time that failed.
        t_fixed: f64,
        /// Why.
        reason: String,
    },
}

/// A traced branch Φ0^(α,β)(l): an ordered polyline from the start to the box edge.
#[derive(Debug, Clone, PartialEq)]
pub struct Branch {
    /// The one-switch mode (3.3).
    pub mode: OneSwitchMode,
    /// Points in order along the branch, the start first.
    pub points: Vec<BoundaryPoint>,
    /// How it ends.
    pub end: BranchEnd,
    /// Where the continuation stood when it left the box, for [`extend`].
    pub resume: Option<Resume>,
}

/// The state of a branch's continuation when it left its box: enough to go on to a larger
/// box exactly as a trace over that box would.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Resume {
    /// Points of the branch before the edge point (the start and the interior ones).
    pub interior: usize,
    /// The first point found outside the box (not part of the branch).
    pub beyond: BoundaryPoint,
    /// The continuation's step length in the `(t1, t2)` plane when it found `beyond`.
    pub h: f64,
}

/// The four branches of Φ0(l) from one start, in the order of [`OneSwitchMode::all`].
#[derive(Debug, Clone, PartialEq)]
pub struct Boundary {
    /// The arm.
    pub arm: Arm,
    /// Start `(φ1⁰, φ2⁰)`.
    pub start: [f64; 2],
    /// Half-width of the box `start + [−E, E]²`.
    pub extent: f64,
    /// The branches.
    pub branches: Vec<Branch>,
}

struct Eval {
    g: f64,
    /// `∂g/∂t1` (with `T = 2 t1`) and `∂g/∂t2`.
    dg: [f64; 2],
    x: State,
}

/// The one-switch relay of `mode` with switchings `t1`, `t2` and `T = 2 t1` (momentum law).
fn relay_at(arm: &Arm, mode: OneSwitchMode, t1: f64, t2: f64) -> crate::control::Relay {
    mode.relay(arm, t1, t2, 2.0 * t1)
        .expect("0 ≤ t2 ≤ 2 t1 by construction")
}

fn eval_g(
    arm: &Arm,
    x0: State,
    mode: OneSwitchMode,
    t1: f64,
    t2: f64,
    tol: Tolerance,
) -> Result<Eval, IntegrationError> {
    let u = relay_at(arm, mode, t1, t2);
    let s = integrate::sensitivity(arm, x0, &u, tol)?;
    let x = s.x_final;
    let (g, grad) = g_at(arm, &x);
    let dot = |v: &State| (0..4).map(|i| grad[i] * v[i]).sum::<f64>();
    let dx1: State = std::array::from_fn(|i| s.d_switch[0][0][i] + 2.0 * s.d_final_time[i]);
    Ok(Eval {
        g,
        dg: [dot(&dx1), dot(&s.d_switch[1][0])],
        x,
    })
}

/// `g` at the end state `x`, and `∂g/∂x` (up to the derivative of the normalisation,
/// which multiplies `g`).
fn g_at(arm: &Arm, x: &State) -> (f64, State) {
    let (sn, c) = (x[0] - x[2]).sin_cos();
    let l = arm.l();
    let a = arm.j1() + l * c;
    let b = arm.i2() + l * c;
    let norm = a.hypot(b);
    let g = (b * x[1] - a * x[3]) / norm;
    let dd = -l * sn * (x[1] - x[3]) / norm;
    (g, [dd, b / norm, -dd, -a / norm])
}

/// The rest condition's residual at the end state `x`: the larger end speed.
fn rest_residual(x: &State) -> f64 {
    x[1].abs().max(x[3].abs())
}

/// `g` and the end state alone (no derivatives): the same states as [`eval_g`], whose
/// steps the state alone controls.
fn eval_g_state(
    arm: &Arm,
    x0: State,
    mode: OneSwitchMode,
    t1: f64,
    t2: f64,
    tol: Tolerance,
) -> Result<(f64, State), IntegrationError> {
    let u = relay_at(arm, mode, t1, t2);
    let x = integrate::final_state(arm, x0, &u, tol)?;
    Ok((g_at(arm, &x).0, x))
}

/// The feasible σ on the line `(t1, t2) = q + σ n`, `t2 = q2 + σ n2 ≥ 0` and
/// `2 t1 − t2 = (2 q1 − q2) + σ (2 n1 − n2) > 0`, kept off its ends by a relative 1e-9.
fn feasible_range(q: [f64; 2], n: [f64; 2]) -> Result<(f64, f64), BoundaryFailure> {
    let (mut s_lo, mut s_hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for (c0, c1) in [(q[1], n[1]), (2.0 * q[0] - q[1], 2.0 * n[0] - n[1])] {
        if c1 > 0.0 {
            s_lo = s_lo.max(-c0 / c1);
        } else if c1 < 0.0 {
            s_hi = s_hi.min(-c0 / c1);
        } else if c0 < 0.0 {
            return Err(BoundaryFailure::NoRoot {
                t2: q[1],
                g: f64::NAN,
                iterations: 0,
            });
        }
    }
    let pad = 1e-9 * (q[0].abs() + q[1].abs()).max(1e-9);
    Ok((s_lo + pad, s_hi - pad))
}

/// `(a, g(a), b, g(b))` with `a < b` and a sign change of `g` between them.
type Bracket = (f64, f64, f64, f64);

/// The bracket after the evaluation `new` `(σ, g)` that followed `prev`: the two where
/// their signs differ, else `bracket` with its end of `new`'s sign moved to `new`.
fn narrowed(bracket: Option<Bracket>, prev: (f64, f64), new: (f64, f64)) -> Option<Bracket> {
    let ((sp, gp), (sig, g)) = (prev, new);
    if gp.signum() != g.signum() {
        return Some(if sp < sig {
            (sp, gp, sig, g)
        } else {
            (sig, g, sp, gp)
        });
    }
    bracket.map(|(a, ga, b, gb)| {
        if ga.signum() == g.signum() {
            (sig, g, b, gb)
        } else {
            (a, ga, sig, g)
        }
    })
}

/// Solves `g = 0` on the line `(t1, t2) = q + σ n` of the `(t1, t2)` plane from
/// `σ = sigma0`, keeping `0 ≤ t2 ≤ 2 t1`: safeguarded Newton in σ with a bracket once one
/// is found.
fn solve_on_line(
    arm: &Arm,
    start: [f64; 2],
    mode: OneSwitchMode,
    q: [f64; 2],
    n: [f64; 2],
    sigma0: f64,
    opts: &TraceOptions,
) -> Result<BoundaryPoint, BoundaryFailure> {
    let x0 = [0.0, 0.0, start[1] - start[0], 0.0];
    let (s_lo, s_hi) = feasible_range(q, n)?;
    let at = |s: f64| [q[0] + s * n[0], q[1] + s * n[1]];
    let mut sig = sigma0.clamp(s_lo, s_hi);
    let mut bracket: Option<Bracket> = None;
    let mut prev: Option<(f64, f64)> = None;
    let mut last = f64::INFINITY;
    let scale = q[0].abs().max(q[1].abs()).max(1e-3);
    // Far from the root the integration runs at 1e-8 (never looser than asked); near it
    // at the solve tolerance, and once a Newton step from there lands at round-off
    // (|v| ≤ 1e-6 before it) the new point goes straight to the verifying re-simulation.
    // The first evaluation at the solve tolerance after loose ones is of the state alone
    // (the same states as with derivatives: the state alone steers the steps), its
    // Newton step taken with the last loose slope.
    let loose_tol = opts.tol.at_least(1e-8);
    let mut loose = loose_tol != opts.tol;
    // The slope of the last loose evaluation, for the first one at the solve tolerance.
    let mut loose_slope: Option<f64> = None;
    // A Newton step without a bracket: at most half the scale, inside the feasible σ.
    let unbracketed = |sig: f64, newton: f64| {
        let lim = 0.5 * scale;
        newton.clamp(sig - lim, sig + lim).clamp(s_lo, s_hi)
    };
    // The point at σ, where its re-simulation verifies it.
    let verified_at = |s: f64| {
        let [n1, n2] = at(s);
        finish(arm, x0, start, mode, n1, n2, opts).ok()
    };
    for it in 0..60 {
        let [t1, t2] = at(sig);
        if let Some(slope) = loose_slope.take() {
            // That slope is off by the loose tolerance and the last loose step (|v| ≤
            // 1e-4 before it); where its step does not verify, the full evaluation below.
            let (g, x) = eval_g_state(arm, x0, mode, t1, t2, opts.tol)?;
            let vmax = rest_residual(&x);
            if vmax <= 1e-2 * opts.residual_tol {
                return finish(arm, x0, start, mode, t1, t2, opts);
            }
            let next = unbracketed(sig, sig - g / slope);
            if vmax <= 1e-6
                && next.is_finite()
                && let Some(p) = verified_at(next)
            {
                return Ok(p);
            }
        }
        let tol = if loose { loose_tol } else { opts.tol };
        let ev = eval_g(arm, x0, mode, t1, t2, tol)?;
        last = ev.g.abs();
        let vmax = rest_residual(&ev.x);
        if !loose && vmax <= 1e-2 * opts.residual_tol {
            return finish(arm, x0, start, mode, t1, t2, opts);
        }
        if let Some(p) = prev {
            bracket = narrowed(bracket, p, (sig, ev.g));
        }
        prev = Some((sig, ev.g));
        let slope = ev.dg[0] * n[0] + ev.dg[1] * n[1];
        let newton = if slope != 0.0 {
            sig - ev.g / slope
        } else {
            f64::NAN
        };
        let next = match bracket {
            Some((a, _, b, _)) if !(newton > a && newton < b) => 0.5 * (a + b),
            Some(_) => newton,
            None if newton.is_finite() => unbracketed(sig, newton),
            None => (sig + 0.5 * scale).min(s_hi),
        };
        if !loose
            && vmax <= 1e-6
            && let Some(p) = verified_at(next)
        {
            return Ok(p);
        }
        if !loose && vmax <= opts.residual_tol && (next - sig).abs() <= 1e-10 * scale {
            return finish(arm, x0, start, mode, t1, t2, opts);
        }
        let stuck = (next - sig).abs() <= 4.0 * f64::EPSILON * scale;
        if stuck && !loose {
            return Err(BoundaryFailure::NoRoot {
                t2,
                g: last,
                iterations: it,
            });
        }
        if loose && (vmax <= 1e-4 || stuck) {
            // Values of different accuracy make no bracket: start afresh.
            loose = false;
            prev = None;
            bracket = None;
            loose_slope = Some(slope).filter(|s| *s != 0.0 && s.is_finite());
        }
        sig = next;
    }
    Err(BoundaryFailure::NoRoot {
        t2: at(sig)[1],
        g: last,
        iterations: 60,
    })
}

/// Solves one boundary point: for mode `mode` and elbow switching time `t2`, the shoulder
/// time `t1` with both velocities zero at `T = 2 t1`, from the guess `guess_t1`.
/// Returns the point in absolute angles.
///
/// ```
/// use regionmap::{boundary, model::Arm, modes::OneSwitchMode};
/// // NOTES: l = 0.2, mode (0,0), t2 = 1.0 → t1 = 0.928300, end (0.482329, 2.563063).
/// let p = boundary::solve_point(&Arm::paper(), [0.0, 0.0], OneSwitchMode { alpha: 0, beta: 0 },
///                               1.0, 1.0, &Default::default()).unwrap();
/// assert!((p.t_solved - 0.928300).abs() < 1e-6);
/// assert!((p.phi[0] - 0.482329).abs() < 1e-6 && (p.phi[1] - 2.563063).abs() < 1e-6);
/// ```
pub fn solve_point(
    arm: &Arm,
    start: [f64; 2],
    mode: OneSwitchMode,
    t2: f64,
    guess_t1: f64,
    opts: &TraceOptions,
) -> Result<BoundaryPoint, BoundaryFailure> {
    solve_on_line(arm, start, mode, [guess_t1, t2], [1.0, 0.0], 0.0, opts)
}

fn finish(
    arm: &Arm,
    x0: State,
    start: [f64; 2],
    mode: OneSwitchMode,
    t1: f64,
    t2: f64,
    opts: &TraceOptions,
) -> Result<BoundaryPoint, BoundaryFailure> {
    let u = relay_at(arm, mode, t1, t2);
    let x = integrate::final_state(arm, x0, &u, verification_tol(opts.tol))?;
    let residual = rest_residual(&x);
    if residual > opts.residual_tol {
        return Err(BoundaryFailure::Verification { residual });
    }
    Ok(BoundaryPoint {
        t_fixed: t2,
        t_solved: t1,
        t_final: 2.0 * t1,
        phi: [x[0] + start[0], x[2] + start[0]],
        residual,
    })
}

/// `> 0` outside the box `start + [−E, E]²`, `≤ 0` inside.
pub fn outside(phi: [f64; 2], start: [f64; 2], e: f64) -> f64 {
    ((phi[0] - start[0]).abs() - e).max((phi[1] - start[1]).abs() - e)
}

/// Traces one branch from the start to the edge of the box: the first point with `t2`
/// fixed, then secant continuation in the `(t1, t2)` plane (predictor along the last
/// chord, corrector perpendicular to it, started where the parabola through the last
/// three points crosses it), which passes folds where `t2` turns back.
pub fn trace_branch(
    arm: &Arm,
    start: [f64; 2],
    mode: OneSwitchMode,
    opts: &TraceOptions,
) -> Branch {
    let e = opts.extent;
    let origin = BoundaryPoint {
        t_fixed: 0.0,
        t_solved: 0.0,
        t_final: 0.0,
        phi: start,
        residual: 0.0,
    };
    let mut points = vec![origin];
    let aim = 0.75 * opts.max_spacing;
    let failed = |points: Vec<BoundaryPoint>, t_fixed: f64, err: BoundaryFailure| {
        failed_branch(mode, points, t_fixed, err, None)
    };
    // First point: t2 fixed, t1 from the l = 0 value t1 = t2; shrink until close enough.
    let mut t2 = 0.05;
    let first = loop {
        match solve_point(arm, start, mode, t2, t2, opts) {
            Ok(p) if distance(p.phi, start) <= opts.max_spacing => break p,
            Ok(p) => t2 *= 0.9 * aim / distance(p.phi, start),
            Err(err) => {
                t2 *= 0.5;
                if t2 < 1e-9 {
                    return failed(points, t2, err);
                }
            }
        }
    };
    if outside(first.phi, start, e) > 0.0 {
        return failed(
            points,
            first.t_fixed,
            BoundaryFailure::NoRoot {
                t2: first.t_fixed,
                g: 0.0,
                iterations: 0,
            },
        );
    }
    points.push(first);
    // Step length in the (t1, t2) plane.
    let h = (first.t_solved.hypot(first.t_fixed)) * aim / distance(first.phi, start).max(1e-300);
    to_the_edge(arm, start, mode, points, h, opts)
}

/// The branch from `points` (the start and at least one point, all inside the box) on to
/// the box edge, by [`continue_branch`] with step `h`, and its edge point.
fn to_the_edge(
    arm: &Arm,
    start: [f64; 2],
    mode: OneSwitchMode,
    mut points: Vec<BoundaryPoint>,
    h: f64,
    opts: &TraceOptions,
) -> Branch {
    let e = opts.extent;
    let (beyond, h) = match continue_branch(
        arm,
        start,
        mode,
        &mut points,
        h,
        opts.max_spacing,
        opts,
        |p| outside(p.phi, start, e) > 0.0,
    ) {
        Ok(found) => found,
        Err((t_fixed, err)) => return failed_branch(mode, points, t_fixed, err, None),
    };
    let resume = Some(Resume {
        interior: points.len(),
        beyond,
        h,
    });
    let last = *points.last().expect("the start and the first point");
    match edge_point(arm, start, mode, last, beyond, opts) {
        Ok(q) => {
            points.push(q);
            Branch {
                mode,
                points,
                end: BranchEnd::Edge,
                resume,
            }
        }
        Err(err) => failed_branch(mode, points, beyond.t_fixed, err, resume),
    }
}

fn failed_branch(
    mode: OneSwitchMode,
    points: Vec<BoundaryPoint>,
    t_fixed: f64,
    err: BoundaryFailure,
    resume: Option<Resume>,
) -> Branch {
    Branch {
        mode,
        points,
        end: BranchEnd::Failed {
            t_fixed,
            reason: err.to_string(),
        },
        resume,
    }
}

/// `branch`, traced over a box of half-width at most `opts.extent`, continued to the edge
/// of the box of half-width `opts.extent`: the same branch as [`trace_branch`] over that
/// box (the continuation goes on from where it left the smaller box), without tracing the
/// inner part again.
pub fn extend_branch(arm: &Arm, start: [f64; 2], branch: &Branch, opts: &TraceOptions) -> Branch {
    let Some(r) = branch.resume else {
        // It failed inside the smaller box: so does a trace over the larger one.
        return branch.clone();
    };
    let mut points = branch.points[..r.interior].to_vec();
    let last = *points.last().expect("the start and the first point");
    if outside(r.beyond.phi, start, opts.extent) > 0.0 {
        // The same point leaves the larger box: only its edge point differs.
        return match edge_point(arm, start, branch.mode, last, r.beyond, opts) {
            Ok(q) => {
                points.push(q);
                Branch {
                    mode: branch.mode,
                    points,
                    end: BranchEnd::Edge,
                    resume: Some(r),
                }
            }
            Err(err) => failed_branch(branch.mode, points, r.beyond.t_fixed, err, Some(r)),
        };
    }
    // As `continue_branch` goes on after a point that does not stop it.
    let d = distance(r.beyond.phi, last.phi);
    let h = r.h * (0.75 * opts.max_spacing / d.max(1e-300)).clamp(0.5, 2.0);
    points.push(r.beyond);
    to_the_edge(arm, start, branch.mode, points, h, opts)
}

/// [`extend_branch`] for every branch of `b`, in parallel: the boundary [`trace`] gives
/// over the box of half-width `opts.extent` (at least `b.extent`).
///
/// ```
/// use regionmap::{boundary::{self, TraceOptions}, model::Arm};
/// let arm = Arm::paper().with_l(0.5).unwrap();
/// let small = TraceOptions { extent: 2.0, ..TraceOptions::default() };
/// let large = TraceOptions { extent: 3.0, ..TraceOptions::default() };
/// let b = boundary::trace(&arm, [0.0, 0.0], &small);
/// assert_eq!(boundary::extend(&arm, &b, &large), boundary::trace(&arm, [0.0, 0.0], &large));
/// ```
pub fn extend(arm: &Arm, b: &Boundary, opts: &TraceOptions) -> Boundary {
    assert!(opts.extent >= b.extent, "extend: the box must not shrink");
    let branches = four_branches(b.start, |m| extend_branch(arm, b.start, b.branch(m), opts));
    Boundary {
        arm: *arm,
        start: b.start,
        extent: opts.extent,
        branches,
    }
}

/// Secant continuation in the `(t1, t2)` plane from the last two of `points`: predictor
/// along the last chord with step `h`, corrector perpendicular to it (from the parabola
/// through the last three points, see [`curved_offset`]); end points at most
/// `spacing` apart. Points are appended until one satisfies `stop`, which is returned
/// (not appended) with the step length reached; a point that cannot be solved ends it
/// with the swept time there and the failure.
#[allow(clippy::too_many_arguments)]
fn continue_branch(
    arm: &Arm,
    start: [f64; 2],
    mode: OneSwitchMode,
    points: &mut Vec<BoundaryPoint>,
    mut h: f64,
    spacing: f64,
    opts: &TraceOptions,
    mut stop: impl FnMut(&BoundaryPoint) -> bool,
) -> Result<(BoundaryPoint, f64), (f64, BoundaryFailure)> {
    let aim = 0.75 * spacing;
    loop {
        let n = points.len();
        if n > MAX_BRANCH_POINTS {
            return Err((
                points[n - 1].t_fixed,
                BoundaryFailure::TooLong {
                    points: MAX_BRANCH_POINTS,
                },
            ));
        }
        let (p0, p1) = (points[n - 2], points[n - 1]);
        let chord = [p1.t_solved - p0.t_solved, p1.t_fixed - p0.t_fixed];
        let len = chord[0].hypot(chord[1]);
        let tau = [chord[0] / len, chord[1] / len];
        let q = [p1.t_solved + h * tau[0], p1.t_fixed + h * tau[1]];
        let nrm = [-tau[1], tau[0]];
        let sigma0 = if n >= 4 {
            curved_offset(points[n - 3], p0, p1, q, nrm, h)
        } else {
            0.0
        };
        let p = match solve_on_line(arm, start, mode, q, nrm, sigma0, opts) {
            Ok(p) => p,
            Err(err) => {
                h *= 0.5;
                if h < 1e-9 * len.max(1.0) {
                    return Err((q[1], err));
                }
                continue;
            }
        };
        let d = distance(p.phi, p1.phi);
        if d > spacing {
            h *= 0.9 * aim / d;
            continue;
        }
        if stop(&p) {
            return Ok((p, h));
        }
        points.push(p);
        h *= (aim / d.max(1e-300)).clamp(0.5, 2.0);
    }
}

/// Where the parabola through three points of a branch (in the `(t1, t2)` plane, by
/// chord length) meets the corrector line `q + σ nrm`, as `σ`: the corrector's start.
/// 0 where the three points give no sensible curve.
fn curved_offset(
    a: BoundaryPoint,
    b: BoundaryPoint,
    c: BoundaryPoint,
    q: [f64; 2],
    nrm: [f64; 2],
    h: f64,
) -> f64 {
    let pt = |p: BoundaryPoint| [p.t_solved, p.t_fixed];
    let (a, b, c) = (pt(a), pt(b), pt(c));
    let (d1, d2) = (distance(b, a), distance(c, b));
    if !(d1 > 0.0 && d2 > 0.0) {
        return 0.0;
    }
    // Lagrange weights at s = d2 + h past c, nodes s_a = −d1, s_b = 0 (b), s_c = d2, shifted.
    let (sa, sb, sc, s) = (-d1 - d2, -d2, 0.0, h);
    let wa = (s - sb) * (s - sc) / ((sa - sb) * (sa - sc));
    let wb = (s - sa) * (s - sc) / ((sb - sa) * (sb - sc));
    let wc = (s - sa) * (s - sb) / ((sc - sa) * (sc - sb));
    let p = [
        wa * a[0] + wb * b[0] + wc * c[0],
        wa * a[1] + wb * b[1] + wc * c[1],
    ];
    let sigma = (p[0] - q[0]) * nrm[0] + (p[1] - q[1]) * nrm[1];
    if sigma.is_finite() && sigma.abs() <= 0.25 * h {
        sigma
    } else {
        0.0
    }
}

/// Largest number of points of one branch (a bound on the work of one trace).
pub const MAX_BRANCH_POINTS: usize = 200_000;

/// Spacing of the coarse continuation of [`returns_into`].
const GUARD_SPACING: f64 = 0.4;

/// Whether `branch`, traced over the box of half-width `inner` (and ending on its edge),
/// may come back into that box before it leaves the box of half-width `outer`: its
/// continuation beyond `inner`, with end points at most 0.4 rad apart (at a loose
/// tolerance: it is a detector), is checked for a point back inside the inner box, or
/// within 0.4 of it after having been 0.8 away. `true` also when the continuation fails
/// (the caller should then trace the whole outer box). Callers keep what matters at least
/// 0.2 inside the inner box, so a return deep enough to matter leaves a point inside.
pub fn returns_into(
    arm: &Arm,
    start: [f64; 2],
    branch: &Branch,
    inner: f64,
    outer: f64,
    opts: &TraceOptions,
) -> bool {
    excursion(arm, start, branch, inner, outer, opts).is_some()
}

/// [`returns_into`], with how far the branch went: `None` where it does not come back,
/// else the largest distance outside the inner box (max norm) of the continuation's points
/// before it came back (infinite where the continuation failed or never left the outer
/// box). A box larger by more than that (and the guard's spacing) may hold the whole loop.
pub fn excursion(
    arm: &Arm,
    start: [f64; 2],
    branch: &Branch,
    inner: f64,
    outer: f64,
    opts: &TraceOptions,
) -> Option<f64> {
    let n = branch.points.len();
    if branch.end != BranchEnd::Edge || n < 3 {
        return None;
    }
    // From the last two interior points (the edge point is not on the continuation).
    let (p0, p1) = (branch.points[n - 3], branch.points[n - 2]);
    let mut points = vec![p0, p1];
    let chord = (p1.t_solved - p0.t_solved).hypot(p1.t_fixed - p0.t_fixed);
    let step = distance(p1.phi, p0.phi).max(1e-12);
    let h = chord * GUARD_SPACING / step * 0.75;
    let (mut back, mut left) = (false, false);
    let (mut was_out, mut gone) = (false, false);
    let mut peak = 0.0f64;
    let r = continue_branch(
        arm,
        start,
        branch.mode,
        &mut points,
        h,
        GUARD_SPACING,
        opts,
        |p| {
            if outside(p.phi, start, outer) > 0.0 {
                left = true;
                return true;
            }
            // Back inside after having left, or near the box after having been well away.
            let o = outside(p.phi, start, inner);
            peak = peak.max(o);
            was_out |= o > 0.0;
            gone |= o > 2.0 * GUARD_SPACING;
            back = (was_out && o <= 0.0) || (gone && o <= GUARD_SPACING);
            back
        },
    );
    if r.is_err() || (!left && !back) {
        Some(f64::INFINITY)
    } else {
        back.then_some(peak)
    }
}

/// How much more than a returning branch's excursion [`close`] grows the box by (rad):
/// the guard's points lie up to 0.4 apart, so the loop may reach a little beyond them.
const GROWTH_MARGIN: f64 = 0.5;

/// `b` (traced over a box inside the one of half-width `outer`), its branches continued
/// to ever larger boxes until none may come back into the box before leaving the outer
/// one ([`excursion`]; each box larger than the last by the largest excursion and
/// `GROWTH_MARGIN`), at most to the outer box (`opts` but for the extent). Over the box
/// it returns, the regions of every point inside `b`'s box (0.2 or more inside, see
/// [`returns_into`]) are those of the trace over the outer box: what lies outside never
/// comes back in.
pub fn close(arm: &Arm, b: Boundary, outer: f64, opts: &TraceOptions) -> Boundary {
    let with = |extent: f64| TraceOptions { extent, ..*opts };
    let mut b = b;
    loop {
        let guard = with(b.extent);
        let depth = b
            .branches
            .par_iter()
            .filter(|br| !is_mirror_image(&b, br))
            .filter_map(|br| excursion(arm, b.start, br, b.extent, outer, &guard))
            .reduce_with(f64::max);
        let Some(depth) = depth else {
            return b;
        };
        let next = b.extent + depth + GROWTH_MARGIN;
        if next.is_nan() || next >= outer - GROWTH_MARGIN {
            return extend(arm, &b, &with(outer));
        }
        b = extend(arm, &b, &with(next));
    }
}

/// The point of the branch on the box edge, between `a` (inside) and `b` (outside):
/// Illinois on the position along the chord, each trial corrected onto the branch.
fn edge_point(
    arm: &Arm,
    start: [f64; 2],
    mode: OneSwitchMode,
    a: BoundaryPoint,
    b: BoundaryPoint,
    opts: &TraceOptions,
) -> Result<BoundaryPoint, BoundaryFailure> {
    let e = opts.extent;
    let chord = [b.t_solved - a.t_solved, b.t_fixed - a.t_fixed];
    let len = chord[0].hypot(chord[1]);
    let n = [-chord[1] / len, chord[0] / len];
    // Illinois on the position θ along the chord; each trial is corrected onto the branch
    // and scored by how far its end point lies outside the box.
    let mut best = a;
    let mut last = a;
    illinois(
        |th| {
            let q = [a.t_solved + th * chord[0], a.t_fixed + th * chord[1]];
            let p = solve_on_line(arm, start, mode, q, n, 0.0, opts)?;
            let h = outside(p.phi, start, e);
            if h <= 0.0 {
                best = p;
            }
            last = p;
            Ok::<f64, BoundaryFailure>(h)
        },
        (0.0, outside(a.phi, start, e)),
        (1.0, outside(b.phi, start, e)),
        1e-15,
        1e-12 * e,
        100,
    )?;
    Ok(if outside(last.phi, start, e) <= 0.0 {
        last
    } else {
        best
    })
}

/// Traces the four branches of Φ0(l) in parallel (from the start (0, 0), two of them and
/// their mirror images, see [`mirror_is_exact`]).
///
/// ```
/// use regionmap::{boundary::{self, TraceOptions}, model::Arm, modes::OneSwitchMode};
/// let (arm, opts) = (Arm::paper(), TraceOptions::default());
/// let b = boundary::trace(&arm, [0.0, 0.0], &opts);
/// // (1, 0) is taken as the mirror image of (0, 1): the same as tracing it.
/// let m = OneSwitchMode { alpha: 1, beta: 0 };
/// assert_eq!(b.branch(m), &boundary::trace_branch(&arm, [0.0, 0.0], m, &opts));
/// ```
pub fn trace(arm: &Arm, start: [f64; 2], opts: &TraceOptions) -> Boundary {
    let branches = four_branches(start, |m| trace_branch(arm, start, m, opts));
    Boundary {
        arm: *arm,
        start,
        extent: opts.extent,
        branches,
    }
}

/// Whether the branch of each mode `(α, β)` is, bit for bit, the mirror image of the
/// branch of `(1 − α, 1 − β)` ([`Branch::mirrored`]): at the start (0, 0). The dynamics
/// are odd in the state and the torques (M(φ) is even, the velocity terms odd), and so,
/// in IEEE arithmetic (rounding commutes with the sign), is every operation of the
/// continuation, while the absolute angles `φ = x + start` are rounded symmetrically only
/// where the start is 0. (`tests/map.rs` traces all four and compares.)
pub fn mirror_is_exact(start: [f64; 2]) -> bool {
    start == [0.0, 0.0]
}

/// The four branches in the order of [`OneSwitchMode::all`], `branch_of(mode)` in
/// parallel; where [`mirror_is_exact`], only of (0, 0) and (0, 1) and the other two as
/// their mirror images (but for one that failed: a failure's reason is not mirrored, so
/// its mirror mode is computed too).
fn four_branches<F>(start: [f64; 2], branch_of: F) -> Vec<Branch>
where
    F: Fn(OneSwitchMode) -> Branch + Sync,
{
    let all = OneSwitchMode::all();
    if !mirror_is_exact(start) {
        return all.par_iter().map(|&m| branch_of(m)).collect();
    }
    let firsts: Vec<Branch> = all[..2].par_iter().map(|&m| branch_of(m)).collect();
    let mirror = |b: &Branch| match b.end {
        BranchEnd::Edge => b.mirrored(start),
        BranchEnd::Failed { .. } => branch_of(b.mode.mirrored()),
    };
    // (1, 0) mirrors (0, 1), (1, 1) mirrors (0, 0).
    let seconds: Vec<Branch> = [&firsts[1], &firsts[0]].map(mirror).into();
    firsts.into_iter().chain(seconds).collect()
}

/// Whether `br`, a branch of `b` with `α = 1`, is the mirror image of its mirrored mode's
/// (as [`four_branches`] makes it where it can): its continuation is then that one's
/// mirrored, and need not be followed again.
fn is_mirror_image(b: &Boundary, br: &Branch) -> bool {
    if !mirror_is_exact(b.start) || br.mode.alpha != 1 {
        return false;
    }
    let other = b.branch(br.mode.mirrored());
    other.end == BranchEnd::Edge && *br == other.mirrored(b.start)
}

impl BoundaryPoint {
    /// The point of the mirrored mode: the same times, the end point reflected through the
    /// start, `2·start − φ`.
    pub fn mirrored(&self, start: [f64; 2]) -> Self {
        Self {
            phi: [2.0 * start[0] - self.phi[0], 2.0 * start[1] - self.phi[1]],
            ..*self
        }
    }
}

impl Branch {
    /// The branch of the mirrored mode `(1 − α, 1 − β)` from the same start: each point
    /// [`BoundaryPoint::mirrored`] (the start kept as it is). Exact where
    /// [`mirror_is_exact`].
    pub fn mirrored(&self, start: [f64; 2]) -> Self {
        let points = self
            .points
            .iter()
            .enumerate()
            .map(|(i, p)| if i == 0 { *p } else { p.mirrored(start) })
            .collect();
        Self {
            mode: self.mode.mirrored(),
            points,
            end: self.end.clone(),
            resume: self.resume.map(|r| Resume {
                beyond: r.beyond.mirrored(start),
                ..r
            }),
        }
    }
}

impl Boundary {
    /// The branch of mode `(α, β)`.
    pub fn branch(&self, mode: OneSwitchMode) -> &Branch {
        self.branches
            .iter()
            .find(|b| b.mode == mode)
            .expect("all four modes traced")
    }
}
