//! The three-switch modes (3.1) for one target: system (3.2) solved for the switching
//! times ([`solver`]), and the strategy that decides which seeds and modes a target gets
//! ([`strategy`]): the same for a grid node of the sweep and for `solve`.
//!
//! The momentum law of NOTES (`K' = M1`, `K(0) = K(T) = 0`) fixes one unknown exactly:
//! `t1 = T/2` in mode (3.1)(1) and `t3 − t2 = T/2` in mode (3.1)(2).

use std::fmt;

use thiserror::Error;

use crate::error::{OptionError, count_in_range, residual_tol_in_range, tolerance_in_range};
use crate::integrate::{self, IntegrationError, Tolerance};
use crate::model::State;
use crate::modes::{Mode, Region, SwitchTimes};
use crate::status::{PointStatus, SolveStatus};

pub mod solver;
pub mod strategy;

pub use crate::integrate::RESIDUAL_TOL;
pub use solver::{
    NEAR_KNOWN_ROOT, continuation_in_l, multistart, multistart_guesses, residual, solve_from_seeds,
    solve_mode, solve_mode_seeded, solve_unless_near,
};

/// Relative difference in T below which two solutions count as equally fast.
pub const T_TIE: f64 = 1e-9;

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

impl SolverOptions {
    /// Checks every field (the rules are in the messages).
    pub fn validate(&self) -> Result<(), OptionError> {
        tolerance_in_range("tol", self.tol)?;
        residual_tol_in_range(self.residual_tol)?;
        count_in_range(
            "max_iter",
            self.max_iter,
            0,
            10_000,
            "must be between 0 and 10000",
        )?;
        count_in_range(
            "path_halvings",
            self.path_halvings as usize,
            0,
            20,
            "must be between 0 and 20",
        )
    }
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
        /// The switching times where it stopped (on the constraint).
        times: SwitchTimes,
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
    /// Not tried: a mode outside the region's kind is only continued from the parent's
    /// solution (or discovered from the closed form where there is no parent).
    #[error("not tried: the parent has no solution of this mode to continue")]
    NotPropagated,
}

impl SolveFailure {
    /// The kind of failure (the `status` field of JSON and CSV).
    pub fn status(&self) -> SolveStatus {
        match self {
            SolveFailure::ConstraintActive { .. } => SolveStatus::ConstraintActive,
            SolveFailure::Stalled { .. } => SolveStatus::Stalled,
            SolveFailure::MaxIterations { .. } => SolveStatus::MaxIterations,
            SolveFailure::Integration(IntegrationError::BudgetExhausted { .. }) => {
                SolveStatus::BudgetExhausted
            }
            SolveFailure::Integration(_) => SolveStatus::IntegrationFailed,
            SolveFailure::Verification { .. } => SolveStatus::VerificationFailed,
            SolveFailure::NotPropagated => SolveStatus::NotPropagated,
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
}

impl Linearization {
    /// The linearization at the mirrored target `(φ, M) → (−φ, −M)` (from the start
    /// (0, 0)): the same times, the end state and its derivatives negated.
    pub fn mirrored(&self) -> Self {
        Self {
            times: self.times,
            x_final: self.x_final.map(|v| -v),
            jac: self.jac.map(|row| row.map(|v| -v)),
        }
    }
}

impl ModeSolution {
    /// The solution of the mirrored mode at the mirrored target: the same times.
    pub fn mirrored(&self) -> Self {
        Self {
            mode: self.mode.mirrored(),
            linearization: self.linearization.as_ref().map(|l| Box::new(l.mirrored())),
            ..self.clone()
        }
    }
}

impl Candidate {
    /// The candidate of the mirrored mode at the mirrored target (a failure's reason is
    /// the same).
    pub fn mirrored(&self) -> Self {
        Self {
            mode: self.mode.mirrored(),
            outcome: self
                .outcome
                .as_ref()
                .map(ModeSolution::mirrored)
                .map_err(Clone::clone),
        }
    }
}

impl Answer {
    /// The answer at the mirrored target `(φ, M) → (−φ, −M)` from the start (0, 0): the
    /// mirrored region and candidates, in the same order (as the sweep computes it there,
    /// bit for bit: the mirror is exact in binary64).
    ///
    /// ```
    /// use regionmap::pipeline::Problem;
    /// let p = Problem::builder().build().unwrap();
    /// let a = p.solve([1.0, 2.0]).unwrap().answer;
    /// assert_eq!(a.mirrored(), p.solve([-1.0, -2.0]).unwrap().answer);
    /// ```
    pub fn mirrored(&self) -> Self {
        Self {
            region: self.region.mirrored(),
            candidates: self.candidates.iter().map(Candidate::mirrored).collect(),
            best: self.best,
        }
    }

    /// The answer at the start itself: nothing to do, `T = 0`.
    pub fn at_start() -> Self {
        let mode = Mode::new(crate::modes::OneSwitch::M1, 0, 0);
        Self {
            region: Region::Start,
            candidates: vec![Candidate {
                mode,
                outcome: Ok(ModeSolution {
                    mode,
                    times: SwitchTimes::default(),
                    residual: 0.0,
                    iterations: 0,
                    linearization: None,
                }),
            }],
            best: Some(0),
        }
    }

    /// No mode converged and one of them ran out of the target's work budget.
    pub fn ran_out(&self) -> bool {
        self.best.is_none()
            && self.candidates.iter().any(|c| {
                c.outcome
                    .as_ref()
                    .is_err_and(|e| e.status() == SolveStatus::BudgetExhausted)
            })
    }

    /// `ok`, or the failure of the first mode tried.
    pub fn status(&self) -> PointStatus {
        if self.best.is_some() {
            return PointStatus::Ok;
        }
        self.candidates
            .first()
            .and_then(|c| c.outcome.as_ref().err())
            .map_or(PointStatus::NoSolution, |e| e.status().into())
    }

    /// The solution of `mode`, if it converged.
    pub fn solution(&self, mode: Mode) -> Option<&ModeSolution> {
        self.candidates
            .iter()
            .find(|c| c.mode == mode)
            .and_then(|c| c.outcome.as_ref().ok())
    }

    /// Drops the warm-start linearizations (they are only needed while solving).
    pub fn forget_linearizations(&mut self) {
        for c in &mut self.candidates {
            if let Ok(s) = &mut c.outcome {
                s.linearization = None;
            }
        }
    }

    /// Points `best` at the fastest converged candidate again (after candidates changed):
    /// of the candidates whose T is within [`T_TIE`] (relative) of the smallest, the first
    /// in the order of `candidates` (where two modes reach a target in the same time, as
    /// both β do where the twice-switching drive is singular, the choice does not hang on
    /// round-off).
    pub fn recompute_best(&mut self) {
        let times: Vec<(usize, f64)> = self
            .candidates
            .iter()
            .enumerate()
            .filter_map(|(i, c)| c.outcome.as_ref().ok().map(|s| (i, s.times.t_final)))
            .collect();
        let Some(t_min) = times.iter().map(|t| t.1).min_by(f64::total_cmp) else {
            self.best = None;
            return;
        };
        self.best = times
            .iter()
            .find(|t| t.1 <= t_min + T_TIE * t_min.max(1.0))
            .map(|t| t.0);
    }

    /// The fastest converged solution.
    pub fn best(&self) -> Option<&ModeSolution> {
        self.best
            .and_then(|i| self.candidates[i].outcome.as_ref().ok())
    }

    /// True when the fastest solution is of the kind the region calls for (`None` without
    /// a solution, and at the start).
    pub fn of_region_kind(&self) -> Option<bool> {
        let kind = self.region.kind()?;
        Some(self.best()?.mode.kind == kind)
    }

    /// The fastest converged solution of the other β than the best's, of any kind and α
    /// (the alternative); the first of equal T, in the order of `candidates`.
    pub fn alternative(&self) -> Option<&ModeSolution> {
        let best = self.best()?;
        let others = self
            .candidates
            .iter()
            .filter_map(|c| c.outcome.as_ref().ok())
            .filter(|s| s.mode.beta != best.mode.beta);
        let t_min = others
            .clone()
            .map(|s| s.times.t_final)
            .min_by(f64::total_cmp)?;
        others
            .into_iter()
            .find(|s| s.times.t_final <= t_min + T_TIE * t_min.max(1.0))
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
