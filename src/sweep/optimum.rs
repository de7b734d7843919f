//! The maximum-principle analysis over a solved grid (`sweep --optimal`), on the same
//! continuation tree as the three-switch answers: a node's optimum is searched from its
//! own best three-switch control and from its parent's optimum, and the faster result is
//! kept.

use super::{Sweep, over_tree, parents};
use crate::integrate::IntegrationError;
use crate::model::{Arm, Endpoints};
use crate::optimal::{self, Analysis, Optimum, OptimumOptions};
use crate::region::RegionMap;
use crate::three_switch::ModeSolution;

/// True when two optima have the same switching structure (first signs and counts, and
/// singular arcs on the same drives).
fn same_structure(a: &Optimum, b: &Optimum) -> bool {
    let arcs = |o: &Optimum| o.singular.as_ref().map(|s| s.control.arc.drive);
    a.first_sign() == b.first_sign() && a.switch_counts() == b.switch_counts() && arcs(a) == arcs(b)
}

/// The analysis of one target: the certificate of its best three-switch control `best`,
/// and the optimum searched from that control and, unless the first search ended
/// certified in the parent's structure, from the parent's optimum (restored to this
/// target). The faster optimum is kept (by more than 1e-10 in T).
pub fn analyse_node(
    arm: &Arm,
    e: &Endpoints,
    best: &ModeSolution,
    parent: Option<&Optimum>,
    opts: &OptimumOptions,
) -> Result<Analysis, IntegrationError> {
    crate::integrate::with_budget(OPTIMUM_BUDGET, || {
        analyse_within(arm, e, best, parent, opts)
    })
}

/// Integrator steps the analysis of one target may take: ends a hopeless optimum search
/// with `budget_exhausted`. The most a target of the l = 0.5 optimal sweep (61×61) takes
/// is 1,210,778.
pub const OPTIMUM_BUDGET: u64 = 20_000_000;

fn analyse_within(
    arm: &Arm,
    e: &Endpoints,
    best: &ModeSolution,
    parent: Option<&Optimum>,
    opts: &OptimumOptions,
) -> Result<Analysis, IntegrationError> {
    let u = best
        .mode
        .relay(arm, best.times)
        .expect("a solution's times are feasible");
    let mut a = optimal::analyse(arm, e, &u, opts)?;
    let Some(po) = parent else {
        return Ok(a);
    };
    let settled = a.optimum.as_ref().is_ok_and(|o| {
        o.residual <= opts.residual_tol
            && o.certificate.status.is_certified()
            && same_structure(o, po)
    });
    if settled {
        return Ok(a);
    }
    if let Ok(o) = optimal::optimize(arm, e, &po.control, opts) {
        let bar = a.optimum.as_ref().map_or(f64::INFINITY, |o| o.t_final);
        if o.residual <= opts.residual_tol && o.t_final < bar - 1e-10 {
            a.optimum = Ok(o);
        }
    }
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
            let best = points[k]
                .answer
                .as_ref()
                .and_then(|a| a.best())
                .filter(|s| s.times.t_final > 0.0)?;
            let e = Endpoints {
                start: lattice.start,
                target: points[k].phi,
            };
            let po = parent
                .and_then(Option::as_ref)
                .and_then(|a| a.optimum.as_ref().ok());
            analyse_node(&arm, &e, best, po, opts)
                .ok()
                .map(|a| Box::new(a.compact()))
        },
        tick,
    );
    for (p, a) in sweep.points.iter_mut().zip(analyses) {
        p.optimal = a;
    }
}
