//! Sheet chains: the modes of the other kind carried *toward Φ0*, across the rays.
//!
//! The continuation tree runs along rays from the start, so a mode's solution sheet that
//! enters a region across one of its bounding branches of Φ0 is carried only as far as
//! the rays cross that branch (and [`super::REPAIR_PASSES`] steps beyond). A sheet chain
//! carries the two modes of the other kind with the region's α the other way: from each
//! node one grid step toward the nearest point of a bounding branch, down to a *root*
//! within [`ROOT_STEPS`] of the branch, where each mode starts from the degenerate
//! three-switch solution at that point and from the tree value of the neighbour across
//! the branch (whose region is of that kind, so the rays carry the mode there). A node's
//! chain reads nothing but its own chain and its root's tree value, so `solve` follows it
//! exactly as the sweep does (on a map traced over a box that holds the chain's seed
//! boxes). Each node's value is offered to its final answer, after the lateral repair.
//!
//! ```
//! use regionmap::{model::Arm, pipeline::{Problem, Silent}};
//! // At l = 0.5 the chains give answers of the other kind in two corners of the map.
//! let arm = Arm::paper().with_l(0.5).unwrap();
//! let problem = Problem::builder().arm(arm).grid(21).build().unwrap();
//! let ms = problem.sweep(&Silent).unwrap();
//! assert!(!ms.sweep.from_sheets.is_empty());
//! for &k in &ms.sweep.from_sheets {
//!     let p = &ms.sweep.points[k];
//!     let a = p.answer.as_ref().unwrap();
//!     assert_ne!(Some(a.best().unwrap().mode.kind), a.region.kind());
//!     // `solve` follows the same chain.
//!     assert_eq!(problem.solve(p.phi).unwrap().answer, *a);
//! }
//! ```

use rayon::prelude::*;

use super::{Lattice, Node};
use crate::modes::{Mode, OneSwitchMode, Region};
use crate::numerics::distance;
use crate::region::RegionMap;
use crate::three_switch::strategy::{self, Context};
use crate::three_switch::{Answer, ModeSolution, Seed};

/// Grid steps from its nearest branch point within which a node is the root of its chain.
pub const ROOT_STEPS: f64 = 1.5;

/// The least approach to Φ0 (grid steps) from a node to its parent in the chain: the
/// distance falls at every step, so chains end.
pub const DESCENT_STEPS: f64 = 0.3;

/// The point of a bounding branch nearest to a node (within the node's seed box).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Toward {
    /// The branch.
    pub branch: OneSwitchMode,
    /// The point's index along it.
    pub index: usize,
    /// Its distance from the node.
    pub dist: f64,
}

impl Toward {
    /// The point's target.
    fn phi(&self, map: &RegionMap) -> [f64; 2] {
        map.boundary.branch(self.branch).points[self.index].phi
    }
}

/// The point nearest to `target` of the branches bounding `region` (see
/// [`strategy::nearest_seed_point`]); the first of equal distance.
pub(crate) fn toward(map: &RegionMap, region: Region, target: [f64; 2]) -> Option<Toward> {
    let mut best: Option<(Toward, f64)> = None;
    for &bm in &map.polygon(region)?.between {
        let Some((index, d2)) = strategy::nearest_seed_point(map, bm, target) else {
            continue;
        };
        if best.is_none_or(|b| d2 < b.1) {
            let t = Toward {
                branch: bm,
                index,
                dist: d2.sqrt(),
            };
            best = Some((t, d2));
        }
    }
    best.map(|b| b.0)
}

/// Where a node's chain goes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Link {
    /// One step toward Φ0, to this node (of the same region).
    Parent(Node),
    /// The root: the branch point, and the neighbour across the branch (if any).
    Root {
        /// The nearest branch point.
        at: Toward,
        /// The neighbour nearest to it whose region has the chain's kind.
        across: Option<Node>,
    },
}

/// The link of `node` (`None`: no chain, at the start, off the regions or where no
/// neighbour is nearer to Φ0); ties go to the first in [`Lattice::neighbours`]' order.
/// Only [`candidates`] are looked at.
pub(crate) fn link(
    lattice: &Lattice,
    map: &RegionMap,
    node: Node,
    mut region_of: impl FnMut(Node) -> Option<Region>,
    mut toward_of: impl FnMut(Node) -> Option<Toward>,
) -> Option<Link> {
    let region = region_of(node)?;
    let kind = region.kind()?;
    let at = toward_of(node)?;
    let p = at.phi(map);
    let h = lattice.spacing();
    let near = candidates(lattice, node);
    let nearest = |cs: Vec<Node>| {
        cs.into_iter()
            .map(|c| (distance(lattice.target(c), p), c))
            .fold(None, |best: Option<(f64, Node)>, x| match best {
                Some(b) if b.0 <= x.0 => Some(b),
                _ => Some(x),
            })
            .map(|x| x.1)
    };
    if at.dist <= ROOT_STEPS * h {
        let across: Vec<Node> = near
            .into_iter()
            .filter(|&c| region_of(c).and_then(|r| r.kind()) == Some(kind.other()))
            .collect();
        return Some(Link::Root {
            at,
            across: nearest(across),
        });
    }
    let closer: Vec<Node> = near
        .into_iter()
        .filter(|&c| {
            region_of(c) == Some(region)
                && toward_of(c).is_some_and(|t| t.dist < at.dist - DESCENT_STEPS * h)
        })
        .collect();
    nearest(closer).map(Link::Parent)
}

/// The neighbours a node's link may go to: all of them where `solve` uses the whole
/// map for the node, else those no farther from the start (by ring), so that a chain
/// never leaves the local box of its first node.
pub(crate) fn candidates(lattice: &Lattice, node: Node) -> Vec<Node> {
    let whole = lattice.uses_whole_map(node);
    lattice
        .neighbours(node)
        .filter(|c| whole || c.ring() <= node.ring())
        .collect()
}

/// A node's chain value: per mode of [`strategy::sheet_modes`], the solution continued
/// from the branch point and the one continued from across it (`None`: not reached).
pub(crate) type Value = Vec<[Option<ModeSolution>; 2]>;

/// The chain value of a node of `region` at `target` from its link: `parent`, the
/// parent's value (with its target), or at a root `across`, the tree value of the node
/// across (with its target). `None` where no mode is reached (a parent without a value
/// reaches none).
pub(crate) fn value(
    ctx: &Context,
    region: Region,
    target: [f64; 2],
    link: &Link,
    parent: Option<([f64; 2], &Value)>,
    across: Option<([f64; 2], &Answer)>,
) -> Option<Value> {
    if matches!(link, Link::Parent(_)) && parent.is_none() {
        return None;
    }
    let modes = strategy::sheet_modes(region);
    let seeds = |m: usize, mode: Mode| -> [Option<Seed>; 2] {
        match link {
            Link::Parent(_) => {
                let (t, v) = parent.expect("checked above");
                let from = |i: usize| v.get(m)?[i].as_ref().map(|s| Seed::from_solution(t, s));
                [from(0), from(1)]
            }
            Link::Root { at, .. } => {
                let p = &ctx.map.boundary.branch(at.branch).points[at.index];
                let from_across =
                    across.and_then(|(t, a)| a.solution(mode).map(|s| Seed::from_solution(t, s)));
                [
                    Some(strategy::boundary_seed(mode, at.branch, p)),
                    from_across,
                ]
            }
        }
    };
    let v: Value = modes
        .iter()
        .enumerate()
        .map(|(m, &mode)| {
            let [a, b] = seeds(m, mode);
            let step = |s: Option<Seed>| strategy::sheet_step(ctx, target, mode, s?);
            let (a, b) = rayon::join(|| step(a), || step(b));
            [a, b]
        })
        .collect();
    v.iter()
        .any(|pair| pair.iter().any(Option::is_some))
        .then_some(v)
}

/// The chain values of every node of a grid (`targets`, `regions` by index; `tree`: the
/// tree values), in parallel, each after its parent.
pub(crate) fn values(
    ctx: &Context,
    lattice: &Lattice,
    regions: &[Option<Region>],
    tree: &[Option<Answer>],
    sym: Option<super::mirror::Symmetry>,
) -> Vec<Option<Value>> {
    let map = ctx.map;
    let n2 = regions.len();
    let towards: Vec<Option<Toward>> = (0..n2)
        .into_par_iter()
        .map(|k| toward(map, regions[k]?, lattice.target(lattice.node(k))))
        .collect();
    let at = |c: Node| lattice.index(c);
    let links: Vec<Option<Link>> = (0..n2)
        .into_par_iter()
        .map(|k| {
            link(
                lattice,
                map,
                lattice.node(k),
                |c| regions[at(c)?],
                |c| towards[at(c)?],
            )
        })
        .collect();
    let parents: Vec<Option<usize>> = links
        .iter()
        .map(|l| match l {
            Some(Link::Parent(c)) => at(*c),
            _ => None,
        })
        .collect();
    super::mirror::over_tree_mirrored(
        &parents,
        sym,
        |k, parent: Option<&Option<Value>>| {
            let link = links[k].as_ref()?;
            let target = lattice.target(lattice.node(k));
            let (parent, across) = match *link {
                Link::Parent(c) => (
                    parent
                        .and_then(Option::as_ref)
                        .map(|v| (lattice.target(c), v)),
                    None,
                ),
                Link::Root { across, .. } => {
                    let a = across.and_then(|c| Some((lattice.target(c), tree[at(c)?].as_ref()?)));
                    (None, a)
                }
            };
            value(ctx, regions[k]?, target, link, parent, across)
        },
        &|| {},
    )
}

/// `answer` with each of `value`'s solutions that is faster than its mode's (by more
/// than 1e-9) in its place; `None` where none is.
pub(crate) fn offered(answer: &Answer, value: &Value) -> Option<Answer> {
    let mut out = answer.clone();
    let mut changed = false;
    for s in value.iter().flatten().flatten() {
        let Some(c) = out.candidates.iter_mut().find(|c| c.mode == s.mode) else {
            continue;
        };
        let own = c
            .outcome
            .as_ref()
            .map_or(f64::INFINITY, |x| x.times.t_final);
        if s.times.t_final < own - 1e-9 {
            c.outcome = Ok(s.clone());
            changed = true;
        }
    }
    changed.then(|| {
        out.recompute_best();
        out
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boundary::TraceOptions;
    use crate::model::Arm;

    /// Every link approaches Φ0 by [`DESCENT_STEPS`] within the node's region (so chains
    /// end), a local node's link stays on its ring or inside it (so `solve`'s box holds
    /// the chain), and a root lies within [`ROOT_STEPS`] of its branch, across from a
    /// region of the other kind.
    #[test]
    fn links_approach_phi0_and_stay_in_the_local_box() {
        let arm = Arm::paper().with_l(0.5).unwrap();
        let opts = TraceOptions::default();
        let map = RegionMap::trace(&arm, [0.0, 0.0], &opts).unwrap();
        let lattice = Lattice {
            n: 41,
            extent: opts.extent,
            start: [0.0, 0.0],
        };
        let h = lattice.spacing();
        let region_of = |c: Node| {
            lattice
                .index(c)
                .and_then(|_| map.classify(lattice.target(c), 1e-9))
        };
        let toward_of = |c: Node| toward(&map, region_of(c)?, lattice.target(c));
        let (mut parents, mut roots, mut local) = (0, 0, 0);
        for k in 0..41 * 41 {
            let node = lattice.node(k);
            match link(&lattice, &map, node, region_of, toward_of) {
                Some(Link::Parent(c)) => {
                    parents += 1;
                    assert_eq!(region_of(c), region_of(node));
                    let (dc, dk) = (toward_of(c).unwrap().dist, toward_of(node).unwrap().dist);
                    assert!(dc < dk - DESCENT_STEPS * h, "{node:?} -> {c:?}");
                    if !lattice.uses_whole_map(node) {
                        local += 1;
                        assert!(c.ring() <= node.ring(), "{node:?} -> {c:?}");
                    }
                }
                Some(Link::Root { at, across }) => {
                    roots += 1;
                    assert!(at.dist <= ROOT_STEPS * h);
                    if let Some(c) = across {
                        let kind = region_of(node).unwrap().kind().unwrap();
                        assert_eq!(region_of(c).unwrap().kind(), Some(kind.other()));
                    }
                }
                None => {}
            }
        }
        assert!(
            parents > 500 && roots > 50 && local > 100,
            "{parents} {roots} {local}"
        );
    }
}
