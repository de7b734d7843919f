//! The pipeline: one validated [`Problem`] (arm, start, options) and every question asked
//! of it, answered the same way whichever entry point asks.
//!
//! - [`Problem::solve`]: one target, the three-switch answer (optionally certified and
//!   optimised, [`Problem::solve_optimal`]);
//! - [`Problem::boundary`], [`Problem::region_map`]: Φ0(l) and the regions over the box;
//! - [`Problem::sweep`], [`Problem::sweep_optimal`]: the classified and solved grid;
//! - [`Problem::trajectory`]: the time histories of an answer.
//!
//! One answer: a grid node's answer depends only on the chain of its parents in the
//! continuation tree of the problem's lattice ([`crate::sweep::lattice`]), so
//! [`Problem::solve`] walks that chain and returns, for a grid point, exactly what the
//! sweep computes there. The region of a target comes from Φ0(l) traced over the box
//! around the start that holds the chain, which is a prefix of the map's own trace (grown
//! until no branch re-enters it, [`boundary::close`]).

use std::collections::HashMap;

use rayon::prelude::*;
use thiserror::Error;

use crate::boundary::{self, Boundary, TraceOptions};
use crate::control::{Control, Relay};
use crate::error::{OptionError, count_in_range, in_range};
use crate::integrate::{self, IntegrationError, Sample, Tolerance};
use crate::model::{Arm, Endpoints, ModelError, Scale, SiArm};
use crate::optimal::{Analysis, OptimumOptions, Starts};
pub use crate::progress::{Phase, Progress, Silent};
use crate::region::{MapError, RegionMap};
use crate::sweep::{self, Lattice, Node, Replay, Sweep, SweepOptions};
use crate::three_switch::strategy::Context;
use crate::three_switch::{Answer, SolverOptions};

/// Options of a problem, validated when the problem is built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Integration tolerance, relative and absolute (1e-14 to 1e-9: a solution must
    /// re-simulate to 1e-10 at a 100× tighter tolerance, which a looser one cannot confirm).
    pub tol: f64,
    /// Iteration limit of one Levenberg–Marquardt run (0 to 1000; 0 disables solving).
    pub max_iter: usize,
    /// Points per axis of the grid (2 to 2001): the map's grid, and the lattice along
    /// which one target is continued from the start.
    pub grid: usize,
    /// Half-width E of the box `start + [−E, E]²` (positive, at most [`EXTENT_MAX`] = 4π;
    /// default 2π).
    pub extent: f64,
    /// Which three-switch solutions the optimum search starts from (`--starts`).
    pub starts: Starts,
    /// Switchings the optimum search may go on to on an order-2 arc
    /// ([`OptimumOptions::chatter_switches`], `--chatter-switchings`; default 80, 0: off).
    pub chatter_switches: usize,
    /// Passes of the optimal sweep's lateral repair, 1 or 2
    /// ([`OptimumOptions::repair_passes`], `--repair-passes`; default 1).
    pub repair_passes: usize,
    /// Whether a map from the start (0, 0) solves half its grid and mirrors the other
    /// half ([`SweepOptions::mirror`]; default true): the same answers bit for bit, in
    /// about half the time. False solves every node (the tests of the symmetry do).
    pub mirror: bool,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            tol: 1e-12,
            max_iter: 60,
            grid: 101,
            extent: 2.0 * std::f64::consts::PI,
            starts: Starts::Faster,
            chatter_switches: crate::optimal::CHATTER_SWITCHES,
            repair_passes: 1,
            mirror: true,
        }
    }
}

impl Options {
    /// Checks every field against the rules in its documentation.
    pub fn validate(&self) -> Result<(), OptionError> {
        in_range(
            "tol",
            self.tol,
            1e-14,
            1e-9,
            "must be between 1e-14 and 1e-9 (a solution must re-simulate to 1e-10 at a 100× tighter tolerance)",
        )?;
        count_in_range(
            "max_iter",
            self.max_iter,
            0,
            1000,
            "must be between 0 and 1000",
        )?;
        count_in_range("grid", self.grid, 2, 2001, "must be between 2 and 2001")?;
        crate::optimal::chatter_switches_in_range(self.chatter_switches)?;
        crate::optimal::repair_passes_in_range(self.repair_passes)?;
        in_range(
            "extent",
            self.extent,
            f64::MIN_POSITIVE,
            EXTENT_MAX,
            "must be positive and at most 4π = 12.566370614359172 (two turns of each joint)",
        )
    }
}

/// The largest half-width of the box of target angles: two turns of each joint.
pub const EXTENT_MAX: f64 = 4.0 * std::f64::consts::PI;

/// The largest |angle| of a start, rad (absolute angles keep 1e-12 rad of precision).
pub const START_MAX: f64 = 1e4;

/// Why a problem cannot be built or a question not answered.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ProblemError {
    /// An arm parameter breaks a rule.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// An option is out of its range.
    #[error(transparent)]
    Option(#[from] OptionError),
    /// A configuration is not a pair of finite angles.
    #[error("`{what}` = ({}, {}): both angles must be finite numbers", value[0], value[1])]
    NonFinite {
        /// `start` or `target`.
        what: &'static str,
        /// The angles given.
        value: [f64; 2],
    },
    /// The region map cannot be built.
    #[error("region map: {0}")]
    Map(#[from] MapError),
    /// The target lies outside the traced box (cannot happen for finite targets).
    #[error("target ({}, {}) is outside the traced box", target[0], target[1])]
    Unclassified {
        /// The target.
        target: [f64; 2],
    },
    /// No three-switch mode converged for the target.
    #[error("no three-switch mode converged for target ({}, {})", target[0], target[1])]
    NoSolution {
        /// The target.
        target: [f64; 2],
    },
    /// Simulating an answer failed.
    #[error("simulation failed: {0}")]
    Integration(#[from] IntegrationError),
    /// The answer has no time-optimal control to show (not analysed, or the search
    /// failed).
    #[error("no time-optimal control for target ({}, {}): {reason}", target[0], target[1])]
    NoOptimum {
        /// The target.
        target: [f64; 2],
        /// Why.
        reason: String,
    },
}

/// Builds a [`Problem`]: the arm (dimensionless or SI), the start and the options.
#[derive(Debug, Clone, Default)]
pub struct ProblemBuilder {
    arm: Option<Arm>,
    si: Option<SiArm>,
    start: [f64; 2],
    options: Options,
}

impl ProblemBuilder {
    /// A dimensionless arm (default: the paper's (4.2)).
    pub fn arm(mut self, arm: Arm) -> Self {
        self.arm = Some(arm);
        self.si = None;
        self
    }
    /// An arm in SI units (validated and made dimensionless by [`Self::build`]).
    pub fn si(mut self, si: SiArm) -> Self {
        self.si = Some(si);
        self.arm = None;
        self
    }
    /// The start `(φ1⁰, φ2⁰)`, radians (default `(0, 0)`).
    pub fn start(mut self, start: [f64; 2]) -> Self {
        self.start = start;
        self
    }
    /// All options at once.
    pub fn options(mut self, options: Options) -> Self {
        self.options = options;
        self
    }
    /// The integration tolerance.
    pub fn tol(mut self, tol: f64) -> Self {
        self.options.tol = tol;
        self
    }
    /// The grid (points per axis).
    pub fn grid(mut self, grid: usize) -> Self {
        self.options.grid = grid;
        self
    }
    /// The box half-width.
    pub fn extent(mut self, extent: f64) -> Self {
        self.options.extent = extent;
        self
    }
    /// The iteration limit of one Levenberg–Marquardt run.
    pub fn max_iter(mut self, max_iter: usize) -> Self {
        self.options.max_iter = max_iter;
        self
    }

    /// Sets which three-switch solutions the optimum search starts from.
    pub fn starts(mut self, starts: Starts) -> Self {
        self.options.starts = starts;
        self
    }

    /// Sets how many switchings the optimum search may go on to on an order-2 arc
    /// (default [`crate::optimal::CHATTER_SWITCHES`]; 0: off, else 14 to 120).
    ///
    /// ```
    /// use regionmap::pipeline::Problem;
    /// assert!(Problem::builder().chatter_switches(40).build().is_ok());
    /// let err = Problem::builder().chatter_switches(12).build().unwrap_err();
    /// assert!(err.to_string().contains("chatter_switches"));
    /// ```
    pub fn chatter_switches(mut self, n: usize) -> Self {
        self.options.chatter_switches = n;
        self
    }

    /// Sets the passes of the optimal sweep's lateral repair, 1 (default) or 2
    /// ([`OptimumOptions::repair_passes`]); `solve --optimal` makes the same.
    ///
    /// ```
    /// use regionmap::pipeline::Problem;
    /// assert!(Problem::builder().repair_passes(2).build().is_ok());
    /// let err = Problem::builder().repair_passes(3).build().unwrap_err();
    /// assert!(err.to_string().contains("repair_passes"));
    /// ```
    pub fn repair_passes(mut self, n: usize) -> Self {
        self.options.repair_passes = n;
        self
    }

    /// Sets whether a map from the start (0, 0) mirrors half its grid ([`Options::mirror`];
    /// default true).
    ///
    /// ```
    /// use regionmap::pipeline::{Problem, Silent};
    /// let b = Problem::builder().grid(9).extent(2.0);
    /// let (half, all) = (b.clone().build().unwrap(), b.mirror(false).build().unwrap());
    /// let (h, a) = (half.sweep(&Silent).unwrap(), all.sweep(&Silent).unwrap());
    /// assert_eq!(format!("{:?}", h.sweep.points), format!("{:?}", a.sweep.points));
    /// ```
    pub fn mirror(mut self, mirror: bool) -> Self {
        self.options.mirror = mirror;
        self
    }

    /// Validates everything and builds the problem.
    pub fn build(self) -> Result<Problem, ProblemError> {
        let (arm, scale) = match (self.si, self.arm) {
            (Some(si), _) => {
                let (arm, scale) = si.to_dimensionless()?;
                (arm, Some(scale))
            }
            (None, Some(arm)) => (arm, None),
            (None, None) => (Arm::paper(), None),
        };
        start_in_range(self.start)?;
        self.options.validate()?;
        Ok(Problem {
            arm,
            si: self.si,
            scale,
            start: self.start,
            options: self.options,
        })
    }
}

fn finite(what: &'static str, value: [f64; 2]) -> Result<(), ProblemError> {
    if value.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(ProblemError::NonFinite { what, value })
    }
}

/// A start within ±[`START_MAX`] rad.
fn start_in_range(start: [f64; 2]) -> Result<(), ProblemError> {
    finite("start", start)?;
    for v in start {
        in_range(
            "start",
            v,
            -START_MAX,
            START_MAX,
            "each angle must be within ±1e4 rad",
        )?;
    }
    Ok(())
}

/// A target within [`EXTENT_MAX`] of the start in each angle.
fn target_in_range(start: [f64; 2], target: [f64; 2]) -> Result<(), ProblemError> {
    finite("target", target)?;
    for (s, t) in start.iter().zip(target) {
        in_range(
            "target",
            t,
            s - EXTENT_MAX,
            s + EXTENT_MAX,
            "each angle must be within 4π = 12.566370614359172 rad of the start",
        )?;
    }
    Ok(())
}

/// A validated problem: the arm, the start and the options.
///
/// ```
/// use regionmap::pipeline::Problem;
/// // The paper's example (4.2)–(4.4); NOTES: T = 2.146970.
/// let problem = Problem::builder().build().unwrap();
/// let a = problem.solve([1.0, 2.0]).unwrap();
/// assert!((a.answer.best().unwrap().times.t_final - 2.146970).abs() < 1e-6);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    arm: Arm,
    si: Option<SiArm>,
    scale: Option<Scale>,
    start: [f64; 2],
    options: Options,
}

/// The answer for one target.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetAnswer {
    /// Start and target.
    pub endpoints: Endpoints,
    /// The three-switch answer (region, every mode tried, the fastest).
    pub answer: Answer,
    /// With [`Problem::solve_optimal`]: the certificate and the optimum (`None` at the
    /// start, or when there is no three-switch answer to start from).
    pub analysis: Option<Analysis>,
    /// Nodes of the lattice walked from the root to the target (the target included).
    pub chain: usize,
}

/// A region map and its solved grid.
#[derive(Debug, Clone, PartialEq)]
pub struct MapSweep {
    /// Φ0(l) and the regions.
    pub map: RegionMap,
    /// The grid.
    pub sweep: Sweep,
}

/// The time histories of the time-optimal control of an answer.
#[derive(Debug, Clone, PartialEq)]
pub struct OptimalTrajectory {
    /// The control as data (bang arcs, singular arcs with their tabulated torque).
    pub control: Control,
    /// Samples in absolute angles (see [`Problem::optimal_trajectory`]).
    pub samples: Vec<Sample>,
}

/// The time histories of an answer.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// The control.
    pub control: Relay,
    /// Samples in absolute angles.
    pub samples: Vec<Sample>,
}

/// The optimum of an analysed answer, or why there is none.
fn optimum_of(t: &TargetAnswer) -> Result<&crate::optimal::Optimum, ProblemError> {
    let target = t.endpoints.target;
    match t.analysis.as_ref().map(|a| &a.optimum) {
        Some(Ok(o)) => Ok(o),
        Some(Err(e)) => Err(ProblemError::NoOptimum {
            target,
            reason: e.to_string(),
        }),
        None => Err(ProblemError::NoOptimum {
            target,
            reason: "the answer was not analysed (use solve_optimal)".into(),
        }),
    }
}

/// The sample step of a trajectory: finite and positive.
fn check_dt(dt: f64) -> Result<(), OptionError> {
    in_range(
        "dt",
        dt,
        f64::MIN_POSITIVE,
        f64::MAX,
        "must be finite and positive",
    )
}

/// Samples of the rotated frame (1.6) in absolute angles.
fn absolute(samples: &mut [Sample], start: [f64; 2]) {
    for p in samples {
        p.x[0] += start[0];
        p.x[2] += start[0];
    }
}

impl Problem {
    /// A builder with the defaults: the paper's arm (4.2), start `(0, 0)`, [`Options`].
    pub fn builder() -> ProblemBuilder {
        ProblemBuilder::default()
    }

    /// The arm (dimensionless).
    pub fn arm(&self) -> &Arm {
        &self.arm
    }
    /// The arm in SI units, when it was given so.
    pub fn si(&self) -> Option<&SiArm> {
        self.si.as_ref()
    }
    /// Seconds and N·m per dimensionless unit, when the arm was given in SI units.
    pub fn scale(&self) -> Option<Scale> {
        self.scale
    }
    /// The start.
    pub fn start(&self) -> [f64; 2] {
        self.start
    }
    /// The options.
    pub fn options(&self) -> &Options {
        &self.options
    }

    /// The lattice of the grid (and of the continuation of one target).
    pub fn lattice(&self) -> Lattice {
        Lattice {
            n: self.options.grid,
            extent: self.options.extent,
            start: self.start,
        }
    }

    fn tolerance(&self) -> Tolerance {
        Tolerance::uniform(self.options.tol)
    }

    /// Options of the switching-time solvers.
    pub fn solver_options(&self) -> SolverOptions {
        SolverOptions {
            tol: self.tolerance(),
            max_iter: self.options.max_iter,
            ..SolverOptions::default()
        }
    }

    /// Options of the certificate and the optimum search.
    pub fn optimum_options(&self) -> OptimumOptions {
        OptimumOptions {
            starts: self.options.starts,
            chatter_switches: self.options.chatter_switches,
            repair_passes: self.options.repair_passes,
            ..OptimumOptions::at_tol(self.tolerance())
        }
    }

    fn trace_options(&self, extent: f64) -> TraceOptions {
        TraceOptions {
            extent,
            tol: self.tolerance(),
            ..TraceOptions::default()
        }
    }

    /// Φ0(l) over the box, by the semi-inverse method (section 3.1).
    pub fn boundary(&self) -> Boundary {
        boundary::trace(
            &self.arm,
            self.start,
            &self.trace_options(self.options.extent),
        )
    }

    /// Φ0(l) and the four regions over the box.
    pub fn region_map(&self) -> Result<RegionMap, ProblemError> {
        Ok(RegionMap::new(self.boundary())?)
    }

    /// The region map of the same arm with `l = 0` (section 2), drawn dashed in Fig. 2;
    /// `None` when the arm already has `l = 0`.
    pub fn linear_map(&self) -> Result<Option<RegionMap>, ProblemError> {
        if self.arm.l() == 0.0 {
            return Ok(None);
        }
        let arm = self.arm.with_l(0.0)?;
        let b = boundary::trace(&arm, self.start, &self.trace_options(self.options.extent));
        Ok(Some(RegionMap::new(b)?))
    }

    /// The region map and its linear counterpart, traced in parallel.
    pub fn region_maps(&self) -> Result<(RegionMap, Option<RegionMap>), ProblemError> {
        let (map, linear) = rayon::join(|| self.region_map(), || self.linear_map());
        Ok((map?, linear?))
    }

    fn sweep_options(&self) -> SweepOptions {
        SweepOptions {
            grid: self.options.grid,
            solver: self.solver_options(),
            mirror: self.options.mirror,
            ..SweepOptions::default()
        }
    }

    /// Solves the grid over `map` (the problem's region map).
    pub fn sweep_map(&self, map: RegionMap, progress: &dyn Progress) -> MapSweep {
        let sweep = sweep::sweep(&map, &self.sweep_options(), progress);
        MapSweep { map, sweep }
    }

    /// The region map and the solved grid.
    ///
    /// ```
    /// use regionmap::pipeline::{Problem, Silent};
    /// let problem = Problem::builder().grid(5).extent(1.0).build().unwrap();
    /// let ms = problem.sweep(&Silent).unwrap();
    /// assert_eq!(ms.sweep.points.len(), 25);
    /// // The answer at a grid point is the one `solve` gives.
    /// let p = &ms.sweep.points[7];
    /// assert_eq!(problem.solve(p.phi).unwrap().answer, *p.answer.as_ref().unwrap());
    /// ```
    pub fn sweep(&self, progress: &dyn Progress) -> Result<MapSweep, ProblemError> {
        progress.phase(Phase::Boundary, None);
        let map = self.region_map()?;
        progress.done();
        Ok(self.sweep_map(map, progress))
    }

    /// Adds the certificate and the optimum to every solved point of `ms`.
    pub fn analyse(&self, ms: &mut MapSweep, progress: &dyn Progress) {
        let n = self.options.grid as u64;
        progress.phase(Phase::Optimum, Some(n * n));
        sweep::analyse_sweep(&ms.map, &mut ms.sweep, &self.optimum_options(), &|| {
            progress.tick()
        });
        progress.done();
    }

    /// [`Self::sweep`] with the certificate and the optimum at every solved point.
    pub fn sweep_optimal(&self, progress: &dyn Progress) -> Result<MapSweep, ProblemError> {
        let mut ms = self.sweep(progress)?;
        self.analyse(&mut ms, progress);
        Ok(ms)
    }

    /// Half-width of the smallest box around the start that holds every node the replay
    /// of `target` looks at ([`Lattice::local_reach`]): within `REPAIR_PASSES + 1` grid
    /// steps of the target (its anchor and the window of the repair passes), no farther
    /// from the start, each with its boundary seeds within
    /// [`crate::three_switch::strategy::seed_box`] of the start (its sheet chain stays
    /// inside, see [`crate::sweep::sheet`]). `None` where that box is not smaller than
    /// the problem's: `solve` then uses the problem's map.
    ///
    /// ```
    /// use regionmap::pipeline::Problem;
    /// let p = Problem::builder().build().unwrap();
    /// let r = p.local_extent([1.0, 2.0]).unwrap();
    /// assert!(r > 2.0 && r < p.options().extent);
    /// assert_eq!(p.local_extent([6.0, -6.0]), None);
    /// ```
    pub fn local_extent(&self, target: [f64; 2]) -> Option<f64> {
        let r = self.lattice().local_reach(target);
        (!self.in_box(target) || r < self.options.extent).then_some(r)
    }

    /// Φ0(l) over the box of half-width `r` around the start, for `target`'s replay:
    /// grown where a branch of it may come back into its box (at 31 of the 100 random
    /// comparison targets at `l = 0.5`) until none does, if `target` is in the problem's
    /// box (else the lattice is unbounded and nothing needs it).
    fn local_map(&self, r: f64, target: [f64; 2]) -> Result<RegionMap, ProblemError> {
        let b = boundary::trace(&self.arm, self.start, &self.trace_options(r));
        if self.in_box(target) {
            let outer = self.options.extent;
            // The detector before the replay: where a branch comes back, the local
            // branches go on to a box that holds the loop (not traced twice).
            let closed = boundary::close(&self.arm, b, outer, &self.trace_options(outer));
            Ok(RegionMap::new(closed)?)
        } else {
            Ok(RegionMap::new(b)?)
        }
    }

    fn in_box(&self, target: [f64; 2]) -> bool {
        let (s, e) = (self.start, self.options.extent);
        (target[0] - s[0]).abs() <= e && (target[1] - s[1]).abs() <= e
    }

    /// The answer for `target` by replaying the sweep, and (with `optimal`) the analysis
    /// along its chain of parents: on a local map ([`Problem::local_extent`], which also
    /// holds the target's sheet chain, see [`crate::sweep::sheet::candidates`]), or on
    /// the problem's map where the box would not be smaller.
    fn replayed(&self, target: [f64; 2], optimal: bool) -> Result<TargetAnswer, ProblemError> {
        target_in_range(self.start, target)?;
        match self.local_extent(target) {
            Some(r) => self.replay_on(&self.local_map(r, target)?, target, optimal, Some(r)),
            None => self.replay_on(&self.region_map()?, target, optimal, None),
        }
    }

    /// The replay on `map` (traced over the box of half-width `limit`, where it is a
    /// local map).
    fn replay_on(
        &self,
        map: &RegionMap,
        target: [f64; 2],
        optimal: bool,
        limit: Option<f64>,
    ) -> Result<TargetAnswer, ProblemError> {
        let lattice = self.lattice();
        let opts = self.solver_options();
        let ctx = Context {
            arm: &self.arm,
            start: self.start,
            map,
            opts: &opts,
        };
        let mut replay = Replay::new(lattice, map, ctx, sweep::ON_TOL, self.in_box(target));
        if let Some(lim) = limit {
            replay = replay.with_limit(lim);
        }
        let region = map
            .classify(target, sweep::ON_TOL)
            .ok_or(ProblemError::Unclassified { target })?;
        let node = lattice.node_at(target);
        // The first of the chain of parents (the target's anchor for a target between
        // nodes), and the nodes whose tree analyses repair the target's optimum (a grid
        // target's eight neighbours, the corners of the cell around any other target).
        let parent = match node {
            Some(n) => replay.parent(n),
            None => replay.anchor(target, region),
        };
        let neighbours: Vec<Node> = match node {
            Some(n) => lattice.neighbours(n).collect(),
            None => lattice.cell(target),
        };
        // The chain's analyses only hand their optima on: no second order (the target's
        // own analysis, `analysis_of`, has it).
        let oopts = OptimumOptions {
            second_order: false,
            ..self.optimum_options()
        };
        let two = self.options.repair_passes >= 2;
        let mut wanted: Vec<Node> = neighbours.iter().copied().chain(parent).collect();
        if optimal {
            if two {
                // What the neighbours hand on is repaired from their neighbours' tree
                // analyses.
                for &n in &neighbours {
                    wanted.extend(lattice.neighbours(n));
                }
            }
            // The answer's window and the tree analyses it needs, in one pass.
            let base = Vec::from_iter(node.or(parent));
            replay.prepare_with(&base, Some((&wanted, &oopts)));
        }
        let answer = match node {
            Some(n) => replay
                .answer(n)
                .ok_or(ProblemError::Unclassified { target })?,
            None => replay.leaf(target, region),
        };
        let mut chain = Vec::from_iter(parent);
        while let Some(c) = chain.last().and_then(|&c| replay.parent(c)) {
            chain.push(c);
        }
        let analysis = if optimal {
            let tree = replay.tree_analyses(&wanted, &oopts);
            let firsts = if two {
                self.first_repairs(&tree, &neighbours, &oopts)
            } else {
                Vec::new()
            };
            self.analysis_of(&tree, &firsts, target, &answer, &neighbours, parent)
        } else {
            None
        };
        let mut answer = answer;
        answer.forget_linearizations();
        Ok(TargetAnswer {
            endpoints: Endpoints {
                start: self.start,
                target,
            },
            answer,
            analysis,
            chain: chain.len() + 1,
        })
    }

    /// The analysis of `target` as the optimal sweep makes it: of its answer, from its
    /// parent's (or anchor's) tree analysis, repaired from its neighbours' (`tree`: the
    /// tree analyses of both), then with two repair passes from what those neighbours hand
    /// on (`firsts`, see [`sweep::final_analysis`]).
    fn analysis_of(
        &self,
        tree: &HashMap<Node, Option<sweep::Search>>,
        firsts: &[Option<Analysis>],
        target: [f64; 2],
        answer: &Answer,
        neighbours: &[Node],
        parent: Option<Node>,
    ) -> Option<Analysis> {
        let oopts = self.optimum_options();
        let get = |c: &Node| tree.get(c).and_then(Option::as_ref);
        let e = Endpoints {
            start: self.start,
            target,
        };
        let pa = parent.as_ref().and_then(get).map(sweep::Search::link);
        let answer = Some(answer).filter(|a| sweep::searchable(a, pa))?;
        let own = sweep::analyse_node(&self.arm, &e, answer, pa, &oopts).ok()?;
        let nbs: Vec<sweep::Link> = neighbours
            .iter()
            .filter_map(get)
            .map(sweep::Search::link)
            .collect();
        let first = sweep::repair_optimum(&self.arm, &e, &own, &nbs, &oopts).unwrap_or(own);
        let changed: Vec<sweep::Link> = firsts.iter().flatten().map(sweep::link).collect();
        Some(sweep::final_analysis(
            &self.arm, &e, first, &changed, &oopts,
        ))
    }

    /// What each of `neighbours` (grid nodes) hands on to the second lateral repair: its
    /// tree analysis repaired from its neighbours' (`tree`), `Some` where that found a
    /// faster optimum (see [`sweep::final_analysis`]), in parallel.
    fn first_repairs(
        &self,
        tree: &HashMap<Node, Option<sweep::Search>>,
        neighbours: &[Node],
        oopts: &OptimumOptions,
    ) -> Vec<Option<Analysis>> {
        let lattice = self.lattice();
        let get = |c: &Node| tree.get(c).and_then(Option::as_ref);
        neighbours
            .par_iter()
            .map(|&n| {
                let own = get(&n)?.clone().into_analysis();
                let e = Endpoints {
                    start: self.start,
                    target: lattice.target(n),
                };
                let nbs: Vec<sweep::Link> = lattice
                    .neighbours(n)
                    .filter_map(|c| get(&c))
                    .map(sweep::Search::link)
                    .collect();
                sweep::repair_optimum(&self.arm, &e, &own, &nbs, oopts)
            })
            .collect()
    }

    /// The three-switch answer for `target` (absolute angles), exactly as the sweep
    /// computes it where `target` is a grid point.
    pub fn solve(&self, target: [f64; 2]) -> Result<TargetAnswer, ProblemError> {
        self.replayed(target, false)
    }

    /// [`Self::solve`] with the maximum-principle certificate of the answer and the true
    /// optimum, searched along the chain of parents as the optimal sweep does.
    pub fn solve_optimal(&self, target: [f64; 2]) -> Result<TargetAnswer, ProblemError> {
        self.replayed(target, true)
    }

    /// The time histories of the best three-switch control of `t`: samples every `dt`
    /// (dimensionless), at every switching instant and at T, in absolute angles.
    pub fn trajectory(&self, t: &TargetAnswer, dt: f64) -> Result<Trajectory, ProblemError> {
        check_dt(dt)?;
        let best = t.answer.best().ok_or(ProblemError::NoSolution {
            target: t.endpoints.target,
        })?;
        let control = best
            .mode
            .relay(&self.arm, best.times)
            .expect("a solution's times are feasible");
        let mut samples =
            integrate::samples(&self.arm, t.endpoints.x0(), &control, dt, self.tolerance())?;
        absolute(&mut samples, t.endpoints.start);
        Ok(Trajectory { control, samples })
    }

    /// The time histories of the time-optimal control of `t` (an answer of
    /// [`Self::solve_optimal`]): samples every `dt` (dimensionless), at every switching
    /// instant, at each singular arc's entry and exit and at the optimum's T, in absolute
    /// angles; torques right-continuous (on a singular arc the singular torque at that
    /// instant; at T those of the last arcs).
    ///
    /// ```
    /// use regionmap::{model::Arm, pipeline::Problem};
    /// let arm = Arm::paper().with_l(0.5).unwrap();
    /// let problem = Problem::builder().arm(arm).build().unwrap();
    /// let t = problem.solve_optimal([1.0, 2.0]).unwrap();
    /// let traj = problem.optimal_trajectory(&t, 0.01).unwrap();
    /// let last = traj.samples.last().unwrap();
    /// assert!((last.t - 2.053524).abs() < 1e-6); // below the three-switch 2.131657
    /// assert!((last.x[0] - 1.0).abs() < 1e-9 && (last.x[2] - 2.0).abs() < 1e-9);
    /// assert_eq!(traj.control.structure().to_string(), "M1 −+−, M2 +−+");
    /// ```
    pub fn optimal_trajectory(
        &self,
        t: &TargetAnswer,
        dt: f64,
    ) -> Result<OptimalTrajectory, ProblemError> {
        check_dt(dt)?;
        let o = optimum_of(t)?;
        let control = self.optimal_control(t)?;
        let mut samples = o.samples(&self.arm, &t.endpoints, dt, self.tolerance())?;
        absolute(&mut samples, t.endpoints.start);
        Ok(OptimalTrajectory { control, samples })
    }

    /// The time-optimal control of `t` (an answer of [`Self::solve_optimal`]) as data: its
    /// bang arcs, and a singular arc's torque tabulated so that integrating the state under
    /// its linear interpolant meets the target within [`crate::optimal::TABLE_AIM`].
    pub fn optimal_control(&self, t: &TargetAnswer) -> Result<Control, ProblemError> {
        let o = optimum_of(t)?;
        Ok(o.control_data(&self.arm, &t.endpoints, self.tolerance())?)
    }
}
