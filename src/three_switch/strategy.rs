//! Which seeds and modes a target gets: one rule for a node of the sweep and for
//! `solve`, so that both give the same answer.
//!
//! A target is solved in all eight modes (3.1), the region's kind (both β) first. A mode
//! of the region's kind starts from the parent's solution of that mode (continued along
//! the straight path from the parent's target); where that fails or the parent has none,
//! the target *discovers* a solution from its own seeds: the closed form of section 2
//! for the frozen mass matrix, then the nearest point of a bounding branch of Φ0 (a
//! degenerate three-switch solution), then continuation in `l` from `l = 0`. The six other
//! modes are continued from the parent's solution (from the closed form where there is
//! no parent); where no mode converged so, the other kind gets the full discovery, and
//! then the multi-start grid. The fastest solution of all modes found is reported (the
//! first of equal T): the region says which kind the paper's construction calls for, not
//! which is faster. The sweep then carries the other kind toward Φ0 as well
//! ([`crate::sweep::sheet`], with [`sheet_step`] and [`boundary_seed`]); a sheet that no
//! chain carries and no seed meets is missed (README, Limitations: two corners of the
//! `l = 0.5` map).

use super::solver::{continuation_in_l, multistart_any, solve_from_seeds, solve_unless_near};
use super::{Answer, Candidate, ModeSolution, Seed, SolveFailure, SolverOptions};
use crate::boundary::BoundaryPoint;
use crate::linear;
use crate::model::{Arm, Endpoints};
use crate::modes::{Mode, OneSwitch, OneSwitchMode, Region, SwitchTimes};
use crate::region::RegionMap;

/// What a target is solved with: the arm, the start, the region map (for the boundary
/// seeds) and the solver options.
#[derive(Debug, Clone, Copy)]
pub struct Context<'a> {
    /// The arm.
    pub arm: &'a Arm,
    /// The start `(φ1⁰, φ2⁰)`.
    pub start: [f64; 2],
    /// The region map whose branches give the boundary seeds.
    pub map: &'a RegionMap,
    /// Solver options.
    pub opts: &'a SolverOptions,
}

/// A solved neighbour to continue from.
#[derive(Debug, Clone, Copy)]
pub struct Parent<'a> {
    /// Its target.
    pub target: [f64; 2],
    /// Its answer.
    pub answer: &'a Answer,
}

/// Solves `target` (classified into `region`) from its `parent`, if any.
///
/// ```
/// use regionmap::boundary::TraceOptions;
/// use regionmap::model::Arm;
/// use regionmap::region::RegionMap;
/// use regionmap::three_switch::{SolverOptions, strategy};
/// // The paper's example (4.3)–(4.4): NOTES gives T = 2.146970.
/// let arm = Arm::paper();
/// let opts = TraceOptions { extent: 2.5, ..Default::default() };
/// let map = RegionMap::trace(&arm, [0.0, 0.0], &opts).unwrap();
/// let region = map.classify([1.0, 2.0], 1e-9).unwrap();
/// let ctx = strategy::Context { arm: &arm, start: [0.0, 0.0], map: &map, opts: &SolverOptions::default() };
/// let a = strategy::solve_target(&ctx, [1.0, 2.0], region, None);
/// assert!((a.best().unwrap().times.t_final - 2.146970).abs() < 1e-6);
/// ```
pub fn solve_target(
    ctx: &Context,
    target: [f64; 2],
    region: Region,
    parent: Option<Parent>,
) -> Answer {
    let budget = if parent.is_some_and(|p| p.answer.ran_out()) {
        HOPELESS_BUDGET
    } else {
        TARGET_BUDGET
    };
    crate::integrate::with_budget(budget, || solve_target_within(ctx, target, region, parent))
}

/// Integrator steps one target's solve may take ([`crate::integrate::with_budget`]): ends
/// a hopeless search (an extreme arm) with `budget_exhausted`. The most a target of the
/// default maps at `l = 0.2` and `0.5` takes is 421,238.
pub const TARGET_BUDGET: u64 = 1_000_000;

/// The budget of a target whose parent ran out of its own: a chain of hopeless targets
/// (e.g. at the limits of the parameter ranges) ends in seconds, in `solve` as in a sweep.
pub const HOPELESS_BUDGET: u64 = 100_000;

fn solve_target_within(
    ctx: &Context,
    target: [f64; 2],
    region: Region,
    parent: Option<Parent>,
) -> Answer {
    if region == Region::Start {
        return Answer::at_start();
    }
    let e = Endpoints {
        start: ctx.start,
        target,
    };
    let mut candidates: Vec<Candidate> = region
        .modes()
        .into_iter()
        .map(|mode| Candidate {
            mode,
            outcome: solve_mode(ctx, &e, region, mode, parent),
        })
        .collect();
    for mode in other_modes(region) {
        candidates.push(Candidate {
            mode,
            outcome: solve_other_mode(ctx, &e, mode, parent),
        });
    }
    let kind = region.kind().expect("not the start");
    if candidates.iter().all(|c| c.outcome.is_err()) {
        for c in candidates.iter_mut().filter(|c| c.mode.kind != kind) {
            c.outcome = solve_mode(ctx, &e, region, c.mode, parent);
        }
    }
    if ctx.opts.multistart && candidates.iter().all(|c| c.outcome.is_err()) {
        let modes: Vec<Mode> = candidates.iter().map(|c| c.mode).collect();
        if let Some((i, s)) = multistart_any(ctx.arm, &e, &modes, ctx.opts) {
            candidates[i].outcome = Ok(s);
        }
    }
    let mut answer = Answer {
        region,
        candidates,
        best: None,
    };
    answer.recompute_best();
    answer
}

/// The six modes other than the region's, in the order they are tried (and win ties):
/// the other kind with the region's α, then with the other α, then the region's kind with
/// the other α; β = the region's α first, as in [`Region::modes`] (the mirrored region's
/// list is the mirrored list).
pub fn other_modes(region: Region) -> Vec<Mode> {
    let Some(kind) = region.kind() else {
        return Vec::new();
    };
    let alpha = region.modes()[0].alpha;
    [
        (kind.other(), alpha),
        (kind.other(), 1 - alpha),
        (kind, 1 - alpha),
    ]
    .into_iter()
    .flat_map(|(k, a)| [Mode::new(k, a, alpha), Mode::new(k, a, 1 - alpha)])
    .collect()
}

/// The modes a sheet chain carries toward Φ0 (see [`crate::sweep::sheet`]): the other
/// kind with the region's α, β = α first.
pub fn sheet_modes(region: Region) -> Vec<Mode> {
    other_modes(region).into_iter().take(2).collect()
}

/// Path halvings of a step of a sheet chain: a step is one grid step (or from the branch
/// point within [`crate::sweep::sheet::ROOT_STEPS`] of it), a short path.
pub const SHEET_HALVINGS: u32 = 2;

/// One step of a sheet chain: `mode` at `target` from `seed` alone (no other seeds, no
/// continuation in `l`), within [`TARGET_BUDGET`].
pub fn sheet_step(ctx: &Context, target: [f64; 2], mode: Mode, seed: Seed) -> Option<ModeSolution> {
    let e = Endpoints {
        start: ctx.start,
        target,
    };
    let opts = SolverOptions {
        path_halvings: SHEET_HALVINGS,
        ..direct(ctx.opts)
    };
    crate::integrate::with_budget(TARGET_BUDGET, || {
        solve_from_seeds(ctx.arm, &e, mode, &[seed], &opts).ok()
    })
}

/// The one-switch control of boundary point `p` of branch `bm` as a degenerate
/// three-switch seed of `mode` (of either kind).
pub fn boundary_seed(mode: Mode, bm: OneSwitchMode, p: &BoundaryPoint) -> Seed {
    Seed::guess(p.phi, degenerate(mode, bm, p))
}

/// A mode of the other kind or α: from the parent's solution; at a target without a
/// parent from the closed form of section 2 (no boundary seeds, no continuation in `l`).
fn solve_other_mode(
    ctx: &Context,
    e: &Endpoints,
    mode: Mode,
    parent: Option<Parent>,
) -> Result<ModeSolution, SolveFailure> {
    let seed = match parent_seed(parent, mode) {
        Some(seed) => seed,
        None if parent.is_some() => return Err(SolveFailure::NotPropagated),
        None => Seed::guess(e.target, linear::frozen_guess(ctx.arm, e, mode)),
    };
    solve_from_seeds(ctx.arm, e, mode, &[seed], &direct(ctx.opts))
}

/// The parent's solution of `mode` as a seed, if it has one.
fn parent_seed(parent: Option<Parent>, mode: Mode) -> Option<Seed> {
    let p = parent?;
    Some(Seed::from_solution(p.target, p.answer.solution(mode)?))
}

/// `opts` for the seeds alone: no continuation in `l`, no multi-start.
fn direct(opts: &SolverOptions) -> SolverOptions {
    SolverOptions {
        continuation: false,
        multistart: false,
        ..*opts
    }
}

/// One mode: from the parent's solution, else from the target's own seeds.
fn solve_mode(
    ctx: &Context,
    e: &Endpoints,
    region: Region,
    mode: Mode,
    parent: Option<Parent>,
) -> Result<ModeSolution, SolveFailure> {
    let direct = direct(ctx.opts);
    let mut first_err = None;
    if let Some(seed) = parent_seed(parent, mode) {
        match solve_from_seeds(ctx.arm, e, mode, &[seed], &direct) {
            Ok(s) => return Ok(s),
            Err(err) => first_err = Some(err),
        }
    }
    let mut seeds = vec![Seed::guess(
        e.target,
        linear::frozen_guess(ctx.arm, e, mode),
    )];
    seeds.extend(boundary_seeds(ctx.map, region, mode, e.target));
    match solve_from_seeds(ctx.arm, e, mode, &seeds, &direct) {
        Ok(s) => return Ok(s),
        Err(err) => {
            first_err.get_or_insert(err);
        }
    }
    if let Ok(s) = continuation_in_l(ctx.arm, e, mode, ctx.opts) {
        return Ok(s);
    }
    Err(first_err.expect("at least one seed was tried"))
}

/// Steps along a branch, from its point nearest to the target, of the boundary seeds
/// (about 1 rad apart at the traced spacing).
pub const BOUNDARY_OFFSETS: [i64; 3] = [0, -50, 50];

/// The boundary seeds of `mode` at `target`: on each branch bounding `region`, the
/// point nearest to `target` and the points [`BOUNDARY_OFFSETS`] steps along the branch
/// from it (in this order), among the points within the box around the start that just holds the
/// target (so that a trace over that box, as `solve` makes, offers the same points); each
/// one-switch control written as a degenerate three-switch solution of `mode` (`t2 = 0`
/// or `t3 = T`).
pub fn boundary_seeds(map: &RegionMap, region: Region, mode: Mode, target: [f64; 2]) -> Vec<Seed> {
    let Some(poly) = map.polygon(region) else {
        return Vec::new();
    };
    if region.kind() != Some(mode.kind) {
        return Vec::new();
    }
    let s = map.boundary.start;
    let reach = seed_box(s, target);
    let mut out = Vec::new();
    for &bm in &poly.between {
        let br = map.boundary.branch(bm);
        let Some((k, _)) = nearest_seed_point(map, bm, target) else {
            continue;
        };
        for &off in &BOUNDARY_OFFSETS {
            let i = k as i64 + off;
            if i < 1 || i as usize >= br.points.len() {
                continue;
            }
            let p = &br.points[i as usize];
            if in_box(s, reach, p.phi) {
                out.push(Seed::guess(p.phi, degenerate(mode, bm, p)));
            }
        }
    }
    out
}

/// The point of branch `bm` nearest to `target` (the first of equal distance; the
/// branch's first point, the start, excluded) among those within [`seed_box`] of the
/// start, so that a trace over that box, as `solve` makes, offers the same points: its
/// index along the branch and its squared distance.
pub fn nearest_seed_point(
    map: &RegionMap,
    bm: OneSwitchMode,
    target: [f64; 2],
) -> Option<(usize, f64)> {
    let s = map.boundary.start;
    let reach = seed_box(s, target);
    map.boundary
        .branch(bm)
        .points
        .iter()
        .enumerate()
        .skip(1)
        .filter(|(_, p)| in_box(s, reach, p.phi))
        .map(|(i, p)| {
            (
                i,
                (p.phi[0] - target[0]).powi(2) + (p.phi[1] - target[1]).powi(2),
            )
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// Whether `phi` lies in the box of half-width `reach` around `s`.
fn in_box(s: [f64; 2], reach: f64, phi: [f64; 2]) -> bool {
    (phi[0] - s[0]).abs() <= reach && (phi[1] - s[1]).abs() <= reach
}

/// The one-switch control of boundary point `p` of branch `bm` as a (degenerate)
/// three-switch solution of `mode`.
fn degenerate(mode: Mode, bm: OneSwitchMode, p: &BoundaryPoint) -> SwitchTimes {
    let (t1b, tau, t) = (p.t_solved, p.t_fixed, p.t_final);
    match mode.kind {
        // M2's single switch at τ becomes v_β with t3 = T (β = β') or t2 = 0.
        OneSwitch::M1 if mode.beta == bm.beta => SwitchTimes {
            t1: t1b,
            t2: tau,
            t3: t,
            t_final: t,
        },
        OneSwitch::M1 => SwitchTimes {
            t1: t1b,
            t2: 0.0,
            t3: tau,
            t_final: t,
        },
        // M1's single switch at T/2 becomes v_β with t3 = T (β = α') or t2 = 0.
        OneSwitch::M2 if mode.beta == bm.alpha => SwitchTimes {
            t1: tau,
            t2: t1b,
            t3: t,
            t_final: t,
        },
        OneSwitch::M2 => SwitchTimes {
            t1: tau,
            t2: 0.0,
            t3: t1b,
            t_final: t,
        },
    }
}

/// Half-width of the box around the start whose boundary points may seed `target`:
/// the target's Chebyshev distance, with a margin.
pub fn seed_box(start: [f64; 2], target: [f64; 2]) -> f64 {
    let r = (target[0] - start[0])
        .abs()
        .max((target[1] - start[1]).abs());
    seed_reach(r)
}

/// [`seed_box`] of a target at Chebyshev distance `r` from the start.
pub fn seed_reach(r: f64) -> f64 {
    1.05 * r + 0.1
}

/// Relative gap in T above which a neighbour's solution is offered to a repair (the
/// smooth change of T between neighbouring grid points is far smaller).
pub const REPAIR_GAP: f64 = 0.02;

/// A neighbour's answer offered to [`repaired`].
#[derive(Debug, Clone, Copy)]
pub struct Neighbour<'a> {
    /// Its target.
    pub target: [f64; 2],
    /// Its answer.
    pub answer: &'a Answer,
}

/// A lateral repair of `own`: every mode tried there is solved again from the fastest
/// neighbour whose solution of that mode is faster by more than [`REPAIR_GAP`] (or from
/// the fastest that solved it at all, where `own` failed; the first of equal T); the
/// result replaces `own`'s when it is faster. `None` when nothing improved.
/// Reads nothing but `own` and `neighbours`, so a sweep's repair pass and `solve` agree.
pub fn repaired(
    ctx: &Context,
    target: [f64; 2],
    own: &Answer,
    neighbours: &[Neighbour],
) -> Option<Answer> {
    crate::integrate::with_budget(TARGET_BUDGET, || {
        repaired_within(ctx, target, own, neighbours)
    })
}

fn repaired_within(
    ctx: &Context,
    target: [f64; 2],
    own: &Answer,
    neighbours: &[Neighbour],
) -> Option<Answer> {
    if own.region == Region::Start {
        return None;
    }
    let e = Endpoints {
        start: ctx.start,
        target,
    };
    let quick = SolverOptions {
        path_halvings: 0,
        ..direct(ctx.opts)
    };
    let mut out = own.clone();
    let mut changed = false;
    for c in out.candidates.iter_mut() {
        let t_own = c
            .outcome
            .as_ref()
            .map_or(f64::INFINITY, |s| s.times.t_final);
        let offers: Vec<(f64, Seed)> = neighbours
            .iter()
            .filter_map(|nb| {
                let s = nb.answer.solution(c.mode)?;
                (s.times.t_final < t_own * (1.0 - REPAIR_GAP))
                    .then(|| (s.times.t_final, Seed::from_solution(nb.target, s)))
            })
            .collect();
        if offers.is_empty() {
            continue;
        }
        let (_, seed) = offers
            .into_iter()
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .expect("not empty");
        // Where `own` solved this mode, an iteration heading for its root is abandoned.
        let root = c.outcome.as_ref().ok().map(|s| &s.times);
        if let Ok(Some(s)) = solve_unless_near(ctx.arm, &e, c.mode, &seed, root, &quick)
            && s.times.t_final < t_own - 1e-9
        {
            c.outcome = Ok(s);
            changed = true;
        }
    }
    changed.then(|| {
        out.recompute_best();
        out
    })
}
