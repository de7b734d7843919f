//! The lattice of targets and its continuation tree.
//!
//! A grid of `n × n` targets over the box `start + [−E, E]²` is the lattice of points
//! `start + (E·a/d, E·b/d)`, `d = n − 1`, for integers `a, b` of the parity of `d` with
//! `|a|, |b| ≤ d` (node `(i, j)` of the grid has `a = 2i − d`, `b = 2j − d`). The offsets
//! `E·(a/d)` are exactly antisymmetric (`a → −a` flips the sign bit only), the centre of an
//! odd grid is exactly the start, and the edge is exactly `±E`.
//!
//! Every node has at most one *parent*: an inward neighbour (Chebyshev ring one smaller),
//! the one nearest to the straight line from the start through the node (exact integer
//! geometry; ties go to the node's region, then to edge neighbours, then to a fixed order). A
//! node's answer depends only on the chain of its parents back to a root (a node without
//! one), so one target can be solved exactly as the sweep solves it by walking that chain.

use crate::modes::Region;

/// A lattice node by its doubled offset from the start: the target is
/// `start + (E·a/d, E·b/d)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Node {
    /// Doubled offset in φ1.
    pub a: i64,
    /// Doubled offset in φ2.
    pub b: i64,
}

impl Node {
    /// The Chebyshev ring `max(|a|, |b|)` (even for odd grids, odd for even grids).
    pub fn ring(self) -> i64 {
        self.a.abs().max(self.b.abs())
    }

    /// `1` or `−1`, the sign of the first nonzero offset (`1` at the start): the central
    /// symmetry `(a, b) → (−a, −b)` flips it (as [`crate::model::Endpoints::orientation`]).
    pub fn orientation(self) -> i64 {
        if self.a > 0 || (self.a == 0 && self.b >= 0) {
            1
        } else {
            -1
        }
    }
}

/// The steps to the eight neighbours.
const STEPS: [(i64, i64); 8] = [
    (2, 0),
    (0, 2),
    (-2, 0),
    (0, -2),
    (2, 2),
    (-2, 2),
    (-2, -2),
    (2, -2),
];

/// The lattice of an `n × n` grid over `start + [−E, E]²`, extended beyond the box with
/// the same spacing (for targets outside it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lattice {
    /// Points per axis (at least 2).
    pub n: usize,
    /// Half-width E of the box.
    pub extent: f64,
    /// The start, the centre of the box.
    pub start: [f64; 2],
}

impl Lattice {
    /// `d = n − 1`.
    pub fn d(&self) -> i64 {
        self.n as i64 - 1
    }

    /// Half-width of the box around the start that `solve` traces Φ0 over for `target`
    /// (the window of the repair passes and its boundary seeds, see
    /// `Problem::local_extent`): [`crate::three_switch::strategy::seed_reach`] of the
    /// target's Chebyshev distance from the start plus `REPAIR_PASSES + 1` steps.
    pub fn local_reach(&self, target: [f64; 2]) -> f64 {
        let s = self.start;
        let reach = (target[0] - s[0]).abs().max((target[1] - s[1]).abs());
        let halo = (super::REPAIR_PASSES + 1) as f64 * self.spacing();
        crate::three_switch::strategy::seed_reach(reach + halo)
    }

    /// Whether `solve` uses the whole map for `node`: a node of the grid whose local box
    /// ([`Self::local_reach`]) is not smaller than the grid's box (beyond the grid,
    /// `solve` always traces a local box).
    pub fn uses_whole_map(&self, node: Node) -> bool {
        self.contains(node) && self.local_reach(self.target(node)) >= self.extent
    }

    /// The spacing `2E / d` of neighbouring nodes.
    pub fn spacing(&self) -> f64 {
        2.0 * self.extent / self.d() as f64
    }

    /// The offset `E·(a/d)` of a doubled coordinate.
    pub fn offset(&self, a: i64) -> f64 {
        self.extent * (a as f64 / self.d() as f64)
    }

    /// The target of `node`, absolute angles.
    pub fn target(&self, node: Node) -> [f64; 2] {
        [
            self.start[0] + self.offset(node.a),
            self.start[1] + self.offset(node.b),
        ]
    }

    /// Grid coordinate `k` (0 ≤ k < n) along one axis, relative to the start.
    pub fn coord(&self, k: usize) -> f64 {
        self.offset(2 * k as i64 - self.d())
    }

    /// True when `node` is a point of the grid (inside the box).
    pub fn contains(&self, node: Node) -> bool {
        let d = self.d();
        node.a.abs() <= d && node.b.abs() <= d
    }

    /// The node of grid index `k = j·n + i`.
    pub fn node(&self, k: usize) -> Node {
        let (i, j) = ((k % self.n) as i64, (k / self.n) as i64);
        Node {
            a: 2 * i - self.d(),
            b: 2 * j - self.d(),
        }
    }

    /// The grid index of `node`, when it is a grid point.
    pub fn index(&self, node: Node) -> Option<usize> {
        if !self.contains(node) {
            return None;
        }
        let (i, j) = ((node.a + self.d()) / 2, (node.b + self.d()) / 2);
        Some(j as usize * self.n + i as usize)
    }

    /// The innermost ring (0 for odd `n`, 1 for even `n`): its nodes have no parent.
    pub fn first_ring(&self) -> i64 {
        self.d() % 2
    }

    /// The node whose target is exactly `target` (bit for bit), if there is one.
    pub fn node_at(&self, target: [f64; 2]) -> Option<Node> {
        let d = self.d();
        let doubled = |v: f64, s: f64| -> Option<i64> {
            let u = (v - s) / self.extent * d as f64;
            if !u.is_finite() || u.abs() > 1e15 {
                return None;
            }
            let r = u.round() as i64;
            // Nearest of the right parity.
            [r, r - 1, r + 1]
                .into_iter()
                .find(|&c| (c - d).rem_euclid(2) == 0 && s + self.offset(c) == v)
        };
        Some(Node {
            a: doubled(target[0], self.start[0])?,
            b: doubled(target[1], self.start[1])?,
        })
    }

    /// The eight neighbours of `node` (edge neighbours first), inside the grid when
    /// `node` is; in an order the central symmetry maps to the mirrored node's (the steps
    /// negated where [`Node::orientation`] is −1), so that mirrored targets meet their
    /// neighbours, and win ties, alike.
    ///
    /// ```
    /// use regionmap::sweep::lattice::{Lattice, Node};
    /// let lat = Lattice { n: 31, extent: 6.0, start: [0.0, 0.0] };
    /// let n = Node { a: 4, b: -6 };
    /// let m = Node { a: -4, b: 6 };
    /// let mirrored: Vec<Node> = lat.neighbours(n).map(|c| Node { a: -c.a, b: -c.b }).collect();
    /// assert_eq!(lat.neighbours(m).collect::<Vec<_>>(), mirrored);
    /// ```
    pub fn neighbours(&self, node: Node) -> impl Iterator<Item = Node> + '_ {
        let inside = self.contains(node);
        let o = node.orientation();
        STEPS
            .iter()
            .map(move |&(da, db)| Node {
                a: node.a + o * da,
                b: node.b + o * db,
            })
            .filter(move |&c| !inside || self.contains(c))
    }

    /// The parent of `node` (in `region`): among its classified inward neighbours other
    /// than the start (`region_of` classifies a node; `None` means not available), the one
    /// nearest to the line from the start through `node` (ties: one in `region`, then an
    /// edge neighbour, then the one to the left of the line). Every mode is carried from
    /// the parent, so the parent may lie across Φ0. `None` on the first ring.
    pub fn parent(
        &self,
        node: Node,
        region: Region,
        region_of: impl Fn(Node) -> Option<Region>,
    ) -> Option<Node> {
        let r = node.ring();
        if r <= self.first_ring() {
            return None;
        }
        let mut best: Option<((i64, bool, bool, bool), Node)> = None;
        for &(da, db) in &STEPS {
            let c = Node {
                a: node.a + da,
                b: node.b + db,
            };
            let Some(rc) = region_of(c) else {
                continue;
            };
            if c.ring() != r - 2 || rc == Region::Start {
                continue;
            }
            // Twice the area of the triangle (0, c, node): the distance to the line, scaled.
            // Ties go to the same region, then to edge neighbours, then to the left of the
            // line; the keys are unchanged by the central symmetry, so mirrored targets
            // mirror.
            let cross = c.a * node.b - c.b * node.a;
            let key = (cross.abs(), rc != region, da != 0 && db != 0, cross > 0);
            if best.is_none_or(|(k, _)| key < k) {
                best = Some((key, c));
            }
        }
        best.map(|(_, c)| c)
    }

    /// `target` in lattice coordinates (`None` where they are not finite).
    pub fn scaled(&self, target: [f64; 2]) -> Option<[f64; 2]> {
        let d = self.d() as f64;
        let u = [
            (target[0] - self.start[0]) / self.extent * d,
            (target[1] - self.start[1]) / self.extent * d,
        ];
        (u[0].is_finite() && u[1].is_finite()).then_some(u)
    }

    /// The node coordinates of the lattice's parity within one step (2) of `x`.
    pub(crate) fn near(&self, x: f64) -> impl Iterator<Item = i64> + '_ {
        let lo = (x - 2.0).ceil() as i64;
        (lo..=(x + 2.0).floor() as i64).filter(move |&c| (c - self.d()).rem_euclid(2) == 0)
    }

    /// The lattice nodes around a target that is not one: the corners of its cell (those
    /// less than one step away on both axes), in a fixed order that the central symmetry
    /// maps to the mirrored target's (as [`Self::neighbours`]); not filtered by the grid.
    ///
    /// ```
    /// use regionmap::sweep::lattice::{Lattice, Node};
    /// let lat = Lattice { n: 31, extent: 6.0, start: [0.0, 0.0] };
    /// let mirrored: Vec<Node> = lat.cell([1.1, -2.5]).iter().map(|c| Node { a: -c.a, b: -c.b }).collect();
    /// assert_eq!(lat.cell([-1.1, 2.5]), mirrored);
    /// ```
    pub fn cell(&self, target: [f64; 2]) -> Vec<Node> {
        let Some(u) = self.scaled(target) else {
            return Vec::new();
        };
        let inside = |x: f64| move |c: &i64| (*c as f64 - x).abs() < 2.0;
        let mut out = Vec::new();
        for a in self.near(u[0]).filter(inside(u[0])) {
            for b in self.near(u[1]).filter(inside(u[1])) {
                out.push(Node { a, b });
            }
        }
        let start = self.start;
        if (crate::model::Endpoints { start, target }).orientation() < 0.0 {
            out.reverse();
        }
        out
    }

    /// The parent of a target that is not a lattice node: among the nodes within one
    /// step of it and strictly closer to the start (Chebyshev), in `region`, the one
    /// nearest to the line from the start through the target (then the nearest to the
    /// target).
    pub fn anchor(
        &self,
        target: [f64; 2],
        region: Region,
        region_of: impl Fn(Node) -> Option<Region>,
    ) -> Option<Node> {
        let u = self.scaled(target)?;
        let rho = u[0].abs().max(u[1].abs());
        let mut best: Option<((f64, f64, bool), Node)> = None;
        for a in self.near(u[0]) {
            for b in self.near(u[1]) {
                let c = Node { a, b };
                if (c.ring() as f64) >= rho || region_of(c) != Some(region) {
                    continue;
                }
                let (ca, cb) = (a as f64, b as f64);
                let cross = ca * u[1] - cb * u[0];
                let key = (cross.abs(), (ca - u[0]).hypot(cb - u[1]), cross > 0.0);
                if best.is_none_or(|(k, _)| key < k) {
                    best = Some((key, c));
                }
            }
        }
        best.map(|(_, c)| c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odd_grids_have_the_start_at_the_centre_and_symmetric_coordinates() {
        for n in [3, 31, 61, 101, 201] {
            let l = Lattice {
                n,
                extent: 2.0 * std::f64::consts::PI,
                start: [0.0, 0.0],
            };
            assert_eq!(l.coord((n - 1) / 2).to_bits(), 0.0f64.to_bits());
            assert_eq!(l.coord(n - 1), l.extent);
            assert_eq!(l.coord(0), -l.extent);
            for k in 0..n {
                assert_eq!(l.coord(k), -l.coord(n - 1 - k), "n = {n}, k = {k}");
            }
        }
    }

    #[test]
    fn a_cell_is_the_four_nodes_around_a_target() {
        for n in [8, 31] {
            let l = Lattice {
                n,
                extent: 2.5,
                start: [0.3, -0.7],
            };
            let h = l.spacing();
            for target in [[0.41, -0.93], [-2.1, 1.7], [2.7, -3.1]] {
                let cell = l.cell(target);
                assert_eq!(cell.len(), 4, "n = {n}, {target:?}");
                for c in &cell {
                    let p = l.target(*c);
                    assert!((p[0] - target[0]).abs() < h && (p[1] - target[1]).abs() < h);
                }
            }
            // At a node, the node itself.
            let node = l.node(5);
            assert_eq!(l.cell(l.target(node)), vec![node]);
        }
    }

    #[test]
    fn nodes_round_trip_through_indices_and_targets() {
        let l = Lattice {
            n: 8,
            extent: 2.5,
            start: [0.3, -0.7],
        };
        for k in 0..64 {
            let node = l.node(k);
            assert_eq!(l.index(node), Some(k));
            assert_eq!(l.node_at(l.target(node)), Some(node));
        }
        assert_eq!(l.node_at([0.31, -0.7]), None);
    }

    #[test]
    fn parents_are_one_ring_inward_and_near_the_ray() {
        let l = Lattice {
            n: 101,
            extent: 1.0,
            start: [0.0, 0.0],
        };
        let everywhere = |_: Node| Some(Region::Phi1 { alpha: 0 });
        let node = Node { a: 20, b: 6 };
        let p = l
            .parent(node, Region::Phi1 { alpha: 0 }, everywhere)
            .unwrap();
        assert_eq!(p.ring(), 18);
        assert_eq!(p, Node { a: 18, b: 6 });
        let diagonal = l
            .parent(Node { a: 10, b: 10 }, Region::Phi1 { alpha: 0 }, everywhere)
            .unwrap();
        assert_eq!(diagonal, Node { a: 8, b: 8 });
        assert_eq!(
            l.parent(Node { a: 2, b: 0 }, Region::Phi1 { alpha: 0 }, everywhere),
            Some(Node { a: 0, b: 0 })
        );
        assert_eq!(
            l.parent(Node { a: 0, b: 0 }, Region::Start, everywhere),
            None
        );
    }
}
