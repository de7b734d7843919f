//! The grid sweep behind Fig. 2 and the T-maps: every node of an `n × n` grid over the
//! box `start + [−E, E]²` classified and solved, in parallel.
//!
//! Each node is solved by [`crate::three_switch::strategy::solve_target`] from its parent in
//! the continuation tree of [`Lattice`] (the inward neighbour nearest to the ray from the
//! start), and is
//! scheduled as soon as its parent is done; then the lateral repair passes, and the
//! [`sheet`] chains that carry the other kind toward Φ0. A node reads nothing but its
//! parent (and, in the repair and its sheet chain, a bounded set of neighbours), so the
//! result does not depend on the number of threads, and one target can be solved exactly
//! as the sweep solves it by walking its chains (what `solve` does, [`Replay`]).
//!
//! From the start (0, 0) the sweep and its analysis are centrally symmetric bit for bit,
//! so by default ([`SweepOptions::mirror`]) only the nodes of orientation 1 are solved and
//! the others take their mirror nodes' values mirrored ([`Answer::mirrored`],
//! [`Analysis::mirrored`]): the same outcome in about half the time.

pub mod lattice;
mod mirror;
mod optimum;
pub mod replay;
pub mod sheet;

use std::sync::OnceLock;

use rayon::prelude::*;

pub use lattice::{Lattice, Node};
use optimum::tree_search;
pub use optimum::{
    Link, REPAIR_MARGIN, SINGULAR_JUMP, Search, analysable, analyse_node, analyse_sweep,
    final_analysis, link, repair_optimum, search_node, searchable,
};
pub use replay::Replay;

use crate::modes::Region;
use crate::optimal::Analysis;
use crate::progress::{Phase, Progress};
use crate::region::RegionMap;
use crate::status::PointStatus;
use crate::three_switch::strategy::{self, Context, Parent};
use crate::three_switch::{Answer, SolverOptions};
use mirror::{Symmetry, computed, over_tree_mirrored, with_mirrors};

/// Distance below which a target counts as on Φ0.
pub const ON_TOL: f64 = 1e-9;

/// Options of a grid sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepOptions {
    /// Points per axis (the grid is `grid × grid`, edges included).
    pub grid: usize,
    /// Distance below which a target counts as on Φ0.
    pub on_tol: f64,
    /// Solver options.
    pub solver: SolverOptions,
    /// Solve only the nodes of orientation 1 and mirror the others, where the central
    /// symmetry about the start is exact (from (0, 0)); the outcome is the same bit for
    /// bit either way, in about half the time.
    pub mirror: bool,
}

impl Default for SweepOptions {
    fn default() -> Self {
        Self {
            grid: 101,
            on_tol: ON_TOL,
            solver: SolverOptions::default(),
            mirror: true,
        }
    }
}

/// The result at one grid point.
#[derive(Debug, Clone, PartialEq)]
pub struct GridPoint {
    /// Target `(φ1ᵀ, φ2ᵀ)`.
    pub phi: [f64; 2],
    /// Its region (`None`: not classified).
    pub region: Option<Region>,
    /// Every mode tried and the best.
    pub answer: Option<Answer>,
    /// The maximum-principle analysis of the best solution (`sweep --optimal`); boxed, so
    /// that a grid without it stays small.
    pub optimal: Option<Box<Analysis>>,
}

impl GridPoint {
    /// `ok`, or why not.
    pub fn status(&self) -> PointStatus {
        match &self.answer {
            None => PointStatus::Unclassified,
            Some(a) => a.status(),
        }
    }

    /// T of the other β of the best solution's kind and α, if it converged.
    pub fn t_other_beta(&self) -> Option<f64> {
        self.answer
            .as_ref()
            .and_then(|a| a.alternative())
            .map(|s| s.times.t_final)
    }

    /// T of the fastest three-switch solution.
    pub fn t_three_switch(&self) -> Option<f64> {
        Some(self.answer.as_ref()?.best()?.times.t_final)
    }
}

/// A solved grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// The lattice of the grid.
    pub lattice: Lattice,
    /// Row-major by φ2ᵀ then φ1ᵀ: index `j·n + i` holds node `(2i − d, 2j − d)`.
    pub points: Vec<GridPoint>,
    /// The tree value (solved from the parent, before the lateral repair) of every point
    /// whose answer the repair changed, by index: the optimal sweep's continuation runs
    /// on tree values.
    pub tree_values: std::collections::BTreeMap<usize, Answer>,
    /// The points (by index) whose final answer took a solution of a sheet chain
    /// ([`sheet`]): a mode of the other kind carried toward Φ0.
    pub from_sheets: std::collections::BTreeSet<usize>,
    /// Whether half the grid was mirrored ([`SweepOptions::mirror`]): its analysis
    /// ([`analyse_sweep`]) does the same.
    pub mirrored: bool,
}

impl Sweep {
    /// Points per axis.
    pub fn n(&self) -> usize {
        self.lattice.n
    }

    /// Half-width of the box.
    pub fn extent(&self) -> f64 {
        self.lattice.extent
    }
}

/// The parent of every grid node (see [`Lattice::parent`]).
pub fn parents(lattice: &Lattice, regions: &[Option<Region>]) -> Vec<Option<usize>> {
    (0..regions.len())
        .map(|k| {
            let region = regions[k]?;
            let node = lattice.node(k);
            let p = lattice.parent(node, region, |c| lattice.index(c).and_then(|i| regions[i]))?;
            lattice.index(p)
        })
        .collect()
}

/// Computes `f(k, parent's result)` for every node of a forest given by `parents`, each
/// as soon as its parent is done, in parallel. `tick` is called once per node.
pub(crate) fn over_tree<R: Send + Sync>(
    parents: &[Option<usize>],
    f: impl Fn(usize, Option<&R>) -> R + Sync,
    tick: &(dyn Fn() + Sync),
) -> Vec<R> {
    let marked = vec![false; parents.len()];
    let counted = |k: usize, parent: Option<&R>| {
        let r = f(k, parent);
        tick();
        r
    };
    over_tree_then(parents, &marked, counted, |_, _, _: Option<&()>| (), |_| ()).0
}

/// [`over_tree`] with more work on the same forest, each part as soon as what it needs
/// is done: `g(k, f's value at k, g's value at k's parent)` on the `marked` nodes (a set
/// closed under parents), and `all(f's values)` once every `f` is done. A chain of `g`
/// thus runs while `f` goes on elsewhere, and `all` while the last `g`s run.
pub(crate) fn over_tree_then<A, B, C>(
    parents: &[Option<usize>],
    marked: &[bool],
    f: impl Fn(usize, Option<&A>) -> A + Sync,
    g: impl Fn(usize, &A, Option<&B>) -> B + Sync,
    all: impl FnOnce(&[&A]) -> C + Send,
) -> (Vec<A>, Vec<Option<B>>, C)
where
    A: Send + Sync,
    B: Send + Sync,
    C: Send + Sync,
{
    use std::sync::Mutex;
    use std::sync::atomic::{AtomicU8, AtomicUsize, Ordering};
    let n = parents.len();
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (k, p) in parents.iter().enumerate() {
        if let Some(p) = p {
            children[*p].push(k);
        }
    }
    let a: Vec<OnceLock<A>> = (0..n).map(|_| OnceLock::new()).collect();
    let b: Vec<OnceLock<B>> = (0..n).map(|_| OnceLock::new()).collect();
    // What a marked node's `g` still waits for: its own `f`, and its parent's `g`.
    let pending: Vec<AtomicU8> = (0..n)
        .map(|k| AtomicU8::new(1 + u8::from(parents[k].is_some_and(|p| marked[p]))))
        .collect();
    let f_done = AtomicUsize::new(0);
    let all = Mutex::new(Some(all));
    let c: OnceLock<C> = OnceLock::new();
    let run_all = || {
        let all = all.lock().expect("not poisoned").take().expect("run once");
        let values: Vec<&A> = a.iter().map(|v| v.get().expect("every f done")).collect();
        let _ = c.set(all(&values));
    };
    struct Job<'a, A, B, F, G, R> {
        parents: &'a [Option<usize>],
        children: &'a [Vec<usize>],
        marked: &'a [bool],
        a: &'a [OnceLock<A>],
        b: &'a [OnceLock<B>],
        pending: &'a [AtomicU8],
        f_done: &'a AtomicUsize,
        f: &'a F,
        g: &'a G,
        run_all: &'a R,
    }
    impl<'a, A, B, F, G, R> Job<'a, A, B, F, G, R>
    where
        A: Send + Sync,
        B: Send + Sync,
        F: Fn(usize, Option<&A>) -> A + Sync,
        G: Fn(usize, &A, Option<&B>) -> B + Sync,
        R: Fn() + Sync,
    {
        fn run_f<'s>(&'s self, scope: &rayon::Scope<'s>, k: usize)
        where
            'a: 's,
        {
            let parent = self.parents[k].map(|p| self.a[p].get().expect("parent done"));
            let _ = self.a[k].set((self.f)(k, parent));
            for &c in &self.children[k] {
                scope.spawn(move |s| self.run_f(s, c));
            }
            if self.f_done.fetch_add(1, Ordering::AcqRel) + 1 == self.a.len() {
                scope.spawn(move |_| (self.run_all)());
            }
            self.ready(scope, k);
        }
        fn ready<'s>(&'s self, scope: &rayon::Scope<'s>, k: usize)
        where
            'a: 's,
        {
            if self.marked[k] && self.pending[k].fetch_sub(1, Ordering::AcqRel) == 1 {
                scope.spawn(move |s| self.run_g(s, k));
            }
        }
        fn run_g<'s>(&'s self, scope: &rayon::Scope<'s>, k: usize)
        where
            'a: 's,
        {
            let own = self.a[k].get().expect("f done");
            let parent = self.parents[k].map(|p| self.b[p].get().expect("parent's g done"));
            let _ = self.b[k].set((self.g)(k, own, parent));
            for &c in &self.children[k] {
                self.ready(scope, c);
            }
        }
    }
    let job = Job {
        parents,
        children: &children,
        marked,
        a: &a,
        b: &b,
        pending: &pending,
        f_done: &f_done,
        f: &f,
        g: &g,
        run_all: &run_all,
    };
    rayon::scope(|s| {
        if n == 0 {
            run_all();
        }
        for k in (0..n).filter(|&k| parents[k].is_none()) {
            let job = &job;
            s.spawn(move |s| job.run_f(s, k));
        }
    });
    let c = c.into_inner().expect("run once every f is done");
    let a = a
        .into_iter()
        .map(|r| r.into_inner().expect("every node is reached from a root"))
        .collect();
    let b = b.into_iter().map(OnceLock::into_inner).collect();
    (a, b, c)
}

/// Lateral repair passes after the tree (see [`strategy::repaired`]).
pub const REPAIR_PASSES: usize = 3;

/// The tree values of a forest of targets (`parents` by index): each solved from its
/// parent's answer, as soon as that is done, in parallel (half of them mirrored, with
/// `sym`).
pub(crate) fn solve_forest(
    ctx: &Context,
    targets: &[[f64; 2]],
    regions: &[Option<Region>],
    parents: &[Option<usize>],
    sym: Option<Symmetry>,
    tick: &(dyn Fn() + Sync),
) -> Vec<Option<Answer>> {
    over_tree_mirrored(
        parents,
        sym,
        |k, parent: Option<&Option<Answer>>| tree_value(ctx, targets, regions, parents, k, parent),
        tick,
    )
}

/// The tree value of node `k` of a forest: solved from its parent's (`parent`).
pub(crate) fn tree_value(
    ctx: &Context,
    targets: &[[f64; 2]],
    regions: &[Option<Region>],
    parents: &[Option<usize>],
    k: usize,
    parent: Option<&Option<Answer>>,
) -> Option<Answer> {
    let region = regions[k]?;
    let parent = parents[k]
        .zip(parent.and_then(Option::as_ref))
        .map(|(p, a)| Parent {
            target: targets[p],
            answer: a,
        });
    Some(strategy::solve_target(ctx, targets[k], region, parent))
}

/// The repair of `own` at `node` from its neighbours of every region (`answer_of` gives a
/// neighbour's answer in the previous pass); `None` when nothing improved.
pub(crate) fn repair_at<'a>(
    ctx: &Context,
    lattice: &Lattice,
    node: Node,
    own: &Answer,
    answer_of: impl Fn(Node) -> Option<&'a Answer>,
) -> Option<Answer> {
    let nbs: Vec<strategy::Neighbour> = lattice
        .neighbours(node)
        .filter_map(|c| {
            Some(strategy::Neighbour {
                target: lattice.target(c),
                answer: answer_of(c)?,
            })
        })
        .collect();
    strategy::repaired(ctx, lattice.target(node), own, &nbs)
}

/// One Jacobi pass of the lateral repair over the grid: every node reads the previous
/// pass only. Only `dirty` nodes (whose neighbours changed in the previous pass, or all
/// in the first) are looked at: the others would find the same offers as before. Returns
/// the nodes that changed and their new answers (with `sym`, the solved ones' mirrored
/// at their mirror nodes).
fn repair_pass(
    lattice: &Lattice,
    answers: &[Option<Answer>],
    dirty: &[bool],
    ctx: &Context,
    sym: Option<Symmetry>,
    progress: &dyn Progress,
) -> Vec<(usize, Answer)> {
    let solved: Vec<(usize, Answer)> = (0..answers.len())
        .into_par_iter()
        .filter(|&k| dirty[k] && computed(sym, k))
        .filter_map(|k| {
            progress.tick();
            let own = answers[k].as_ref()?;
            repair_at(ctx, lattice, lattice.node(k), own, |c| {
                answers[lattice.index(c)?].as_ref()
            })
            .map(|a| (k, a))
        })
        .collect();
    with_mirrors(sym, solved)
}

/// Classifies and solves the `n × n` grid over the map's box (see the module docs),
/// reporting the phases [`Phase::Sweep`] (one tick per point) and [`Phase::Repair`].
pub fn sweep(map: &RegionMap, opts: &SweepOptions, progress: &dyn Progress) -> Sweep {
    let lattice = Lattice {
        n: opts.grid,
        extent: map.boundary.extent,
        start: map.boundary.start,
    };
    let n2 = opts.grid * opts.grid;
    let regions: Vec<Option<Region>> = (0..n2)
        .into_par_iter()
        .map(|k| map.classify(lattice.target(lattice.node(k)), opts.on_tol))
        .collect();
    let parents = parents(&lattice, &regions);
    let sym = Symmetry::of(&lattice, &regions, opts.mirror);
    let arm = map.boundary.arm;
    let ctx = Context {
        arm: &arm,
        start: lattice.start,
        map,
        opts: &opts.solver,
    };
    let targets: Vec<[f64; 2]> = (0..n2).map(|k| lattice.target(lattice.node(k))).collect();
    progress.phase(Phase::Sweep, Some(n2 as u64));
    let tick = || progress.tick();
    let mut answers = solve_forest(&ctx, &targets, &regions, &parents, sym, &tick);
    progress.done();
    let sheets = sheet::values(&ctx, &lattice, &regions, &answers, sym);
    let mut dirty = vec![true; n2];
    let mut tree_values = std::collections::BTreeMap::new();
    for _ in 0..REPAIR_PASSES {
        // One tick per node looked at (the solved ones, with `sym`).
        let looked_at = (0..n2).filter(|&k| dirty[k] && computed(sym, k));
        progress.phase(Phase::Repair, Some(looked_at.count() as u64));
        let updates = repair_pass(&lattice, &answers, &dirty, &ctx, sym, progress);
        progress.done();
        dirty = vec![false; n2];
        for (k, a) in updates {
            let old = answers[k].replace(a).expect("only answers are repaired");
            tree_values.entry(k).or_insert(old);
            for c in lattice.neighbours(lattice.node(k)) {
                dirty[lattice.index(c).expect("inside")] = true;
            }
        }
    }
    let mut from_sheets = std::collections::BTreeSet::new();
    for (k, v) in sheets.iter().enumerate() {
        let Some(v) = v else { continue };
        let Some(a) = answers[k].as_ref().and_then(|a| sheet::offered(a, v)) else {
            continue;
        };
        let old = answers[k].replace(a).expect("only answers are offered to");
        tree_values.entry(k).or_insert(old);
        from_sheets.insert(k);
    }
    for a in answers.iter_mut().flatten().chain(tree_values.values_mut()) {
        a.forget_linearizations();
    }
    let points = answers
        .into_iter()
        .enumerate()
        .map(|(k, answer)| GridPoint {
            phi: lattice.target(lattice.node(k)),
            region: regions[k],
            answer,
            optimal: None,
        })
        .collect();
    Sweep {
        lattice,
        points,
        tree_values,
        from_sheets,
        mirrored: sym.is_some(),
    }
}

/// Counts over an analysed grid (`sweep --optimal`), of the solved targets other than the
/// start.
#[derive(Debug, Clone, PartialEq)]
pub struct OptimalSummary {
    /// Solved targets (T > 0).
    pub solved: usize,
    /// Certificates of the three-switch answers: extremal, not extremal, singular.
    pub pmp: [usize; 3],
    /// Points with a certified optimum (extremal or singular).
    pub certified: usize,
    /// Of those, with a singular arc.
    pub with_arc: usize,
    /// Of those, relays approximating a singular arc of order 2 (not computed), and how
    /// many of these run up to T ([`crate::optimal::Optimum::approximates_order_two_arc`]).
    pub order_two_relays: [usize; 2],
    /// Remaining violations where the search ended short of an extremal.
    pub short: Vec<f64>,
    /// Those points by why the search ended short.
    pub short_reasons: std::collections::BTreeMap<crate::status::ShortReason, usize>,
    /// The largest gap `T/T_opt − 1` and where.
    pub worst_gap: Option<(f64, [f64; 2])>,
    /// The optima found by their second-order verdict (every verdict, 0 included).
    pub second_order: std::collections::BTreeMap<crate::status::SecondOrderStatus, usize>,
    /// Targets without a three-switch solution (not counted above), of them those with an
    /// optimum (continued along the chain, or from a mode stopped on a constraint), and of
    /// these the certified ones.
    pub unsolved: [usize; 3],
}

impl Sweep {
    /// How many points have each status.
    pub fn status_counts(&self) -> std::collections::BTreeMap<PointStatus, usize> {
        let mut counts = std::collections::BTreeMap::new();
        for p in &self.points {
            *counts.entry(p.status()).or_default() += 1;
        }
        counts
    }

    /// Counts of certificates and optima over an analysed grid.
    pub fn optimal_summary(&self) -> OptimalSummary {
        use crate::status::PmpStatus;
        let solved: Vec<&GridPoint> = self
            .points
            .iter()
            .filter(|p| p.t_three_switch().is_some_and(|t| t > 0.0))
            .collect();
        let mut s = OptimalSummary {
            solved: solved.len(),
            pmp: [0; 3],
            certified: 0,
            with_arc: 0,
            order_two_relays: [0; 2],
            short: Vec::new(),
            short_reasons: Default::default(),
            worst_gap: None,
            second_order: crate::status::SecondOrderStatus::ALL
                .iter()
                .map(|&v| (v, 0))
                .collect(),
            unsolved: [0; 3],
        };
        for p in &self.points {
            if p.answer.as_ref().is_none_or(|a| a.best().is_some()) {
                continue;
            }
            let o = p.optimal.as_ref().and_then(|a| a.optimum.as_ref().ok());
            s.unsolved[0] += 1;
            s.unsolved[1] += usize::from(o.is_some());
            s.unsolved[2] += usize::from(o.is_some_and(|o| o.certificate.status.is_certified()));
        }
        for p in &solved {
            let Some(a) = p.optimal.as_ref() else {
                continue;
            };
            if let Some(c) = &a.pmp {
                s.pmp[match c.status {
                    PmpStatus::Extremal => 0,
                    PmpStatus::NotExtremal => 1,
                    PmpStatus::Singular => 2,
                }] += 1;
            }
            if let Ok(o) = &a.optimum {
                *s.second_order.entry(o.second_order.status).or_default() += 1;
                if o.certificate.status.is_certified() {
                    s.certified += 1;
                    s.with_arc += usize::from(o.singular.is_some());
                    if o.approximates_order_two_arc() {
                        s.order_two_relays[0] += 1;
                        s.order_two_relays[1] +=
                            usize::from(o.bunch.as_ref().is_some_and(|b| b.up_to_t));
                    }
                } else {
                    s.short.push(o.certificate.max_violation);
                    if let Some(r) = o.short {
                        *s.short_reasons.entry(r).or_default() += 1;
                    }
                }
            }
            if let Some(g) = p.t_three_switch().and_then(|t| a.gap(t))
                && s.worst_gap.is_none_or(|(w, _)| g > w)
            {
                s.worst_gap = Some((g, p.phi));
            }
        }
        s.short.sort_by(f64::total_cmp);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Depth-sum values computed in order, for checking the schedules.
    fn sequential(parents: &[Option<usize>], marked: &[bool]) -> (Vec<u64>, Vec<Option<u64>>) {
        let n = parents.len();
        let (mut a, mut b) = (vec![0u64; n], vec![None; n]);
        // Parents come first in index order in these forests.
        for k in 0..n {
            a[k] = (k as u64).wrapping_add(parents[k].map_or(0, |p| a[p].wrapping_mul(2)));
            if marked[k] {
                b[k] = Some(
                    a[k].wrapping_mul(3)
                        .wrapping_add(parents[k].map_or(1, |p| b[p].expect("closed"))),
                );
            }
        }
        (a, b)
    }

    #[test]
    fn both_computations_over_a_forest_give_the_sequential_values() {
        let mut x: u64 = 12345;
        let mut next = |m: usize| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 33) as usize % m
        };
        for n in [1, 2, 7, 40, 300] {
            let parents: Vec<Option<usize>> = (0..n)
                .map(|k| (k > 0 && next(5) > 0).then(|| next(k)))
                .collect();
            // Marked: closed under parents (a node is marked only with its parent).
            let mut marked = vec![false; n];
            for k in 0..n {
                marked[k] = next(3) > 0 && parents[k].is_none_or(|p| marked[p]);
            }
            let (a, b, total) = over_tree_then(
                &parents,
                &marked,
                |k, p: Option<&u64>| (k as u64).wrapping_add(p.map_or(0, |v| v.wrapping_mul(2))),
                |_, own: &u64, p: Option<&u64>| {
                    own.wrapping_mul(3).wrapping_add(p.copied().unwrap_or(1))
                },
                |all: &[&u64]| all.iter().fold(0u64, |s, v| s.wrapping_add(**v)),
            );
            let (sa, sb) = sequential(&parents, &marked);
            assert_eq!(a, sa, "n = {n}");
            assert_eq!(b, sb, "n = {n}");
            assert_eq!(total, sa.iter().fold(0u64, |s, v| s.wrapping_add(*v)));
        }
    }
}
