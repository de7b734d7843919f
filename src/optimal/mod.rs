//! Beyond the paper: the maximum principle. A certificate tells whether a relay control
//! is an extremal (first-order necessary conditions of time-optimality); the
//! switching-time optimisation finds the true time-optimal relay control, with any
//! number of switchings, and certifies it.

mod certificate;
mod singular;
mod sto;

pub use certificate::{Certificate, CertifyOptions, CostateSample, PmpStatus, certify, normalized};
pub use singular::{SingularArc, SingularControl, SingularSolution, singular_extremal};
pub use sto::{Optimum, OptimumFailure, OptimumOptions, optimize};

use crate::integrate::IntegrationError;
use crate::model::{Arm, Endpoints};
use crate::solve::ModeSolution;

/// The maximum-principle analysis of a three-switch solution: its certificate and the
/// true optimum searched from it.
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    /// Certificate of the three-switch control.
    pub pmp: Certificate,
    /// The time-optimal control found from it, or why there is none.
    pub optimum: Result<Optimum, OptimumFailure>,
}

impl Analysis {
    /// `T_three_switch / T_opt − 1`, when the optimum was found.
    pub fn gap(&self, t_three_switch: f64) -> Option<f64> {
        self.optimum
            .as_ref()
            .ok()
            .map(|o| t_three_switch / o.t_final - 1.0)
    }

    /// The same analysis without the dense costate samples (for grids).
    pub fn compact(mut self) -> Self {
        self.pmp.samples = Vec::new();
        if let Ok(o) = &mut self.optimum {
            o.certificate.samples = Vec::new();
            if let Some(s) = &mut o.singular {
                s.certificate.samples = Vec::new();
            }
        }
        self
    }
}

/// Certifies the three-switch solution `best` and searches the optimum from it.
///
/// ```
/// use regionmap::{model::{Arm, Endpoints}, optimal, solve};
/// let (arm, e) = (Arm::paper(), Endpoints::from_origin([1.0, 2.0]));
/// let best = solve::solve(&arm, &e, &Default::default()).best().cloned().unwrap();
/// let a = optimal::analyse(&arm, &e, &best, &Default::default()).unwrap();
/// // At the paper's example the three-switch control is already optimal (NOTES).
/// assert!(a.gap(best.times.t_final).unwrap().abs() < 1e-9);
/// ```
pub fn analyse(
    arm: &Arm,
    e: &Endpoints,
    best: &ModeSolution,
    opts: &OptimumOptions,
) -> Result<Analysis, IntegrationError> {
    let u = best
        .mode
        .relay(arm, best.times)
        .expect("a solution's times are feasible");
    let pmp = certify(arm, e, &u, &opts.certify)?;
    let optimum = optimize(arm, e, &u, opts);
    Ok(Analysis { pmp, optimum })
}
