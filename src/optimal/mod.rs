//! Beyond the paper: the maximum principle. A certificate tells whether a relay control
//! is an extremal (first-order necessary conditions of time-optimality); the
//! switching-time optimisation finds the true time-optimal relay control, with any
//! number of switchings, and certifies it; where relay controls only approach the
//! optimum, the singular extremal is computed.
//!
//! Dependencies run one way: `options` ← `certificate` ← `switching` ←
//! `second_order` ← `singular` ← `bunch` ← `sto`.

mod bunch;
mod certificate;
mod options;
mod second_order;
mod singular;
mod sto;
mod switching;

pub use bunch::{Bunch, ORDER_TWO_RTOL, bunch};
pub use certificate::{Certificate, CostateSample, PmpStatus, certify, normalized};
pub use options::{
    CHATTER_SWITCHES, CHATTER_SWITCHES_RANGE, CertifyOptions, OptimumOptions, Starts,
};
pub(crate) use options::{chatter_switches_in_range, repair_passes_in_range};
pub use second_order::{
    DoubleSwitch, EIGEN_TOL, STRICT_MARGIN, SecondOrder, double_switch, second_order,
    strict_bang_bang,
};
pub use singular::{
    SingularArc, SingularControl, SingularSolution, continued_singular, singular_extremal,
};
pub(crate) use sto::optimize_if_restored;
pub use sto::{
    MAX_SWITCHES, Optimum, OptimumFailure, TABLE_AIM, continue_optimum, go_on_chattering, optimize,
    optimize_below, read_bunch,
};

use crate::control::Relay;
use crate::integrate::IntegrationError;
use crate::model::{Arm, Endpoints};

/// The maximum-principle analysis of a target: the certificate of its three-switch
/// solution and the true optimum searched from it (and from the parent's optima, in a
/// sweep or a replayed chain).
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    /// Certificate of the three-switch control; `None` at a target that has none, whose
    /// optimum is continued from its parent's alone.
    pub pmp: Option<Certificate>,
    /// The time-optimal control found, or why there is none.
    pub optimum: Result<Optimum, OptimumFailure>,
    /// Distinct certified extremals the search found (different structure or T).
    pub extremals_found: usize,
    /// The other distinct optima found (relay controls, fastest first, at most
    /// [`CARRIED`]): where a neighbour's search starts too.
    pub others: Vec<Relay>,
}

/// Most optima an analysis keeps besides the best, for its neighbours to start from.
pub const CARRIED: usize = 3;

impl Analysis {
    /// The analysis at the mirrored target `(φ, M) → (−φ, −M)` from the start (0, 0), as
    /// the sweep computes it there (bit for bit: the mirror is exact in binary64).
    pub fn mirrored(&self) -> Self {
        Self {
            pmp: self.pmp.as_ref().map(Certificate::mirrored),
            optimum: self
                .optimum
                .as_ref()
                .map(Optimum::mirrored)
                .map_err(Clone::clone),
            extremals_found: self.extremals_found,
            others: self.others.iter().map(Relay::mirrored).collect(),
        }
    }

    /// `T_three_switch / T_opt − 1`, when the optimum was found.
    pub fn gap(&self, t_three_switch: f64) -> Option<f64> {
        self.optimum
            .as_ref()
            .ok()
            .map(|o| t_three_switch / o.t_final - 1.0)
    }

    /// The same analysis without the dense costate samples (for grids).
    pub fn compact(mut self) -> Self {
        if let Some(p) = &mut self.pmp {
            p.samples = Vec::new();
        }
        if let Ok(o) = &mut self.optimum {
            o.compact();
        }
        self
    }
}

/// Certifies the three-switch control `u` and searches the optimum from it.
///
/// ```
/// use regionmap::{model::{Arm, Endpoints}, optimal, pipeline::Problem};
/// // The paper's example (4.4): at this target the three-switch control is already
/// // optimal (NOTES).
/// let (arm, e) = (Arm::paper(), Endpoints::from_origin([1.0, 2.0]));
/// let t = Problem::builder().build().unwrap().solve(e.target).unwrap();
/// let best = t.answer.best().unwrap();
/// let u = best.mode.relay(&arm, best.times).unwrap();
/// let a = optimal::analyse(&arm, &e, &u, &Default::default()).unwrap();
/// assert!(a.gap(best.times.t_final).unwrap().abs() < 1e-9);
/// ```
pub fn analyse(
    arm: &Arm,
    e: &Endpoints,
    u: &Relay,
    opts: &OptimumOptions,
) -> Result<Analysis, IntegrationError> {
    let pmp = certify(arm, e, u, &opts.certify)?;
    let mut optimum = optimize(arm, e, u, opts);
    if let Ok(o) = &mut optimum {
        go_on_chattering(arm, e, o, opts);
        read_bunch(arm, e, o, opts);
    }
    let extremals_found = usize::from(
        optimum
            .as_ref()
            .is_ok_and(|o| o.certificate.status.is_certified()),
    );
    Ok(Analysis {
        pmp: Some(pmp),
        optimum,
        extremals_found,
        others: Vec::new(),
    })
}
