//! The maximum-principle analysis over a solved grid (`sweep --optimal`), on the same
//! continuation tree as the three-switch answers, and for one target along its chain of
//! parents (`solve --optimal`): a global search by continuation from the start.
//!
//! A node's optimum is searched from every optimum its parent found (the best, and up to
//! [`CARRIED`] other certified extremals, continued to this target in their own structure
//! and kept where they stay certified; one is skipped where an optimum of its structure is
//! certified here already), then from every three-switch solution of its
//! answer (all eight modes, fastest first) whose T is at most [`PROMISING`] times that of
//! the fastest certified optimum so far (all of them while none is certified) and whose structure is
//! not that of an optimum certified here already. Distinct results (structure, or T by more
//! than 1e-9 relative) are kept; the fastest is reported, and the others are carried on
//! to the node's children.

use super::{Sweep, over_tree, parents};
use crate::control::Relay;
use crate::integrate::IntegrationError;
use crate::model::{Arm, Endpoints};
use crate::optimal::{self, Analysis, CARRIED, Optimum, OptimumOptions};
use crate::region::RegionMap;
use crate::three_switch::{Answer, T_TIE};

/// True when two optima are the same extremal: the same structure and T within 1e-9.
fn same_optimum(a: &Optimum, b: &Optimum) -> bool {
    a.structure() == b.structure() && (a.t_final - b.t_final).abs() <= 1e-9 * a.t_final.max(1.0)
}

/// The analysis of one target: the certificate of its best three-switch control, and the
/// global search of the module docs (`parent`: the parent's analysis, if any).
pub fn analyse_node(
    arm: &Arm,
    e: &Endpoints,
    answer: &Answer,
    parent: Option<&Analysis>,
    opts: &OptimumOptions,
) -> Result<Analysis, IntegrationError> {
    crate::integrate::with_budget(OPTIMUM_BUDGET, || {
        analyse_within(arm, e, answer, parent, opts)
    })
}

/// Integrator steps the analysis of one target may take: ends a hopeless optimum search
/// with `budget_exhausted`.
pub const OPTIMUM_BUDGET: u64 = 20_000_000;

/// A three-switch solution is a start when its T is at most this factor times that of the
/// fastest certified optimum found so far: 1, only a start faster than it (on the
/// l = 0.5 optimal sweep 31×31, a factor of 1.02 found no faster optimum and took 1.15×
/// the time).
pub const PROMISING: f64 = 1.0;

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

/// Keeps `o` in `found` when it is usable and new.
fn keep(found: &mut Vec<Optimum>, o: Optimum, opts: &OptimumOptions) {
    if o.residual <= opts.residual_tol && !found.iter().any(|f| same_optimum(f, &o)) {
        found.push(o);
    }
}

fn analyse_within(
    arm: &Arm,
    e: &Endpoints,
    answer: &Answer,
    parent: Option<&Analysis>,
    opts: &OptimumOptions,
) -> Result<Analysis, IntegrationError> {
    let best = answer.best().expect("a solved target");
    let u = best
        .mode
        .relay(arm, best.times)
        .expect("a solution's times are feasible");
    let pmp = optimal::certify(arm, e, &u, &opts.certify)?;
    let mut found: Vec<Optimum> = Vec::new();
    let has_structure = |found: &[Optimum], s: &crate::control::Structure| {
        found
            .iter()
            .any(|f| f.certificate.status.is_certified() && f.structure() == *s)
    };
    // The parent's optima, continued here (the others unless one of their structure is
    // certified here already).
    let mut first_failure = None;
    let in_structure = OptimumOptions {
        max_needles: 0,
        ..*opts
    };
    if let Some(p) = parent {
        let mut carried: Vec<&Relay> = Vec::new();
        if let Ok(o) = &p.optimum {
            carried.push(&o.control);
        }
        carried.extend(p.others.iter());
        for (i, c) in carried.into_iter().enumerate() {
            let s = crate::control::Control::from_relay(c).structure();
            if i > 0 && has_structure(&found, &s) {
                continue;
            }
            // The others only in their own structure (no needles): kept where they
            // stay certified.
            let o = if i == 0 {
                optimal::continue_optimum(arm, e, p.optimum.as_ref().expect("the best"), opts)
            } else {
                optimal::optimize(arm, e, c, &in_structure)
            };
            if let Ok(o) = o
                && (i == 0 || o.certificate.status.is_certified())
            {
                keep(&mut found, o, opts);
            }
        }
    }
    // The fastest three-switch control, unless a certified optimum is already faster by
    // more than the margin.
    let bar = |found: &[Optimum]| {
        found
            .iter()
            .filter(|o| o.certificate.status.is_certified())
            .map(|o| o.t_final)
            .fold(f64::INFINITY, f64::min)
    };
    let structure_of =
        |r: &Relay| crate::control::Control::from_relay(&optimal::normalized(r)).structure();
    if best.times.t_final <= PROMISING * bar(&found) && !has_structure(&found, &structure_of(&u)) {
        match optimal::optimize(arm, e, &u, opts) {
            Ok(o) => keep(&mut found, o, opts),
            Err(err) => first_failure = Some(err),
        }
    }
    // Every other three-switch solution that is nearly as fast as the best optimum so far.
    for (t, start) in three_switch_starts(arm, answer, &u) {
        if t > PROMISING * bar(&found) {
            break;
        }
        if has_structure(&found, &structure_of(&start)) {
            continue;
        }
        if let Ok(o) = optimal::optimize(arm, e, &start, opts) {
            keep(&mut found, o, opts);
        }
    }
    // Fastest first (the first found of equal T).
    found.sort_by(|x, y| {
        let tie = (x.t_final - y.t_final).abs() <= 1e-10 * x.t_final.max(1.0);
        if tie {
            std::cmp::Ordering::Equal
        } else {
            x.t_final.total_cmp(&y.t_final)
        }
    });
    let extremals_found = found
        .iter()
        .filter(|o| o.certificate.status.is_certified())
        .count();
    let mut rest = found.into_iter();
    let optimum = match rest.next() {
        Some(o) => Ok(o),
        None => Err(
            first_failure.unwrap_or(optimal::OptimumFailure::Restoration {
                residual: f64::INFINITY,
            }),
        ),
    };
    let a = Analysis {
        pmp,
        optimum,
        extremals_found,
        others: rest
            .filter(|o| o.certificate.status.is_certified())
            .take(CARRIED)
            .map(|o| o.control)
            .collect(),
    };
    Ok(a)
}

/// Adds the maximum-principle analysis to every solved point of `sweep` (not the start),
/// node after parent on the sweep's continuation tree, in parallel. The outcome does not
/// depend on the number of threads.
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
    let analyses = over_tree(
        &parents,
        |k, parent: Option<&Option<Box<Analysis>>>| {
            let answer = points[k]
                .answer
                .as_ref()
                .filter(|a| a.best().is_some_and(|s| s.times.t_final > 0.0))?;
            let e = Endpoints {
                start: lattice.start,
                target: points[k].phi,
            };
            let pa = parent.and_then(Option::as_ref).map(|b| &**b);
            analyse_node(&arm, &e, answer, pa, opts)
                .ok()
                .map(|a| Box::new(a.compact()))
        },
        tick,
    );
    for (p, a) in sweep.points.iter_mut().zip(analyses) {
        p.optimal = a;
    }
}
