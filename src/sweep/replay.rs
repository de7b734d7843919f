//! Some targets solved exactly as the sweep solves them: a sweep over just the nodes
//! their answers depend on. A node's final answer depends on the tree values (each solved
//! from its parent's) of the nodes within [`super::REPAIR_PASSES`] steps of
//! it, through the repair passes; so the replay classifies those nodes, follows their
//! chains of parents, solves the chains in parallel (each node after its parent), then
//! runs the repair passes on the shrinking windows. The tree values are kept: the
//! optimal sweep's tree analyses run on them.

use std::collections::{BTreeSet, HashMap};

use rayon::prelude::*;

use super::sheet::{self, Toward};
use super::{
    Lattice, Node, REPAIR_PASSES, Search, over_tree, over_tree_then, repair_at, tree_search,
    tree_value,
};
use crate::model::Endpoints;
use crate::modes::Region;
use crate::optimal::OptimumOptions;
use crate::region::RegionMap;
use crate::three_switch::Answer;
use crate::three_switch::strategy::{self, Context, Parent};

/// The sweep's computation, replayed for a few nodes.
pub struct Replay<'a> {
    lattice: Lattice,
    map: &'a RegionMap,
    ctx: Context<'a>,
    on_tol: f64,
    in_grid: bool,
    regions: HashMap<Node, Option<Region>>,
    finals: HashMap<Node, Option<Answer>>,
    trees: HashMap<Node, Option<Answer>>,
    analyses: HashMap<Node, Option<Search>>,
    towards: HashMap<Node, Option<Toward>>,
    sheets: HashMap<Node, Option<sheet::Value>>,
    limit: Option<f64>,
}

impl<'a> Replay<'a> {
    /// A replay of the sweep over `lattice` with `map`; with `in_grid`, only the grid's
    /// nodes exist (as in the sweep), otherwise the lattice is unbounded (for targets
    /// outside the box).
    pub fn new(
        lattice: Lattice,
        map: &'a RegionMap,
        ctx: Context<'a>,
        on_tol: f64,
        in_grid: bool,
    ) -> Self {
        Self {
            lattice,
            map,
            ctx,
            on_tol,
            in_grid,
            regions: HashMap::new(),
            finals: HashMap::new(),
            trees: HashMap::new(),
            analyses: HashMap::new(),
            towards: HashMap::new(),
            sheets: HashMap::new(),
            limit: None,
        }
    }

    /// Declares `map` traced over the box of half-width `limit` only (a local map): the
    /// sheet chains stay inside it (`sheet::candidates`; checked in debug builds).
    pub fn with_limit(mut self, limit: f64) -> Self {
        self.limit = Some(limit);
        self
    }

    /// The region of a node (`None`: not a node of the grid), classified once.
    pub fn region(&mut self, n: Node) -> Option<Region> {
        if self.in_grid && !self.lattice.contains(n) {
            return None;
        }
        let (map, lattice, on_tol) = (self.map, self.lattice, self.on_tol);
        *self
            .regions
            .entry(n)
            .or_insert_with(|| map.classify(lattice.target(n), on_tol))
    }

    /// The parent of a node in its region.
    pub fn parent(&mut self, n: Node) -> Option<Node> {
        let region = self.region(n)?;
        let lattice = self.lattice;
        let mut candidates = Vec::new();
        for c in lattice.neighbours(n) {
            candidates.push((c, self.region(c)));
        }
        let lookup = |c: Node| candidates.iter().find(|x| x.0 == c).and_then(|x| x.1);
        self.lattice.parent(n, region, lookup)
    }

    /// The classified nodes among `nodes` and their chains of parents, each node once,
    /// with the index of each one's parent among them: a forest for [`over_tree`].
    fn forest(&mut self, nodes: &[Node]) -> (Vec<Node>, Vec<Option<usize>>) {
        let mut order: Vec<Node> = Vec::new();
        let mut index: HashMap<Node, usize> = HashMap::new();
        let mut stack: Vec<Node> = nodes.to_vec();
        while let Some(c) = stack.pop() {
            if index.contains_key(&c) || self.region(c).is_none() {
                continue;
            }
            index.insert(c, order.len());
            order.push(c);
            if let Some(p) = self.parent(c) {
                stack.push(p);
            }
        }
        let parents = order
            .iter()
            .map(|&c| self.parent(c).map(|p| index[&p]))
            .collect();
        (order, parents)
    }

    /// The anchor of a target between nodes (see [`Lattice::anchor`]).
    pub fn anchor(&mut self, target: [f64; 2], region: Region) -> Option<Node> {
        // Classify the nodes around the target first; the lattice rule reads them.
        let mut known = HashMap::new();
        if let Some(u) = self.lattice.scaled(target) {
            let lattice = self.lattice;
            for a in lattice.near(u[0]) {
                for b in lattice.near(u[1]) {
                    let c = Node { a, b };
                    known.insert(c, self.region(c));
                }
            }
        }
        self.lattice
            .anchor(target, region, |c| known.get(&c).copied().flatten())
    }

    /// The repair windows of `todo`: `levels[i]`, the classified nodes whose answer after
    /// `i` repair passes is needed (within `REPAIR_PASSES − i` steps of one of `todo`).
    fn levels(&mut self, todo: &[Node]) -> Vec<BTreeSet<Node>> {
        let r = REPAIR_PASSES as i64;
        let window = |n: Node, radius: i64| {
            (-radius..=radius).flat_map(move |i| {
                (-radius..=radius).map(move |j| Node {
                    a: n.a + 2 * i,
                    b: n.b + 2 * j,
                })
            })
        };
        (0..=r)
            .map(|i| {
                todo.iter()
                    .flat_map(|&n| window(n, r - i))
                    .filter(|&c| self.region(c).is_some())
                    .collect()
            })
            .collect()
    }

    /// Computes the final answers of `nodes` (and everything they depend on).
    pub fn prepare(&mut self, nodes: &[Node]) {
        self.prepare_with(nodes, None);
    }

    /// [`Self::prepare`], and with `analyse = (wanted, opts)` the tree analyses of the
    /// nodes of `wanted`'s chains among those it solves (see [`Self::tree_analyses`]),
    /// each as soon as its tree value and its parent's analysis are done: the chain of
    /// analyses runs while the other chains are solved.
    pub fn prepare_with(&mut self, nodes: &[Node], analyse: Option<(&[Node], &OptimumOptions)>) {
        let todo: Vec<Node> = nodes
            .iter()
            .copied()
            .filter(|n| !self.finals.contains_key(n))
            .collect();
        if todo.is_empty() {
            return;
        }
        let levels = self.levels(&todo);
        // The chains of the level-0 nodes.
        let seeds: Vec<Node> = levels[0].iter().copied().collect();
        let (order, parents) = self.forest(&seeds);
        // The analysed nodes: `wanted`'s chains (closed under parents).
        let marked: Vec<bool> = match analyse {
            Some((wanted, _)) => {
                let chains: BTreeSet<Node> = self.forest(wanted).0.into_iter().collect();
                order.iter().map(|c| chains.contains(c)).collect()
            }
            None => vec![false; order.len()],
        };
        let regions: Vec<Option<Region>> = order.iter().map(|&c| self.region(c)).collect();
        let (lattice, ctx, arm) = (self.lattice, &self.ctx, *self.ctx.arm);
        let targets: Vec<[f64; 2]> = order.iter().map(|&c| lattice.target(c)).collect();
        let (tree, analysed, finals) = over_tree_then(
            &parents,
            &marked,
            |k, parent: Option<&Option<Answer>>| {
                tree_value(ctx, &targets, &regions, &parents, k, parent)
            },
            |k, own: &Option<Answer>, parent: Option<&Option<Search>>| {
                let opts = analyse.expect("marked nodes only with `analyse`").1;
                let e = Endpoints {
                    start: lattice.start,
                    target: targets[k],
                };
                tree_search(
                    &arm,
                    &e,
                    own.as_ref(),
                    parent.and_then(Option::as_ref),
                    opts,
                )
            },
            |tree: &[&Option<Answer>]| {
                let tree = order.iter().copied().zip(tree.iter().map(|a| (*a).clone()));
                repair_levels(ctx, &lattice, &levels, tree.collect())
            },
        );
        for (n, a) in order.iter().zip(analysed) {
            if let Some(a) = a {
                self.analyses.entry(*n).or_insert(a);
            }
        }
        for (n, a) in order.iter().zip(tree) {
            self.trees.entry(*n).or_insert(a);
        }
        for n in todo {
            let mut a = finals.get(&n).cloned().flatten();
            if a.is_some()
                && let Some(v) = self.sheet_value(n)
                && let Some(o) = a.as_ref().and_then(|own| sheet::offered(own, &v))
            {
                a = Some(o);
            }
            self.finals.insert(n, a);
        }
    }

    /// The optimal sweep's tree analyses (each of the node's tree value, from its
    /// parent's analysis, see [`super::analyse_sweep`]) of `nodes` and of every node on
    /// their chains, the chains in parallel, compacted.
    pub fn tree_analyses(
        &mut self,
        nodes: &[Node],
        opts: &OptimumOptions,
    ) -> HashMap<Node, Option<Search>> {
        let (order, parents) = self.forest(nodes);
        if order.iter().all(|c| self.analyses.contains_key(c)) {
            return order
                .into_iter()
                .map(|c| (c, self.analyses[&c].clone()))
                .collect();
        }
        let answers: Vec<Option<Answer>> = order.iter().map(|&c| self.tree_value(c)).collect();
        let (lattice, arm) = (self.lattice, *self.ctx.arm);
        let tree = over_tree(
            &parents,
            |k, parent: Option<&Option<Search>>| {
                let e = Endpoints {
                    start: lattice.start,
                    target: lattice.target(order[k]),
                };
                let parent = parent.and_then(Option::as_ref);
                tree_search(&arm, &e, answers[k].as_ref(), parent, opts)
            },
            &|| {},
        );
        order.into_iter().zip(tree).collect()
    }

    /// A node's tree value: its answer solved from its parent's, before the repair.
    pub fn tree_value(&mut self, n: Node) -> Option<Answer> {
        self.ensure_trees(&[n]);
        self.trees.get(&n).cloned().flatten()
    }

    /// The tree values of `nodes` (and of their chains), without the repair.
    fn ensure_trees(&mut self, nodes: &[Node]) {
        let missing: Vec<Node> = nodes
            .iter()
            .copied()
            .filter(|n| !self.trees.contains_key(n))
            .collect();
        if missing.is_empty() {
            return;
        }
        let (order, parents) = self.forest(&missing);
        let regions: Vec<Option<Region>> = order.iter().map(|&c| self.region(c)).collect();
        let (lattice, ctx) = (self.lattice, &self.ctx);
        let targets: Vec<[f64; 2]> = order.iter().map(|&c| lattice.target(c)).collect();
        let tree = over_tree(
            &parents,
            |k, parent: Option<&Option<Answer>>| {
                tree_value(ctx, &targets, &regions, &parents, k, parent)
            },
            &|| {},
        );
        for (n, a) in order.iter().zip(tree) {
            self.trees.entry(*n).or_insert(a);
        }
    }

    /// The nearest bounding branch point of a node (see [`sheet::toward`]).
    fn toward(&mut self, n: Node) -> Option<Toward> {
        if let Some(t) = self.towards.get(&n) {
            return *t;
        }
        let region = self.region(n);
        let target = self.lattice.target(n);
        debug_assert!(
            region.is_none()
                || self
                    .limit
                    .is_none_or(|lim| strategy::seed_box(self.lattice.start, target) <= lim),
            "a sheet chain left the local box at {target:?}"
        );
        let t = region.and_then(|r| sheet::toward(self.map, r, target));
        self.towards.insert(n, t);
        t
    }

    /// A node's link in its sheet chain ([`sheet::link`]).
    fn sheet_link(&mut self, n: Node) -> Option<sheet::Link> {
        let lattice = self.lattice;
        let mut known: HashMap<Node, (Option<Region>, Option<Toward>)> = HashMap::new();
        for c in std::iter::once(n).chain(sheet::candidates(&lattice, n)) {
            let r = self.region(c);
            let t = if r.is_some() { self.toward(c) } else { None };
            known.insert(c, (r, t));
        }
        sheet::link(
            &lattice,
            self.map,
            n,
            |c| known.get(&c).and_then(|x| x.0),
            |c| known.get(&c).and_then(|x| x.1),
        )
    }

    /// A node's sheet value, along its chain to the root as the sweep computes it.
    fn sheet_value(&mut self, node: Node) -> Option<sheet::Value> {
        let mut chain: Vec<(Node, sheet::Link)> = Vec::new();
        let mut c = node;
        while !self.sheets.contains_key(&c) {
            let Some(l) = self.sheet_link(c) else {
                self.sheets.insert(c, None);
                break;
            };
            chain.push((c, l));
            match l {
                sheet::Link::Parent(p) => c = p,
                sheet::Link::Root { .. } => break,
            }
        }
        if let Some((
            _,
            sheet::Link::Root {
                across: Some(x), ..
            },
        )) = chain.last()
        {
            self.ensure_trees(&[*x]);
        }
        for (c, l) in chain.into_iter().rev() {
            let region = self.region(c)?;
            let target = self.lattice.target(c);
            let lattice = self.lattice;
            let (parent, across) = match l {
                sheet::Link::Parent(p) => {
                    let pv = self.sheets.get(&p).and_then(Option::as_ref);
                    (pv.map(|v| (lattice.target(p), v)), None)
                }
                sheet::Link::Root { across, .. } => {
                    let a = across
                        .and_then(|x| Some((lattice.target(x), self.trees.get(&x)?.as_ref()?)));
                    (None, a)
                }
            };
            let v = sheet::value(&self.ctx, region, target, &l, parent, across);
            self.sheets.insert(c, v);
        }
        self.sheets.get(&node).cloned().flatten()
    }

    /// The sweep's final answer at a node.
    pub fn answer(&mut self, n: Node) -> Option<Answer> {
        self.prepare(&[n]);
        self.finals.get(&n).cloned().flatten()
    }

    /// The answer at a target that is not a node: solved from its anchor's final answer.
    pub fn leaf(&mut self, target: [f64; 2], region: Region) -> Answer {
        let anchor = self.anchor(target, region);
        let pa = anchor.and_then(|a| self.answer(a));
        let parent = anchor.zip(pa.as_ref()).map(|(a, ans)| Parent {
            target: self.lattice.target(a),
            answer: ans,
        });
        strategy::solve_target(&self.ctx, target, region, parent)
    }
}

/// The repair passes of the sweep over the shrinking windows `levels` (`levels[i]`: the
/// nodes whose answer after `i` passes is needed), from the tree values `tree`; the
/// answers after the last pass.
fn repair_levels(
    ctx: &Context,
    lattice: &Lattice,
    levels: &[BTreeSet<Node>],
    tree: HashMap<Node, Option<Answer>>,
) -> HashMap<Node, Option<Answer>> {
    let mut current = tree;
    for level in levels.iter().skip(1) {
        let next: Vec<(Node, Option<Answer>)> = level
            .par_iter()
            .map(|&n| {
                let own = current.get(&n).cloned().flatten();
                let a = own.map(|own| {
                    repair_at(ctx, lattice, n, &own, |c| current.get(&c)?.as_ref()).unwrap_or(own)
                });
                (n, a)
            })
            .collect();
        current = next.into_iter().collect();
    }
    current
}
