//! Options of the maximum-principle certificate and of the optimum search.

use crate::error::{
    OptionError, count_in_range, in_range, residual_tol_in_range, tolerance_in_range,
};
use crate::integrate::{self, Tolerance};

/// Options of the certificate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CertifyOptions {
    /// Integration tolerance of the state-transition matrices.
    pub tol: Tolerance,
    /// Samples of σ per unit of time (at least 8 per arc).
    pub samples_per_unit: f64,
    /// A drive whose `max |σ_i|` is below this share of the larger one is singular.
    pub singular_rtol: f64,
    /// Largest normalised wrong-sign `|σ_i|` still counted as agreement.
    pub violation_tol: f64,
    /// Largest boundary residual `max |(3.2)|` of a control that is certified at all.
    pub residual_tol: f64,
}

impl Default for CertifyOptions {
    fn default() -> Self {
        Self {
            tol: integrate::DEFAULT_TOL,
            samples_per_unit: 400.0,
            singular_rtol: 1e-6,
            violation_tol: 1e-7,
            residual_tol: 1e-9,
        }
    }
}

impl CertifyOptions {
    /// Checks every field (the rules are in the messages).
    pub fn validate(&self) -> Result<(), OptionError> {
        tolerance_in_range("tol", self.tol)?;
        in_range(
            "samples_per_unit",
            self.samples_per_unit,
            8.0,
            1e5,
            "must be between 8 and 1e5",
        )?;
        in_range(
            "singular_rtol",
            self.singular_rtol,
            0.0,
            1e-2,
            "must be between 0 and 1e-2",
        )?;
        in_range(
            "violation_tol",
            self.violation_tol,
            0.0,
            1e-2,
            "must be between 0 and 1e-2",
        )?;
        residual_tol_in_range(self.residual_tol)
    }
}

/// Which three-switch solutions of a target the optimum search starts from, besides the
/// continued optima of its parent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Starts {
    /// Those faster than the fastest certified optimum found so far (all of them while
    /// none is certified): the default.
    #[default]
    Faster,
    /// All of them (one per distinct T and structure): about 5× the time of a
    /// `sweep --optimal`. More starts at each node, but the optima a chain carries on
    /// differ, so its answer can be slower than the default's (l = 0.6, (2π, 3.770):
    /// 3.100146 against 2.458992).
    All,
}

/// Options of the optimum search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OptimumOptions {
    /// Integration tolerance.
    pub tol: Tolerance,
    /// Largest `max |(3.2)|` of the result, by re-simulation at a 100× tighter tolerance.
    pub residual_tol: f64,
    /// Largest number of needle insertions.
    pub max_needles: usize,
    /// Iteration limit of one switching-time optimisation.
    pub max_iter: usize,
    /// Options of the certificate.
    pub certify: CertifyOptions,
    /// Which three-switch solutions the global search starts from.
    pub starts: Starts,
    /// Where a target's reported answer ended short on a singular arc of order 2 (its
    /// switchings bunch, [`super::bunch()`]), the search goes on from it with needles up
    /// to this many switchings in all, as long as one gains at all
    /// ([`super::go_on_chattering`]); `0` leaves it at [`super::MAX_SWITCHES`]. Default
    /// [`CHATTER_SWITCHES`]. Relays with more switchings approach the arc's chattering
    /// optimum from above and may meet the certificate's tolerance.
    pub chatter_switches: usize,
    /// Whether a search tests its result for second-order sufficiency (default true);
    /// false leaves [`super::Optimum::second_order`] `not_applicable`, "not tested".
    /// Nothing else in a search reads the verdict, so it finds the same optimum without
    /// it: `solve --optimal` leaves it out along the chain of parents it replays (only
    /// the target's verdict is reported).
    pub second_order: bool,
    /// Passes of the optimal sweep's lateral repair, 1 (default) or 2 (`--repair-passes`):
    /// with 2, a target is repaired again from what its neighbours hand on, each one's tree
    /// analysis repaired from its own neighbours', so a faster optimum travels one more grid
    /// step ([`crate::sweep::final_analysis`]). At l = 0.2 and 0.5 it changes no optimal
    /// sweep (31×31, 61×61); near the mass matrix's bound (l = 0.6) it lowers T_opt at 26
    /// targets of the 31×31 map and 80 of the 61×61, and it costs `solve --optimal` the
    /// tree analyses of the ring of nodes two steps away (about 30 % over the comparison
    /// targets).
    pub repair_passes: usize,
}

/// The rule of [`OptimumOptions::repair_passes`]: 1 or 2.
pub(crate) fn repair_passes_in_range(n: usize) -> Result<(), OptionError> {
    count_in_range("repair_passes", n, 1, 2, "must be 1 or 2")
}

/// The fewest and most switchings [`OptimumOptions::chatter_switches`] may ask for.
pub const CHATTER_SWITCHES_RANGE: (usize, usize) = (14, 120);

/// The default of [`OptimumOptions::chatter_switches`]: enough for every order-2 arc of
/// the paper's arm at l = 0.5 on a 61×61 grid (the most a certified one needed there: 57).
pub const CHATTER_SWITCHES: usize = 80;

/// The rule of [`OptimumOptions::chatter_switches`]: 0 (off) or within
/// [`CHATTER_SWITCHES_RANGE`].
pub(crate) fn chatter_switches_in_range(n: usize) -> Result<(), OptionError> {
    let (lo, hi) = CHATTER_SWITCHES_RANGE;
    if n == 0 || (lo..=hi).contains(&n) {
        Ok(())
    } else {
        Err(OptionError::new(
            "chatter_switches",
            n,
            "must be 0 (off) or between 14 and 120",
        ))
    }
}

impl Default for OptimumOptions {
    fn default() -> Self {
        Self {
            tol: integrate::DEFAULT_TOL,
            residual_tol: 1e-9,
            max_needles: 8,
            max_iter: 80,
            certify: CertifyOptions::default(),
            starts: Starts::Faster,
            chatter_switches: CHATTER_SWITCHES,
            second_order: true,
            repair_passes: 1,
        }
    }
}

impl OptimumOptions {
    /// These options without needles: a search in the start's own structure.
    pub fn without_needles(&self) -> Self {
        Self {
            max_needles: 0,
            ..*self
        }
    }

    /// The defaults at integration tolerance `tol` (search and certificate alike).
    pub fn at_tol(tol: Tolerance) -> Self {
        Self {
            tol,
            certify: CertifyOptions {
                tol,
                ..CertifyOptions::default()
            },
            ..Self::default()
        }
    }

    /// Checks every field (the rules are in the messages).
    pub fn validate(&self) -> Result<(), OptionError> {
        tolerance_in_range("tol", self.tol)?;
        residual_tol_in_range(self.residual_tol)?;
        count_in_range(
            "max_needles",
            self.max_needles,
            0,
            64,
            "must be between 0 and 64",
        )?;
        count_in_range(
            "max_iter",
            self.max_iter,
            1,
            10_000,
            "must be between 1 and 10000",
        )?;
        chatter_switches_in_range(self.chatter_switches)?;
        repair_passes_in_range(self.repair_passes)?;
        self.certify.validate()
    }
}

/// A restoration, or a singular shooting's Newton, that stalls above its aim but within
/// this factor of it is accepted: near the mass matrix's bound the integration's own error
/// at the search's tolerance is of the order of the aim (l = 0.6: restorations that stall
/// at 1.0e-11 to 2.5e-11 against an aim of 1e-11, a shooting at 1.5e-11), while every
/// reported residual is judged by the verifying re-simulation. At l = 0.2 and 0.5 it
/// changed no output measured (the 150 comparison targets, the optimal sweeps 31×31 and
/// 61×61), for the restorations and the shooting alike.
pub(crate) const RESTORE_SLACK: f64 = 10.0;
