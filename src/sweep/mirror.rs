//! Half the grid, mirrored: from the start (0, 0) the sweep is centrally symmetric bit for
//! bit (`(φ, M) → (−φ, −M)` is exact in binary64, and every order the sweep depends on is
//! mirrored, see [`Node::orientation`]), so the nodes of orientation −1 take the mirror
//! images of their mirror nodes' values instead of being solved again.

use super::{Lattice, Node, over_tree};
use crate::boundary::mirror_is_exact;
use crate::modes::Region;

/// The central symmetry of a grid about its start, where it is exact: node `k` and node
/// `n² − 1 − k` (offsets `(a, b)` and `(−a, −b)`) are mirror images, and the nodes of
/// orientation 1 (the start included) are the ones solved.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Symmetry {
    lattice: Lattice,
}

impl Symmetry {
    /// The symmetry of `lattice`, when it is to be used (`wanted`), the start is (0, 0)
    /// ([`mirror_is_exact`]) and every node's region is the mirror of its mirror node's.
    pub(crate) fn of(lattice: &Lattice, regions: &[Option<Region>], wanted: bool) -> Option<Self> {
        let s = Self { lattice: *lattice };
        let symmetric =
            (0..regions.len()).all(|k| regions[k] == regions[s.mirror(k)].map(|r| r.mirrored()));
        (wanted && mirror_is_exact(lattice.start) && symmetric).then_some(s)
    }

    /// The index of the mirror node of node `k`.
    pub(crate) fn mirror(&self, k: usize) -> usize {
        self.lattice.n * self.lattice.n - 1 - k
    }

    /// Whether node `k` is solved (orientation 1), not mirrored.
    pub(crate) fn solved(&self, k: usize) -> bool {
        self.node(k).orientation() == 1
    }

    fn node(&self, k: usize) -> Node {
        self.lattice.node(k)
    }
}

/// Whether node `k` is computed: every node without `sym`, the solved ones with it.
pub(crate) fn computed(sym: Option<Symmetry>, k: usize) -> bool {
    sym.is_none_or(|s| s.solved(k))
}

/// The values of some computed nodes (by index), and with `sym` the mirror image of each
/// at its mirror node (the start, its own mirror, keeps its value).
pub(crate) fn with_mirrors<R: Mirror>(
    sym: Option<Symmetry>,
    values: Vec<(usize, R)>,
) -> Vec<(usize, R)> {
    let Some(s) = sym else { return values };
    let mirrored: Vec<(usize, R)> = values
        .iter()
        .filter(|(k, _)| s.mirror(*k) != *k)
        .map(|(k, v)| (s.mirror(*k), v.mirrored()))
        .collect();
    values.into_iter().chain(mirrored).collect()
}

/// With `sym`, the value of every node that is not computed replaced by the mirror image
/// of its mirror node's.
pub(crate) fn mirror_the_rest<R: Mirror>(sym: Option<Symmetry>, values: &mut [R]) {
    let Some(s) = sym else { return };
    for k in (0..values.len()).filter(|&k| !s.solved(k)) {
        values[k] = values[s.mirror(k)].mirrored();
    }
}

/// A value of a node that has a mirror image at the mirror node.
pub(crate) trait Mirror {
    /// The value at the mirror node.
    fn mirrored(&self) -> Self;
}

impl<T: Mirror> Mirror for Option<T> {
    fn mirrored(&self) -> Self {
        self.as_ref().map(T::mirrored)
    }
}

impl<T: Mirror> Mirror for Box<T> {
    fn mirrored(&self) -> Self {
        Box::new(T::mirrored(self))
    }
}

/// [`over_tree`] with the symmetry `sym`: the solved nodes by `f`, each from its parent's
/// value (the mirror image of the mirror parent's where the parent is not solved), and
/// every other node as the mirror image of its mirror node's value. Without `sym`, just
/// [`over_tree`]. The values are the same either way.
pub(crate) fn over_tree_mirrored<R: Mirror + Send + Sync>(
    parents: &[Option<usize>],
    sym: Option<Symmetry>,
    f: impl Fn(usize, Option<&R>) -> R + Sync,
    tick: &(dyn Fn() + Sync),
) -> Vec<R> {
    let Some(s) = sym else {
        return over_tree(parents, f, tick);
    };
    // A solved node waits for its parent, or for the parent's mirror node (solved, and as
    // near the start); any other node for its mirror node.
    let waits: Vec<Option<usize>> = (0..parents.len())
        .map(|k| match parents[k] {
            _ if !s.solved(k) => Some(s.mirror(k)),
            Some(p) if !s.solved(p) => Some(s.mirror(p)),
            p => p,
        })
        .collect();
    over_tree(
        &waits,
        |k, waited: Option<&R>| {
            if !s.solved(k) {
                return waited.expect("the mirror node is done").mirrored();
            }
            match parents[k] {
                Some(p) if !s.solved(p) => f(k, waited.map(R::mirrored).as_ref()),
                _ => f(k, waited),
            }
        },
        tick,
    )
}

impl<T: Mirror> Mirror for Vec<T> {
    fn mirrored(&self) -> Self {
        self.iter().map(T::mirrored).collect()
    }
}

impl<T: Mirror, const N: usize> Mirror for [T; N] {
    fn mirrored(&self) -> Self {
        std::array::from_fn(|i| self[i].mirrored())
    }
}

impl Mirror for crate::three_switch::Answer {
    fn mirrored(&self) -> Self {
        Self::mirrored(self)
    }
}

impl Mirror for crate::three_switch::ModeSolution {
    fn mirrored(&self) -> Self {
        Self::mirrored(self)
    }
}

impl Mirror for crate::optimal::Analysis {
    fn mirrored(&self) -> Self {
        Self::mirrored(self)
    }
}
