//! Second-order sufficient conditions for a bang-bang extremal (Maurer & Osmolovskii;
//! Maurer, Büskens, Kim & Kaya, Optim. Control Appl. Meth. 26 (2005)).
//!
//! A bang-bang extremal is a strict strong local minimum when (a) it has the *strict
//! bang-bang property*: each `σ_i` vanishes only at its own switching times, with
//! `σ_i' ≠ 0` there, and no two drives switch together; and (b) the Hessian of the
//! Lagrangian `T + μᵀc` of the induced switching-time problem (unknowns: the arc
//! durations; constraints `c`: the end conditions (3.2) and `Σ d₁ = Σ d₂`) is positive
//! definite on the null space of the constraint Jacobian. Where there are as many
//! unknowns as constraints, the null space is {0} and (b) holds trivially.

use nalgebra::{DMatrix, DVector};

use super::certificate::CostateSample;
use super::options::OptimumOptions;
use super::switching::{Durations, constraints};
use crate::control::Relay;
use crate::integrate::IntegrationError;
use crate::model::{Arm, Endpoints};
pub use crate::status::SecondOrderStatus;

/// The second-order verdict on an optimum.
#[derive(Debug, Clone, PartialEq)]
pub struct SecondOrder {
    /// The verdict.
    pub status: SecondOrderStatus,
    /// Smallest eigenvalue of the reduced Hessian (units of T per unit duration²); `None`
    /// where the null space is {0} or the test did not get that far.
    pub min_eigenvalue: Option<f64>,
    /// Dimension of the null space of the constraint Jacobian (unknowns − 5 when the end
    /// conditions are regular); `None` where the test did not get that far.
    pub null_dimension: Option<usize>,
    /// The reason, in words.
    pub reason: String,
    /// Unit eigenvector of the smallest eigenvalue, in arc durations (M1's arcs, then
    /// M2's); `None` with it.
    pub direction: Option<Vec<f64>>,
}

impl SecondOrder {
    /// A verdict without numbers.
    pub fn bare(status: SecondOrderStatus, reason: impl Into<String>) -> Self {
        Self {
            status,
            min_eigenvalue: None,
            null_dimension: None,
            reason: reason.into(),
            direction: None,
        }
    }
}

/// Smallest `|σ_i'|` at a switching time (σ normalised to a largest `|σ|` of 1, per unit
/// time relative to `1/T`) and smallest sign margin away from switchings, below which the
/// strict bang-bang property counts as not met.
pub const STRICT_MARGIN: f64 = 1e-4;

/// Relative size (to the largest eigenvalue, at least 1) below which an eigenvalue of
/// the reduced Hessian counts as 0 (finite-difference round-off).
pub const EIGEN_TOL: f64 = 1e-5;

/// The strict bang-bang property of relay `u` with the switching functions `samples`
/// (of its certificate): `Err` names the first failure.
pub fn strict_bang_bang(u: &Relay, samples: &[CostateSample]) -> Result<(), String> {
    let t_final = u.t_final();
    let w = 1e-9 + 1e-6 * t_final;
    for &a in u.switches(0) {
        if let Some(&b) = u.switches(1).iter().find(|&&b| (a - b).abs() <= w) {
            return Err(format!("M1 and M2 switch together (t = {a:.6} and {b:.6})"));
        }
    }
    for d in 0..2 {
        let sw = u.switches(d);
        for &tau in sw {
            let before = samples.iter().rev().find(|s| s.t < tau - w);
            let after = samples.iter().find(|s| s.t > tau + w);
            let (Some(a), Some(b)) = (before, after) else {
                return Err(format!(
                    "no samples around the switching of M{} at t = {tau:.6}",
                    d + 1
                ));
            };
            let slope = (b.sigma[d] - a.sigma[d]) / (b.t - a.t) * t_final;
            if slope.abs() < STRICT_MARGIN {
                return Err(format!(
                    "σ{}' = {slope:.2e} (relative) at its switching t = {tau:.6}: not a simple zero",
                    d + 1
                ));
            }
        }
        let reach = 0.05 * t_final;
        for s in samples {
            let dist = sw
                .iter()
                .map(|&tau| (s.t - tau).abs())
                .fold(f64::INFINITY, f64::min);
            if dist <= w {
                continue;
            }
            let q = s.sigma[d] * s.m[d].signum() / (dist / reach).min(1.0);
            if q < STRICT_MARGIN {
                return Err(format!(
                    "σ{} comes within {:.2e} of 0 at t = {:.6}, away from its switchings",
                    d + 1,
                    s.sigma[d].abs(),
                    s.t
                ));
            }
        }
    }
    Ok(())
}

/// The second-order test of the bang-bang extremal `u` (normalised, with its
/// certificate's σ `samples`) at `e`.
///
/// ```
/// use regionmap::{model::{Arm, Endpoints}, optimal, pipeline::Problem};
/// use regionmap::status::SecondOrderStatus;
/// // NOTES: l = 0.5, target (1, 2): the optimum switches twice on each drive (six arcs,
/// // five constraints: a null space of dimension 1).
/// let arm = Arm::paper().with_l(0.5).unwrap();
/// let e = Endpoints::from_origin([1.0, 2.0]);
/// let t = regionmap::pipeline::Problem::builder().arm(arm).build().unwrap().solve_optimal(e.target).unwrap();
/// let o = t.analysis.unwrap().optimum.unwrap();
/// assert_eq!(o.second_order.status, SecondOrderStatus::StrictLocalMinimum);
/// assert_eq!(o.second_order.null_dimension, Some(1));
/// ```
pub fn second_order(
    arm: &Arm,
    e: &Endpoints,
    u: &Relay,
    samples: &[CostateSample],
    opts: &OptimumOptions,
) -> Result<SecondOrder, IntegrationError> {
    if let Err(why) = strict_bang_bang(u, samples) {
        return Ok(SecondOrder::bare(
            SecondOrderStatus::Inconclusive,
            format!("strict bang-bang property not met: {why}"),
        ));
    }
    let dur = Durations::from_relay(u);
    let (_, j) = constraints(arm, e, &dur, opts.tol)?;
    let n = dur.len();
    let n0 = dur.d[0].len();
    let svd = j.clone().svd(false, false);
    let s_max = svd.singular_values.max().max(1e-300);
    let rank = svd
        .singular_values
        .iter()
        .filter(|&&v| v > 1e-8 * s_max)
        .count();
    if rank < 5 {
        return Ok(SecondOrder::bare(
            SecondOrderStatus::Inconclusive,
            format!("the end conditions are not regular: Jacobian rank {rank} of 5"),
        ));
    }
    let null_dimension = n - rank;
    if null_dimension == 0 {
        return Ok(SecondOrder {
            status: SecondOrderStatus::StrictLocalMinimum,
            min_eigenvalue: None,
            null_dimension: Some(0),
            reason: format!(
                "{n} arc durations for 5 conditions: the null space is {{0}}, so the strict bang-bang property suffices"
            ),
            direction: None,
        });
    }
    // Multipliers: ∇T + Jᵀμ = 0 (least squares; the residual measures stationarity).
    let g = DVector::from_fn(n, |k, _| if k < n0 { 1.0 } else { 0.0 });
    let mu = j
        .transpose()
        .svd(true, true)
        .solve(&(-&g), 1e-12 * s_max)
        .unwrap_or_else(|_| DVector::zeros(5));
    let stationarity = (&g + j.transpose() * &mu).norm();
    if stationarity > 1e-6 {
        return Ok(SecondOrder {
            null_dimension: Some(null_dimension),
            ..SecondOrder::bare(
                SecondOrderStatus::Inconclusive,
                format!("not stationary in the switching times: |∇T + Jᵀμ| = {stationarity:.2e}"),
            )
        });
    }
    let z = null_basis(&j, rank);
    let hr = reduced_hessian(arm, e, &dur, &z, &mu, opts)?;
    let eig = hr.clone().symmetric_eigen();
    let (k_min, &lam_min) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .expect("null dimension > 0");
    let scale = eig.eigenvalues.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    let direction: Vec<f64> = (&z * eig.eigenvectors.column(k_min))
        .iter()
        .copied()
        .collect();
    let (status, reason) = if lam_min > EIGEN_TOL * scale {
        (
            SecondOrderStatus::StrictLocalMinimum,
            format!(
                "reduced Hessian positive definite on the {null_dimension}-dimensional null space"
            ),
        )
    } else if lam_min < -EIGEN_TOL * scale {
        (
            SecondOrderStatus::NotAMinimum,
            "the reduced Hessian has a negative eigenvalue: shifting the switchings along its eigenvector lowers T".into(),
        )
    } else {
        (
            SecondOrderStatus::Inconclusive,
            "the smallest eigenvalue of the reduced Hessian is 0 within round-off".into(),
        )
    };
    Ok(SecondOrder {
        status,
        min_eigenvalue: Some(lam_min),
        null_dimension: Some(null_dimension),
        reason,
        direction: Some(direction),
    })
}

/// An orthonormal basis of the null space of `j` (rank `rank`), as columns.
fn null_basis(j: &DMatrix<f64>, rank: usize) -> DMatrix<f64> {
    let n = j.ncols();
    let eig = (j.transpose() * j).symmetric_eigen();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    DMatrix::from_fn(n, n - rank, |r, c| eig.eigenvectors[(r, order[c])])
}

/// `Zᵀ ∇²(μᵀc) Z` by central differences of the exact Jacobian along each column of Z.
fn reduced_hessian(
    arm: &Arm,
    e: &Endpoints,
    dur: &Durations,
    z: &DMatrix<f64>,
    mu: &DVector<f64>,
    opts: &OptimumOptions,
) -> Result<DMatrix<f64>, IntegrationError> {
    let base = dur.flat();
    let h = 1e-5 * dur.t_final().max(1.0);
    let k = z.ncols();
    let mut wz = DMatrix::zeros(base.len(), k);
    for col in 0..k {
        let shifted = |sign: f64| -> Vec<f64> {
            base.iter()
                .enumerate()
                .map(|(i, v)| v + sign * h * z[(i, col)])
                .collect()
        };
        let (_, jp) = constraints(arm, e, &dur.with_flat(&shifted(1.0)), opts.tol)?;
        let (_, jm) = constraints(arm, e, &dur.with_flat(&shifted(-1.0)), opts.tol)?;
        wz.set_column(col, &((jp - jm).transpose() * mu / (2.0 * h)));
    }
    let hr = z.transpose() * wz;
    Ok((&hr + hr.transpose()) * 0.5)
}
