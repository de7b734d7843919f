//! The maximum-principle analysis over a solved grid (`sweep --optimal`), on the same
//! continuation tree as the three-switch answers, and for one target along its chain of
//! parents (`solve --optimal`): a global search by continuation from the start.
//!
//! A node's optimum is searched from every optimum its parent found (the best, and up to
//! [`CARRIED`] other certified extremals, continued to this target in their own structure
//! and kept where they stay certified; one is skipped where an optimum of its structure is
//! certified here already), then from every three-switch solution of its
//! answer (all eight modes, fastest first) whose T is at most [`PROMISING`] times that of
//! the fastest certified optimum so far (all of them while none is certified) and whose
//! structure is not that of an optimum certified here already, then under the same rule
//! from the modes that stopped on a constraint, each with a pulse in one arc. Distinct
//! results (structure, or T by more than 1e-9 relative) are kept; the fastest is
//! reported, and the others are carried on to the node's children. These are the tree
//! analyses, each of the node's three-switch tree value (its answer before the lateral
//! repair, so that one target's replay needs
//! no final answers along its chain); a node's own analysis is of its final answer (the
//! same where the repair changed nothing), then repaired from the neighbours' tree
//! analyses ([`repair_optimum`]) and, with [`OptimumOptions::repair_passes`] 2, once more
//! from those tree analyses repaired alike where that found a faster optimum
//! ([`final_analysis`]), in the sweep and for one target alike.

use std::collections::BTreeMap;

use rayon::prelude::*;

use super::mirror::{Symmetry, computed, mirror_the_rest, over_tree_mirrored, with_mirrors};
use super::{Lattice, Sweep, parents};
use crate::control::{Control, Relay};
use crate::integrate::IntegrationError;
use crate::model::{Arm, Endpoints};
use crate::optimal::{self, Analysis, CARRIED, Optimum, OptimumFailure, OptimumOptions};
use crate::region::RegionMap;
use crate::three_switch::{Answer, SolveFailure, T_TIE};

/// True when `answer` has a motion to analyse: a solution with T > 0 (not the start).
pub fn analysable(answer: &Answer) -> bool {
    answer.best().is_some_and(|s| s.times.t_final > 0.0)
}

/// True when the optimum of a target of three-switch answer `answer` is searched, its
/// parent handing on `parent`: where the answer is [`analysable`], or where it has no
/// three-switch solution but the parent has an optimum to continue (at `l = 0.6`, 61×61,
/// 96 targets have none, all eight modes stalled or on a constraint; the chain brings a
/// certified optimum to 2 of them).
pub fn searchable(answer: &Answer, parent: Option<Link>) -> bool {
    analysable(answer) || (answer.best().is_none() && parent.is_some_and(|p| p.optimum.is_ok()))
}

/// True when two optima are the same extremal: the same structure and T within 1e-9.
fn same_optimum(a: &Optimum, b: &Optimum) -> bool {
    a.structure() == b.structure() && (a.t_final - b.t_final).abs() <= 1e-9 * a.t_final.max(1.0)
}

/// What a node's search hands on to its children and neighbours: its optimum (or why
/// there is none) and its other certified optima; a view of an [`Analysis`] or a [`Search`].
#[derive(Debug, Clone, Copy)]
pub struct Link<'a> {
    /// The optimum found, or why there is none.
    pub optimum: &'a Result<Optimum, OptimumFailure>,
    /// The other distinct optima (fastest first).
    pub others: &'a [Relay],
}

/// The global search of one target without the certificate of its three-switch control:
/// what the nodes along a chain need (their certificates are never reported).
#[derive(Debug, Clone, PartialEq)]
pub struct Search {
    /// The time-optimal control found, or why there is none.
    pub optimum: Result<Optimum, OptimumFailure>,
    /// Distinct certified extremals the search found.
    pub extremals_found: usize,
    /// The other distinct optima found (see [`Analysis::others`]).
    pub others: Vec<Relay>,
}

impl Search {
    /// What it hands on.
    pub fn link(&self) -> Link<'_> {
        Link {
            optimum: &self.optimum,
            others: &self.others,
        }
    }

    /// The same search without the dense costate samples.
    pub fn compact(mut self) -> Self {
        if let Ok(o) = &mut self.optimum {
            o.compact();
        }
        self
    }

    /// The analysis of this search, without a certificate of the three-switch control
    /// (what a neighbour's repair reads of it is the same).
    pub fn into_analysis(self) -> Analysis {
        Analysis {
            pmp: None,
            optimum: self.optimum,
            extremals_found: self.extremals_found,
            others: self.others,
        }
    }
}

/// What an analysis hands on.
pub fn link(a: &Analysis) -> Link<'_> {
    Link {
        optimum: &a.optimum,
        others: &a.others,
    }
}

/// The analysis of one target: the certificate of its best three-switch control, and the
/// global search of the module docs (`parent`: what the parent's analysis hands on).
/// Where the answer has no three-switch solution, no certificate, and the parent's optima
/// continued alone. Panics where the target is not [`searchable`].
pub fn analyse_node(
    arm: &Arm,
    e: &Endpoints,
    answer: &Answer,
    parent: Option<Link>,
    opts: &OptimumOptions,
) -> Result<Analysis, IntegrationError> {
    crate::integrate::with_budget(OPTIMUM_BUDGET, || {
        let pmp = answer
            .best()
            .map(|_| optimal::certify(arm, e, &best_relay(arm, answer), &opts.certify))
            .transpose()?;
        let s = search_within(arm, e, answer, parent, opts)?;
        Ok(Analysis {
            pmp,
            optimum: s.optimum,
            extremals_found: s.extremals_found,
            others: s.others,
        })
    })
}

/// [`analyse_node`] without the certificate of the three-switch control, on the same
/// budget. Panics where the target is not [`searchable`].
pub fn search_node(
    arm: &Arm,
    e: &Endpoints,
    answer: &Answer,
    parent: Option<Link>,
    opts: &OptimumOptions,
) -> Result<Search, IntegrationError> {
    crate::integrate::with_budget(OPTIMUM_BUDGET, || {
        search_within(arm, e, answer, parent, opts)
    })
}

/// Integrator steps the analysis of one target may take: ends a hopeless optimum search
/// with `budget_exhausted`.
pub const OPTIMUM_BUDGET: u64 = 20_000_000;

/// A three-switch solution is a start when its T is at most this factor times that of the
/// fastest certified optimum found so far: 1, only a start faster than it (on the
/// l = 0.5 optimal sweep 31×31, a factor of 1.02 found no faster optimum and took 1.15×
/// the time). With [`optimal::Starts::All`] every one is a start.
pub const PROMISING: f64 = 1.0;

/// The factor of [`PROMISING`], or with [`optimal::Starts::All`] none.
fn margin(opts: &OptimumOptions) -> f64 {
    match opts.starts {
        optimal::Starts::Faster => PROMISING,
        optimal::Starts::All => f64::INFINITY,
    }
}

/// The three-switch solutions of `answer` other than `best`, fastest first, one per
/// distinct T.
fn three_switch_starts(arm: &Arm, answer: &Answer, best: &Relay) -> Vec<(f64, Relay)> {
    let mut sols: Vec<_> = answer
        .candidates
        .iter()
        .filter_map(|c| c.outcome.as_ref().ok())
        .filter(|s| s.times.t_final > 0.0)
        .collect();
    sols.sort_by(|a, b| a.times.t_final.total_cmp(&b.times.t_final));
    let mut out: Vec<(f64, Relay)> = Vec::new();
    for s in sols {
        let t = s.times.t_final;
        if out.last().is_some_and(|l| t <= l.0 + T_TIE * l.0.max(1.0)) {
            continue;
        }
        if let Ok(u) = s.mode.relay(arm, s.times)
            && u != *best
        {
            out.push((t, u));
        }
    }
    out
}

/// Width of a pulse inserted into an arc of a mode's control on its constraint, as a
/// fraction of the arc.
const PULSE: f64 = 0.1;

/// A mode's control on its constraint is a start (with a pulse) only where its T is at
/// least this fraction of the best three-switch T (without a three-switch solution, of
/// the parent's optimum): shorter ones are degenerate (T near 0
/// where a mode collapsed; on the optimal sweep of `l = 0.5`, 31×31, 19 such tries took
/// 2.35 s of CPU, integrations running to T = 48–100, and restored none).
const BOUND_FLOOR: f64 = 0.3;

/// Gauss–Newton iterations of the restoration of such a start (no homotopy: on the `l = 0.6`
/// map, 31×31, it restored no start that this did not).
const BOUND_RESTORE_ITER: usize = 15;

/// Starts from the modes of `answer` that ran into a constraint of (3.1): each mode's
/// control where it stopped (a switching lost at 0 or T, or two merged: one unknown too
/// few for the end conditions) with a pulse of the other sign in the middle of one arc,
/// for every arc of either drive; fastest first (by the T where the mode stopped), each
/// control once.
fn bound_starts(arm: &Arm, answer: &Answer) -> Vec<(f64, Relay)> {
    let mut out: Vec<(f64, Relay)> = Vec::new();
    for c in &answer.candidates {
        let Err(SolveFailure::ConstraintActive { times, .. }) = &c.outcome else {
            continue;
        };
        let Ok(u) = c.mode.relay(arm, *times) else {
            continue;
        };
        let u = optimal::normalized(&u);
        for d in 0..2 {
            for p in pulsed(&u, d) {
                if !out.iter().any(|(_, q)| *q == p) {
                    out.push((times.t_final, p));
                }
            }
        }
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

/// `u` with a pulse of the other sign, [`PULSE`] of the arc wide, in the middle of each
/// arc of drive `d` in turn.
fn pulsed(u: &Relay, d: usize) -> Vec<Relay> {
    let t_final = u.t_final();
    let sw = u.switches(d);
    let ends: Vec<f64> = std::iter::once(0.0)
        .chain(sw.iter().copied())
        .chain(std::iter::once(t_final))
        .collect();
    let mut out = Vec::new();
    for (k, w) in ends.windows(2).enumerate() {
        let (mid, half) = (0.5 * (w[0] + w[1]), 0.5 * PULSE * (w[1] - w[0]));
        if half <= 0.0 {
            continue;
        }
        let mut switches = [u.switches(0).to_vec(), u.switches(1).to_vec()];
        switches[d].splice(k..k, [mid - half, mid + half]);
        if let Ok(p) = Relay::new(u.limits(), u.first_sign(), switches, t_final) {
            out.push(p);
        }
    }
    out
}

/// Keeps `o` in `found` when it is usable and new.
fn keep(found: &mut Vec<Optimum>, o: Optimum, opts: &OptimumOptions) {
    if o.residual <= opts.residual_tol && !found.iter().any(|f| same_optimum(f, &o)) {
        found.push(o);
    }
}

/// A tree analysis along a chain: the search at `e` from the node's tree value `answer`
/// and its parent's, compacted; `None` where there is no motion to analyse or the
/// integration fails.
pub(crate) fn tree_search(
    arm: &Arm,
    e: &Endpoints,
    answer: Option<&Answer>,
    parent: Option<&Search>,
    opts: &OptimumOptions,
) -> Option<Search> {
    let parent = parent.map(Search::link);
    let answer = answer.filter(|a| searchable(a, parent))?;
    Some(search_node(arm, e, answer, parent, opts).ok()?.compact())
}

/// The best three-switch solution of a solved `answer` as a relay control.
fn best_relay(arm: &Arm, answer: &Answer) -> Relay {
    let best = answer.best().expect("a solved target");
    best.mode
        .relay(arm, best.times)
        .expect("a solution's times are feasible")
}

fn search_within(
    arm: &Arm,
    e: &Endpoints,
    answer: &Answer,
    parent: Option<Link>,
    opts: &OptimumOptions,
) -> Result<Search, IntegrationError> {
    let Some(best) = answer.best() else {
        let p = parent.expect("a searchable target: its parent's optimum");
        return Ok(from_parent_alone(arm, e, answer, p, opts));
    };
    let u = best_relay(arm, answer);
    let mut found = parent.map_or_else(Vec::new, |p| from_parent(arm, e, p, opts).0);
    let margin = margin(opts);
    // The fastest three-switch control, unless a certified optimum is faster or has its
    // structure.
    let mut own = None;
    if best.times.t_final <= margin * bar(&found) && !has_structure(&found, &u) {
        let o = optimal::optimize(arm, e, &u, opts);
        if let Ok(o) = &o {
            keep(&mut found, o.clone(), opts);
        }
        own = Some(o);
    }
    // Every other three-switch solution under the same rule.
    let starts = three_switch_starts(arm, answer, &u);
    search_starts(starts, (0.0, margin), &mut found, opts, |s| {
        optimal::optimize(arm, e, s, opts)
    });
    // The modes stopped on a constraint, with a pulse, under the same rule.
    let floor = BOUND_FLOOR * best.times.t_final;
    search_bound_starts(arm, e, answer, (floor, margin), &mut found, opts);
    let (optimum, extremals_found, others) = pick(found);
    let optimum = match (optimum, own) {
        (Some(o), _) => Ok(o),
        (None, Some(r)) => unusable(r),
        (None, None) => unusable(optimal::optimize(arm, e, &u, opts)),
    };
    Ok(Search {
        optimum,
        extremals_found,
        others,
    })
}

/// The search from `starts` (fastest first, by their T) whose T lies between `floor` and
/// `margin` times that of the fastest certified optimum in `found` (at the time), and
/// whose structure is not certified there already; what `search` makes of them is kept
/// in `found` where usable.
fn search_starts(
    starts: Vec<(f64, Relay)>,
    (floor, margin): (f64, f64),
    found: &mut Vec<Optimum>,
    opts: &OptimumOptions,
    search: impl Fn(&Relay) -> Result<Optimum, OptimumFailure>,
) {
    for (t, start) in starts {
        if t > margin * bar(found) {
            break;
        }
        if t < floor || has_structure(found, &start) {
            continue;
        }
        if let Ok(o) = search(&start) {
            keep(found, o, opts);
        }
    }
}

/// [`search_starts`] from [`bound_starts`] (T where their mode stopped), each restored by
/// Gauss–Newton alone.
fn search_bound_starts(
    arm: &Arm,
    e: &Endpoints,
    answer: &Answer,
    limits: (f64, f64),
    found: &mut Vec<Optimum>,
    opts: &OptimumOptions,
) {
    search_starts(bound_starts(arm, answer), limits, found, opts, |s| {
        optimal::optimize_if_restored(arm, e, s, BOUND_RESTORE_ITER, opts)
    });
}

/// Nothing usable: the search's failure `r`, or its residual as a named failure.
fn unusable(r: Result<Optimum, OptimumFailure>) -> Result<Optimum, OptimumFailure> {
    r.and_then(|o| {
        Err(OptimumFailure::Restoration {
            residual: o.residual,
        })
    })
}

/// The search at a target without a three-switch solution: the parent's optima continued
/// ([`from_parent`]), then, where the parent has an optimum, its modes stopped on a
/// constraint with a pulse ([`bound_starts`], from [`BOUND_FLOOR`] times the parent's T
/// up); where none is usable, why the continuation of its best failed.
fn from_parent_alone(
    arm: &Arm,
    e: &Endpoints,
    answer: &Answer,
    p: Link,
    opts: &OptimumOptions,
) -> Search {
    let (mut found, failure) = from_parent(arm, e, p, opts);
    if let Ok(po) = p.optimum {
        let floor = BOUND_FLOOR * po.t_final;
        search_bound_starts(arm, e, answer, (floor, margin(opts)), &mut found, opts);
    }
    let (optimum, extremals_found, others) = pick(found);
    let optimum = match (optimum, failure) {
        (Some(o), _) => Ok(o),
        (None, Some(f)) => Err(f),
        // Not searchable: the parent has no optimum.
        (None, None) => p.optimum.clone(),
    };
    Search {
        optimum,
        extremals_found,
        others,
    }
}

/// The parent's optima continued to `e`: its best by [`optimal::continue_optimum`], the
/// others in their own structure (no needles), kept where they stay certified and no
/// optimum of their structure is certified here already; and why the continuation of its
/// best is not usable (`None` where it is, or where the parent has no optimum).
fn from_parent(
    arm: &Arm,
    e: &Endpoints,
    p: Link,
    opts: &OptimumOptions,
) -> (Vec<Optimum>, Option<OptimumFailure>) {
    let mut found = Vec::new();
    let mut failure = None;
    if let Ok(po) = p.optimum {
        match optimal::continue_optimum(arm, e, po, opts) {
            Ok(o) if o.residual <= opts.residual_tol => keep(&mut found, o, opts),
            r => failure = unusable(r).err(),
        }
    }
    let in_structure = opts.without_needles();
    for c in p.others {
        if has_structure(&found, c) {
            continue;
        }
        if let Ok(o) = optimal::optimize(arm, e, c, &in_structure)
            && o.certificate.status.is_certified()
        {
            keep(&mut found, o, opts);
        }
    }
    (found, failure)
}

/// A neighbour's relay optimum, restored to a target, is optimised there only when it is
/// at most this fraction slower than the target's own optimum: optimising a point restored
/// one grid step away gains less (at the example of [`repair_optimum`], 8e-6 of T; on the
/// 31×31 grid of l = 0.5, step 0.42, at most 5.3e-4).
pub const REPAIR_MARGIN: f64 = 1e-3;

/// A certified singular neighbour is continued to a node with a certified optimum of its
/// own where its T is below that of the node's by more than this fraction. Between
/// certified optima next to each other (eight neighbours), a singular one of them the
/// faster, this holds on the optimal sweeps of `l = 0.5` at 16 pairs of the 31×31 lattice
/// (by up to 15 %, near the origin) and 6 of the 61×61 one (up to 11 %), where the
/// continuation changes nothing, and at `l = 0.6` in the band of slower local minima
/// (25 % at (26π/15, 4π/15), 31×31), where it reaches the faster optimum.
pub const SINGULAR_JUMP: f64 = 0.1;

/// The lateral repair of a target's analysis `own` from its neighbours' analyses (tree
/// values, in a fixed order): each neighbour's certified optimum whose structure `own` has
/// not certified (as its optimum or among its others) is continued to `e` in its own
/// structure (no needles), once per structure, a bang-bang one where [`REPAIR_MARGIN`]
/// allows.
/// Where the fastest of those that stay certified beats `own`'s optimum, it is reported
/// instead (and counted among the extremals found). `None` when nothing is faster.
/// A singular neighbour is continued (by its shooting) only where `own` has no certified
/// optimum or is slower by more than [`SINGULAR_JUMP`]: everywhere (200 tries on the
/// 31×31 grid of l = 0.5) it took 1.6 s of CPU and found nothing faster, while at uncertified nodes it certifies a singular optimum the
/// chain did not bring (12 more targets of the 61×61 map at l = 0.5).
///
/// Continuation along one chain of parents stays on one sheet of extremals; where two
/// structures meet along a curve, the chain can run on the slower side of it
/// (l = 0.5, (−3.35416, −3.382031): 2.653049 on the chain, 2.650820 from a neighbour).
pub fn repair_optimum(
    arm: &Arm,
    e: &Endpoints,
    own: &Analysis,
    neighbours: &[Link],
    opts: &OptimumOptions,
) -> Option<Analysis> {
    crate::integrate::with_budget(OPTIMUM_BUDGET, || {
        repair_within(arm, e, own, neighbours, opts)
    })
}

fn repair_within(
    arm: &Arm,
    e: &Endpoints,
    own: &Analysis,
    neighbours: &[Link],
    opts: &OptimumOptions,
) -> Option<Analysis> {
    let certified = |o: &Optimum| o.settled(opts);
    let mut known: Vec<_> = own
        .others
        .iter()
        .map(|r| Control::from_relay(&optimal::normalized(r)).structure())
        .collect();
    let own_certified = own.optimum.as_ref().is_ok_and(certified);
    if own_certified && let Ok(o) = &own.optimum {
        known.push(o.structure());
    }
    let in_structure = opts.without_needles();
    let t_own = own.optimum.as_ref().map_or(f64::INFINITY, |o| o.t_final);
    let bound = (1.0 + REPAIR_MARGIN) * t_own;
    let mut found: Vec<Optimum> = Vec::new();
    for nb in neighbours {
        let Ok(no) = nb.optimum else { continue };
        let s = no.structure();
        if !certified(no) || known.contains(&s) {
            continue;
        }
        known.push(s);
        let o = if no.singular.is_some() {
            // Only where this node has no certified optimum of its own, or the
            // neighbour's is faster than one grid step explains.
            if own_certified && no.t_final >= (1.0 - SINGULAR_JUMP) * t_own {
                continue;
            }
            optimal::continue_optimum(arm, e, no, &in_structure)
        } else {
            match optimal::optimize_below(arm, e, &no.control, bound, opts) {
                Some(o) => o,
                None => continue,
            }
        };
        if let Ok(o) = o
            && certified(&o)
            && !found.iter().any(|f| same_optimum(f, &o))
        {
            found.push(o);
        }
    }
    let fresh = found.len();
    let best = found
        .into_iter()
        .reduce(|a, b| if b.t_final < a.t_final { b } else { a })?;
    (best.t_final < t_own - 1e-10 * t_own.max(1.0)).then(|| Analysis {
        pmp: own.pmp.clone(),
        optimum: Ok(best),
        extremals_found: own.extremals_found + fresh,
        others: own.others.clone(),
    })
}

/// T of the fastest certified optimum in `found` (infinite without one).
fn bar(found: &[Optimum]) -> f64 {
    found
        .iter()
        .filter(|o| o.certificate.status.is_certified())
        .map(|o| o.t_final)
        .fold(f64::INFINITY, f64::min)
}

/// True when a certified optimum in `found` has the structure of relay `r`.
fn has_structure(found: &[Optimum], r: &Relay) -> bool {
    let s = Control::from_relay(&optimal::normalized(r)).structure();
    found
        .iter()
        .any(|f| f.certificate.status.is_certified() && f.structure() == s)
}

/// The reported optimum (the first found of those within 1e-10 of the fastest T), the
/// number of certified extremals, and the other certified ones, fastest first (at most
/// [`CARRIED`]).
fn pick(found: Vec<Optimum>) -> (Option<Optimum>, usize, Vec<Relay>) {
    let extremals = found
        .iter()
        .filter(|o| o.certificate.status.is_certified())
        .count();
    let t_min = found
        .iter()
        .map(|o| o.t_final)
        .fold(f64::INFINITY, f64::min);
    let Some(i) = found
        .iter()
        .position(|o| o.t_final <= t_min + 1e-10 * t_min.max(1.0))
    else {
        return (None, extremals, Vec::new());
    };
    let mut rest = found;
    let best = rest.remove(i);
    rest.retain(|o| o.certificate.status.is_certified());
    rest.sort_by(|x, y| x.t_final.total_cmp(&y.t_final));
    let others = rest.into_iter().take(CARRIED).map(|o| o.control).collect();
    (Some(best), extremals, others)
}

/// Adds the maximum-principle analysis to every solved point of `sweep` (not the start),
/// in parallel; the outcome does not depend on the number of threads. The tree analyses
/// run node after parent on the sweep's continuation tree, each from the node's tree value
/// (its three-switch answer before the lateral repair, as `solve` can replay it along one
/// chain); a node's own analysis is that, or where the repair changed its answer, the
/// analysis of its final answer from its parent's tree analysis; then it is repaired from
/// its neighbours' tree analyses ([`repair_optimum`]), and with two repair passes again
/// from the neighbours' tree analyses repaired alike ([`final_analysis`]). Where the sweep
/// mirrored half the grid
/// ([`Sweep::mirrored`]), so does its analysis ([`Analysis::mirrored`]).
pub fn analyse_sweep(
    map: &RegionMap,
    sweep: &mut Sweep,
    opts: &OptimumOptions,
    tick: &(dyn Fn() + Sync),
) {
    let lattice = sweep.lattice;
    let regions: Vec<_> = sweep.points.iter().map(|p| p.region).collect();
    let parents = parents(&lattice, &regions);
    let arm = map.boundary.arm;
    let points = &sweep.points;
    let trees = &sweep.tree_values;
    let endpoints = |k: usize| Endpoints {
        start: lattice.start,
        target: points[k].phi,
    };
    let analysed = |answer: Option<&Answer>, parent: Option<&Analysis>, k: usize| {
        let parent = parent.map(link);
        let answer = answer.filter(|a| searchable(a, parent))?;
        analyse_node(&arm, &endpoints(k), answer, parent, opts)
            .ok()
            .map(|a| Box::new(a.compact()))
    };
    let sym = Symmetry::of(&lattice, &regions, sweep.mirrored);
    let analyses = over_tree_mirrored(
        &parents,
        sym,
        |k, parent: Option<&Option<Box<Analysis>>>| {
            let answer = trees.get(&k).or(points[k].answer.as_ref());
            analysed(answer, parent.and_then(Option::as_deref), k)
        },
        tick,
    );
    let solved_finals: Vec<(usize, Option<Box<Analysis>>)> = trees
        .keys()
        .copied()
        .filter(|&k| computed(sym, k))
        .collect::<Vec<_>>()
        .into_par_iter()
        .map(|k| {
            let parent = parents[k].and_then(|p| analyses[p].as_deref());
            (k, analysed(points[k].answer.as_ref(), parent, k))
        })
        .collect();
    let finals: BTreeMap<usize, Option<Box<Analysis>>> =
        with_mirrors(sym, solved_finals).into_iter().collect();
    let repaired = repair_sweep(&arm, &lattice, points, &finals, &analyses, sym, opts);
    for (p, a) in sweep.points.iter_mut().zip(repaired) {
        p.optimal = a;
    }
}

/// The analysis a target reports, from `first`, its analysis after the first lateral
/// repair ([`repair_optimum`] from its neighbours' tree analyses, or its own analysis where
/// that found nothing faster): repaired a second time from `handed` (empty with one repair
/// pass, [`OptimumOptions::repair_passes`]), what its neighbours hand on (in the order of
/// [`Lattice::neighbours`]: each one's tree analysis where the same first repair of it
/// found a faster optimum); where its search ended short on an
/// order-2 arc, gone on with more switchings ([`optimal::go_on_chattering`]); then the
/// bunch of switchings read ([`optimal::read_bunch`]). The sweep and `solve` alike.
///
/// The second pass carries a faster optimum one more grid step: where the chain of
/// parents runs on a slower sheet of extremals over a band of nodes, the first pass
/// reaches the band's edge only (l = 0.6, 61×61: the second lowers T_opt at 80 more
/// targets, by up to 0.78; at l = 0.2 and 0.5 it changes no T_opt).
pub fn final_analysis(
    arm: &Arm,
    e: &Endpoints,
    first: Analysis,
    handed: &[Link],
    opts: &OptimumOptions,
) -> Analysis {
    let mut a = if handed.is_empty() {
        first
    } else {
        repair_optimum(arm, e, &first, handed, opts).unwrap_or(first)
    };
    if let Ok(o) = &mut a.optimum {
        let before = o.certificate.status.is_certified();
        optimal::go_on_chattering(arm, e, o, opts);
        // A relay certified on the arc is one more distinct extremal met.
        if !before && o.certificate.status.is_certified() {
            a.extremals_found += 1;
        }
        optimal::read_bunch(arm, e, o, opts);
    }
    a
}

/// The lateral repair of the sweep, in Jacobi passes in parallel (with `sym`, at the solved
/// nodes, mirrored at the others): [`repair_optimum`] of every analysed node's own analysis
/// (its tree analysis, or `finals` where that differs) from its neighbours' tree analyses,
/// then [`final_analysis`]; with [`OptimumOptions::repair_passes`] 2, from what the
/// neighbours hand on: each one's tree analysis repaired the same way, where that found a
/// faster optimum.
fn repair_sweep(
    arm: &Arm,
    lattice: &Lattice,
    points: &[super::GridPoint],
    finals: &BTreeMap<usize, Option<Box<Analysis>>>,
    analyses: &[Option<Box<Analysis>>],
    sym: Option<Symmetry>,
    opts: &OptimumOptions,
) -> Vec<Option<Box<Analysis>>> {
    let e = |k: usize| Endpoints {
        start: lattice.start,
        target: points[k].phi,
    };
    let first_repair = |k: usize, own: &Analysis| {
        repair_optimum(
            arm,
            &e(k),
            own,
            &neighbour_links(lattice, analyses, k),
            opts,
        )
    };
    let two = opts.repair_passes >= 2;
    let mut handed: Vec<Option<Box<Analysis>>> = (0..analyses.len())
        .into_par_iter()
        .map(|k| {
            if !two || !computed(sym, k) {
                return None;
            }
            Some(Box::new(first_repair(k, analyses[k].as_deref()?)?))
        })
        .collect();
    mirror_the_rest(sym, &mut handed);
    let handed = &handed;
    let mut out: Vec<Option<Box<Analysis>>> = (0..analyses.len())
        .into_par_iter()
        .map(|k| {
            if !computed(sym, k) {
                return None;
            }
            let own = match finals.get(&k) {
                Some(own) => own.as_deref(),
                None => analyses[k].as_deref(),
            }?;
            let first = if two && !finals.contains_key(&k) {
                // Its own analysis is its tree analysis: repaired already, to hand on.
                handed[k].as_deref().unwrap_or(own).clone()
            } else {
                first_repair(k, own).unwrap_or_else(|| own.clone())
            };
            let a = final_analysis(
                arm,
                &e(k),
                first,
                &neighbour_links(lattice, handed, k),
                opts,
            );
            Some(Box::new(a.compact()))
        })
        .collect();
    mirror_the_rest(sym, &mut out);
    out
}

/// What the grid neighbours of node `k` with a value in `values` hand on, in the order of
/// [`Lattice::neighbours`].
fn neighbour_links<'v>(
    lattice: &Lattice,
    values: &'v [Option<Box<Analysis>>],
    k: usize,
) -> Vec<Link<'v>> {
    lattice
        .neighbours(lattice.node(k))
        .filter_map(|c| values[lattice.index(c)?].as_deref().map(link))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pulse of the other sign, a tenth of the arc wide, in the middle of each arc of
    /// the drive, the other drive as it was.
    #[test]
    fn a_pulse_of_the_other_sign_is_set_in_the_middle_of_each_arc() {
        let u = Relay::new([2.0, 1.0], [1, -1], [vec![1.0], vec![0.5]], 2.0).unwrap();
        let p = pulsed(&u, 0);
        assert_eq!(p.len(), 2);
        for (q, (mid, half)) in p.iter().zip([(0.5, 0.05), (1.5, 0.05)]) {
            assert_eq!(q.switches(1), u.switches(1));
            assert_eq!(q.first_sign(), u.first_sign());
            let level = q.torque(mid)[0];
            assert_eq!(level, -u.torque(mid)[0], "the pulse has the other sign");
            for t in [mid - 1.1 * half, mid + 1.1 * half] {
                assert_eq!(
                    q.torque(t),
                    u.torque(t),
                    "the same outside the pulse at {t}"
                );
            }
        }
        let m2 = pulsed(&u, 1);
        let s = m2[1].switches(1);
        assert_eq!(s.len(), 3);
        assert!((0.5 * (s[1] + s[2]) - 1.25).abs() < 1e-15 && (s[2] - s[1] - 0.15).abs() < 1e-15);
    }
}
