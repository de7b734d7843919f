//! Second-order sufficient conditions for a bang-bang extremal (Maurer & Osmolovskii;
//! Maurer, Büskens, Kim & Kaya, Optim. Control Appl. Meth. 26 (2005)).
//!
//! A bang-bang extremal is a strict strong local minimum when (a) it has the *strict
//! bang-bang property*: each `σ_i` vanishes only at its own switching times, with
//! `σ_i' ≠ 0` there; and (b) the Hessian of the Lagrangian `T + μᵀc` of the induced
//! switching-time problem (unknowns: the arc durations; constraints `c`: the end
//! conditions (3.2) and `Σ d₁ = Σ d₂`) is positive definite on the null space of the
//! constraint Jacobian. Where there are as many unknowns as constraints, the null space
//! is {0} and (b) holds trivially.
//!
//! One *double switching* (M1 and M2 switching at the same instant τ, as both do at
//! `T/2` where the motion is symmetric in time) is tested as Poggiolini & Spadini
//! (ESAIM: COCV 20 (2014)) do: the switching-time problem, with each drive's switchings
//! moved independently, is C¹ at the coincidence and C² on either side of it (M1 first
//! or M2 first); (a) asks both one-sided `σ_i'(τ∓) ≠ 0` of each drive, (b) a positive
//! definite reduced Hessian for either order.

use nalgebra::{DMatrix, DVector, DVectorView};

use super::certificate::CostateSample;
use super::options::OptimumOptions;
use super::switching::{Durations, constraints};
use crate::control::Relay;
use crate::integrate::{IntegrationError, Tolerance};
use crate::model::{Arm, Endpoints};
pub use crate::status::SecondOrderStatus;

/// The second-order verdict on an optimum.
#[derive(Debug, Clone, PartialEq)]
pub struct SecondOrder {
    /// The verdict.
    pub status: SecondOrderStatus,
    /// Smallest eigenvalue of the reduced Hessian (units of T per unit duration²; at a
    /// double switching, of the order the verdict names, both in `double_switch`); `None`
    /// where the null space is {0} or the test did not get that far.
    pub min_eigenvalue: Option<f64>,
    /// The error estimate of `min_eigenvalue`: its change when the difference step of the
    /// reduced Hessian is doubled (the verdict is `inconclusive` where `|min_eigenvalue|`
    /// is not larger, see [`EIGEN_TOL`]); `None` with it.
    pub min_eigenvalue_error: Option<f64>,
    /// Dimension of the null space of the constraint Jacobian (unknowns − 5 when the end
    /// conditions are regular); `None` where the test did not get that far.
    pub null_dimension: Option<usize>,
    /// The reason, in words.
    pub reason: String,
    /// Unit eigenvector of the smallest eigenvalue, in arc durations (M1's arcs, then
    /// M2's; at a double switching pointing into the side of the order it belongs to);
    /// `None` with it.
    pub direction: Option<Vec<f64>>,
    /// The double switching tested, if the relay has one ([`double_switch`]).
    pub double_switch: Option<DoubleSwitch>,
}

/// A double switching of the tested relay: M1 and M2 switching at the same instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DoubleSwitch {
    /// The instant (M1's switching time).
    pub t: f64,
    /// Smallest eigenvalue of the reduced Hessian with M1 switching first, and with M2
    /// first; `None` where the null space is {0} or the test did not get that far.
    pub min_eigenvalues: Option<[f64; 2]>,
}

impl SecondOrder {
    /// The verdict at the mirrored target (from the start (0, 0)): the same, but for the
    /// sign of a switching function's slope the reason writes (`σ → −σ`).
    ///
    /// ```
    /// use regionmap::{optimal::SecondOrder, status::SecondOrderStatus};
    /// let v = SecondOrder::bare(SecondOrderStatus::Inconclusive, "σ2' = -7.18e-5 (relative) at t = 1");
    /// assert_eq!(v.mirrored().reason, "σ2' = 7.18e-5 (relative) at t = 1");
    /// assert_eq!(v.mirrored().mirrored(), v);
    /// ```
    pub fn mirrored(&self) -> Self {
        let flip = |text: &str| -> Option<String> {
            let (head, rest) = text.split_once("' = ")?;
            let (number, tail) = rest.split_once(" (relative)")?;
            let number = match number.strip_prefix('-') {
                Some(n) => n.to_string(),
                None => format!("-{number}"),
            };
            Some(format!("{head}' = {number} (relative){tail}"))
        };
        Self {
            reason: flip(&self.reason).unwrap_or_else(|| self.reason.clone()),
            ..self.clone()
        }
    }

    /// A verdict without numbers.
    pub fn bare(status: SecondOrderStatus, reason: impl Into<String>) -> Self {
        Self {
            status,
            min_eigenvalue: None,
            min_eigenvalue_error: None,
            null_dimension: None,
            reason: reason.into(),
            direction: None,
            double_switch: None,
        }
    }
}

/// Smallest `|σ_i'|` at a switching time (σ normalised to a largest `|σ|` of 1, per unit
/// time relative to `1/T`) and smallest sign margin away from switchings, below which the
/// strict bang-bang property counts as not met.
pub const STRICT_MARGIN: f64 = 1e-4;

/// Relative size (to the largest eigenvalue, at least 1) below which an eigenvalue of
/// the reduced Hessian counts as 0 (finite-difference round-off). An eigenvalue counts as
/// 0 too within its error, estimated as its change when the difference step is doubled:
/// near the mass matrix's bound the differences are far off (l = 0.6, (−6.283, −5.445):
/// the smallest eigenvalue read 3.6e-3 at one point, −1.3e-3 at a point 3e-9 away, and
/// 0.46 more with twice the step, at either tolerance, while T along its eigenvector
/// curves by 0.12; at the 150 comparison targets the change is at most 6e-4 of it).
pub const EIGEN_TOL: f64 = 1e-5;

/// The window within which two switchings of `u` count as simultaneous.
fn coincidence_window(u: &Relay) -> f64 {
    1e-9 + 1e-6 * u.t_final()
}

/// The double switching of `u`: (index among M1's switchings, index among M2's) of the
/// one pair that switch together (within `1e-9 + 1e-6·T`), `None` if no pair does; `Err`
/// where more than one does.
pub fn double_switch(u: &Relay) -> Result<Option<(usize, usize)>, String> {
    let w = coincidence_window(u);
    let mut pairs = Vec::new();
    for (i, &a) in u.switches(0).iter().enumerate() {
        for (j, &b) in u.switches(1).iter().enumerate() {
            if (a - b).abs() <= w {
                pairs.push((i, j));
            }
        }
    }
    match pairs[..] {
        [] => Ok(None),
        [p] => Ok(Some(p)),
        _ => {
            let at: Vec<String> = pairs
                .iter()
                .map(|&(i, _)| format!("{:.6}", u.switches(0)[i]))
                .collect();
            Err(format!(
                "M1 and M2 switch together more than once (t = {})",
                at.join(", ")
            ))
        }
    }
}

/// `σ_d'` (relative: σ normalised, time in units of `T`) at the switching `tau` from
/// the samples around it: the secant across it, or at a double switching the two
/// one-sided slopes (`σ_d(τ) = 0` at an extremal).
fn switching_slopes(
    samples: &[CostateSample],
    d: usize,
    tau: f64,
    w: f64,
    t_final: f64,
    double: bool,
) -> Option<Vec<f64>> {
    let a = samples.iter().rev().find(|s| s.t < tau - w)?;
    let b = samples.iter().find(|s| s.t > tau + w)?;
    Some(if double {
        vec![
            -a.sigma[d] / (tau - a.t) * t_final,
            b.sigma[d] / (b.t - tau) * t_final,
        ]
    } else {
        vec![(b.sigma[d] - a.sigma[d]) / (b.t - a.t) * t_final]
    })
}

/// The strict bang-bang property of relay `u` with the switching functions `samples`
/// (of its certificate), a double switching ([`double_switch`]) allowed: `Err` names the
/// first failure.
pub fn strict_bang_bang(u: &Relay, samples: &[CostateSample]) -> Result<(), String> {
    strict_with(u, samples, double_switch(u)?)
}

/// [`strict_bang_bang`] with `u`'s double switching (of [`double_switch`]) known.
fn strict_with(
    u: &Relay,
    samples: &[CostateSample],
    double: Option<(usize, usize)>,
) -> Result<(), String> {
    let t_final = u.t_final();
    let w = coincidence_window(u);
    for d in 0..2 {
        let sw = u.switches(d);
        for (k, &tau) in sw.iter().enumerate() {
            let at_double = double.is_some_and(|p| [p.0, p.1][d] == k);
            let Some(slopes) = switching_slopes(samples, d, tau, w, t_final, at_double) else {
                return Err(format!(
                    "no samples around the switching of M{} at t = {tau:.6}",
                    d + 1
                ));
            };
            if let Some(slope) = slopes.iter().find(|s| s.abs() < STRICT_MARGIN) {
                let side = if at_double {
                    " (one side of the double switching)"
                } else {
                    ""
                };
                return Err(format!(
                    "σ{}' = {slope:.2e} (relative) at its switching t = {tau:.6}{side}: not a simple zero",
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
    let checked = double_switch(u).and_then(|p| strict_with(u, samples, p).map(|()| p));
    let pair = match checked {
        Ok(p) => p,
        Err(why) => {
            return Ok(SecondOrder::bare(
                SecondOrderStatus::Inconclusive,
                format!("strict bang-bang property not met: {why}"),
            ));
        }
    };
    let double = pair.map(|(i, _)| DoubleSwitch {
        t: u.switches(0)[i],
        min_eigenvalues: None,
    });
    let bare = |status, reason: String| SecondOrder {
        double_switch: double,
        ..SecondOrder::bare(status, reason)
    };
    let dur = Durations::from_relay(u);
    let (_, j) = constraints(arm, e, &dur, opts.tol)?;
    let n = dur.len();
    let (rank, s_max) = rank_of(&j);
    if rank < 5 {
        return Ok(bare(
            SecondOrderStatus::Inconclusive,
            format!("the end conditions are not regular: Jacobian rank {rank} of 5"),
        ));
    }
    let null_dimension = n - rank;
    if null_dimension == 0 {
        let either = double.map_or(String::new(), |d| {
            format!(
                " (for either order of the double switching at t = {:.6})",
                d.t
            )
        });
        return Ok(SecondOrder {
            null_dimension: Some(0),
            ..bare(
                SecondOrderStatus::StrictLocalMinimum,
                format!(
                    "{n} arc durations for 5 conditions: the null space is {{0}}, so the strict bang-bang property suffices{either}"
                ),
            )
        });
    }
    let (mu, stationarity) = multipliers(&j, dur.d[0].len(), s_max);
    if stationarity > 1e-6 {
        return Ok(SecondOrder {
            null_dimension: Some(null_dimension),
            ..bare(
                SecondOrderStatus::Inconclusive,
                format!("not stationary in the switching times: |∇T + Jᵀμ| = {stationarity:.2e}"),
            )
        });
    }
    let at = Reduced {
        arm,
        e,
        dur: &dur,
        z: null_basis(&j, rank),
        mu,
        h: hessian_step(&dur),
        tol: opts.tol,
        null_dimension,
    };
    match (pair, double) {
        (Some(pair), Some(d)) => at.with_double_switch(&j, pair, d, u.switches(0)[pair.0]),
        _ => at.without_double_switch(),
    }
}

/// The rank of the end conditions' Jacobian `j` (singular values above `1e-8·s_max`), and
/// `s_max`.
fn rank_of(j: &DMatrix<f64>) -> (usize, f64) {
    let svd = j.clone().svd(false, false);
    let s_max = svd.singular_values.max().max(1e-300);
    let rank = svd
        .singular_values
        .iter()
        .filter(|&&v| v > 1e-8 * s_max)
        .count();
    (rank, s_max)
}

/// The multipliers of the end conditions, `∇T + Jᵀμ = 0` in least squares (`T` the sum of
/// the first `n0` durations, those of M1), and the residual `|∇T + Jᵀμ|`, which measures
/// stationarity.
fn multipliers(j: &DMatrix<f64>, n0: usize, s_max: f64) -> (DVector<f64>, f64) {
    let n = j.ncols();
    let g = DVector::from_fn(n, |k, _| if k < n0 { 1.0 } else { 0.0 });
    let mu = j
        .transpose()
        .svd(true, true)
        .solve(&(-&g), 1e-12 * s_max)
        .unwrap_or_else(|_| DVector::zeros(5));
    let stationarity = (&g + j.transpose() * &mu).norm();
    (mu, stationarity)
}

/// A stationary point of the switching-time problem with a null space of its constraints:
/// what the reduced Hessian is built from.
struct Reduced<'a> {
    arm: &'a Arm,
    e: &'a Endpoints,
    dur: &'a Durations,
    /// Basis of the null space of the constraint Jacobian.
    z: DMatrix<f64>,
    mu: DVector<f64>,
    /// Difference step.
    h: f64,
    tol: Tolerance,
    null_dimension: usize,
}

impl Reduced<'_> {
    /// The verdict of the reduced Hessian's eigenvalues (at steps `h` and `2h`, whose
    /// difference estimates the error).
    fn without_double_switch(&self) -> Result<SecondOrder, IntegrationError> {
        let (arm, e, dur, z, mu) = (self.arm, self.e, self.dur, &self.z, &self.mu);
        let hr = reduced_hessian(arm, e, dur, z, mu, self.h, self.tol)?;
        let hr2 = reduced_hessian(arm, e, dur, z, mu, 2.0 * self.h, self.tol)?;
        let v = Verdict::of(&hr, &hr2, z);
        let null_dimension = self.null_dimension;
        let reason = match v.status {
            SecondOrderStatus::StrictLocalMinimum => format!(
                "reduced Hessian positive definite on the {null_dimension}-dimensional null space{}",
                v.margin()
            ),
            SecondOrderStatus::NotAMinimum => format!(
                "the reduced Hessian has a negative eigenvalue: shifting the switchings along its eigenvector lowers T{}",
                v.margin()
            ),
            _ => format!(
                "the smallest eigenvalue of the reduced Hessian is 0 within round-off or its error{}",
                v.margin()
            ),
        };
        Ok(v.report(null_dimension, reason, None))
    }

    /// The verdict with the double switching `pair` (at `tau`) in either order: positive
    /// definite for both, or the order whose Hessian fails, its direction pointing into
    /// that order's side.
    fn with_double_switch(
        &self,
        j: &DMatrix<f64>,
        pair: (usize, usize),
        double: DoubleSwitch,
        tau: f64,
    ) -> Result<SecondOrder, IntegrationError> {
        let (arm, e, dur, z, mu) = (self.arm, self.e, self.dur, &self.z, &self.mu);
        let delta = delta_gradient(dur, pair);
        let [hrs, hrs2] =
            reduced_hessians_by_order(arm, e, dur, z, mu, j, &delta, self.h, self.tol)?;
        let vs = [0, 1].map(|k| Verdict::of(&hrs[k], &hrs2[k], z));
        let double = DoubleSwitch {
            min_eigenvalues: Some([vs[0].lam_min, vs[1].lam_min]),
            ..double
        };
        let k = named_order(&vs);
        let mut v = vs[k].clone();
        let into = if k == 0 { 1.0 } else { -1.0 };
        let along: f64 = v.direction.iter().zip(&delta).map(|(a, b)| a * b).sum();
        if along * into < 0.0 {
            v.direction.iter_mut().for_each(|x| *x = -*x);
        }
        let first = if k == 0 { "M1" } else { "M2" };
        let null_dimension = self.null_dimension;
        let reason = match v.status {
            SecondOrderStatus::StrictLocalMinimum => format!(
                "reduced Hessian positive definite on the {null_dimension}-dimensional null space for either order of the double switching at t = {tau:.6} (smallest eigenvalues {:.6e} with M1 first, {:.6e} with M2 first)",
                vs[0].lam_min, vs[1].lam_min
            ),
            SecondOrderStatus::NotAMinimum => format!(
                "with {first} switching first at the double switching t = {tau:.6}, the reduced Hessian has a negative eigenvalue: shifting the switchings along its eigenvector lowers T{}",
                v.margin()
            ),
            _ => format!(
                "with {first} switching first at the double switching t = {tau:.6}, the smallest eigenvalue of the reduced Hessian is 0 within round-off or its error{}",
                v.margin()
            ),
        };
        Ok(v.report(null_dimension, reason, Some(double)))
    }
}

/// The eigen-verdict on one reduced Hessian.
#[derive(Debug, Clone)]
struct Verdict {
    status: SecondOrderStatus,
    lam_min: f64,
    /// The estimated error of `lam_min`: its change with twice the difference step.
    error: f64,
    direction: Vec<f64>,
}

/// The smallest eigenvalue of a symmetric matrix.
fn smallest_eigenvalue(m: &DMatrix<f64>) -> f64 {
    m.clone()
        .symmetric_eigen()
        .eigenvalues
        .iter()
        .fold(f64::INFINITY, |a, &b| a.min(b))
}

impl Verdict {
    /// From the reduced Hessian `hr` on the null-space basis `z` (and `hr2`, the same by
    /// twice the difference step): positive definite, negative eigenvalue, or 0 within
    /// [`EIGEN_TOL`] or within the error of the smallest eigenvalue.
    fn of(hr: &DMatrix<f64>, hr2: &DMatrix<f64>, z: &DMatrix<f64>) -> Self {
        let eig = hr.clone().symmetric_eigen();
        let (k_min, &lam_min) = eig
            .eigenvalues
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .expect("null dimension > 0");
        let scale = eig.eigenvalues.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        let direction: Vec<f64> = (z * eig.eigenvectors.column(k_min))
            .iter()
            .copied()
            .collect();
        let error = (smallest_eigenvalue(hr2) - lam_min).abs();
        let band = (EIGEN_TOL * scale).max(error);
        let status = if lam_min > band {
            SecondOrderStatus::StrictLocalMinimum
        } else if lam_min < -band {
            SecondOrderStatus::NotAMinimum
        } else {
            SecondOrderStatus::Inconclusive
        };
        Self {
            status,
            lam_min,
            error,
            direction,
        }
    }

    /// The smallest eigenvalue and its error, for the reason.
    fn margin(&self) -> String {
        format!(
            " (smallest eigenvalue {:.3e}, its change with twice the difference step {:.1e})",
            self.lam_min, self.error
        )
    }

    fn report(
        self,
        null_dimension: usize,
        reason: String,
        double_switch: Option<DoubleSwitch>,
    ) -> SecondOrder {
        SecondOrder {
            status: self.status,
            min_eigenvalue: Some(self.lam_min),
            min_eigenvalue_error: Some(self.error),
            null_dimension: Some(null_dimension),
            reason,
            direction: Some(self.direction),
            double_switch,
        }
    }
}

/// The order (0: M1 first, 1: M2 first) whose verdict is the double switching's: one with
/// a negative eigenvalue, else one with a zero eigenvalue, else (both positive definite)
/// the one with the smaller.
fn named_order(vs: &[Verdict; 2]) -> usize {
    let named = |status| (0..2).find(|&k| vs[k].status == status);
    named(SecondOrderStatus::NotAMinimum)
        .or_else(|| named(SecondOrderStatus::Inconclusive))
        .unwrap_or(usize::from(vs[1].lam_min < vs[0].lam_min))
}

/// `∇δ` in arc durations (M1's, then M2's) of `δ = τ₂ − τ₁`, the time from M1's
/// switching `pair.0` to M2's `pair.1`: `δ > 0` where M1 switches first.
fn delta_gradient(dur: &Durations, pair: (usize, usize)) -> Vec<f64> {
    let n0 = dur.d[0].len();
    (0..dur.len())
        .map(|i| {
            if i < n0 {
                if i <= pair.0 { -1.0 } else { 0.0 }
            } else if i - n0 <= pair.1 {
                1.0
            } else {
                0.0
            }
        })
        .collect()
}

/// An orthonormal basis of the null space of `j` (rank `rank`), as columns.
fn null_basis(j: &DMatrix<f64>, rank: usize) -> DMatrix<f64> {
    let n = j.ncols();
    let eig = (j.transpose() * j).symmetric_eigen();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    DMatrix::from_fn(n, n - rank, |r, c| eig.eigenvectors[(r, order[c])])
}

/// The step of the reduced Hessian's differences.
fn hessian_step(dur: &Durations) -> f64 {
    1e-5 * dur.t_final().max(1.0)
}

/// The constraint Jacobian at the durations of `dur` moved by `s·v` (integrated at `tol`).
fn jacobian_along(
    arm: &Arm,
    e: &Endpoints,
    dur: &Durations,
    v: &DVectorView<f64>,
    s: f64,
    tol: Tolerance,
) -> Result<DMatrix<f64>, IntegrationError> {
    let p: Vec<f64> = dur
        .flat()
        .iter()
        .zip(v.iter())
        .map(|(a, b)| a + s * b)
        .collect();
    Ok(constraints(arm, e, &dur.with_flat(&p), tol)?.1)
}

/// `Zᵀ ∇²(μᵀc) Z` by central differences (step `h`) of the exact Jacobian (at `tol`)
/// along each column of Z.
fn reduced_hessian(
    arm: &Arm,
    e: &Endpoints,
    dur: &Durations,
    z: &DMatrix<f64>,
    mu: &DVector<f64>,
    h: f64,
    tol: Tolerance,
) -> Result<DMatrix<f64>, IntegrationError> {
    let k = z.ncols();
    let mut wz = DMatrix::zeros(dur.len(), k);
    for col in 0..k {
        let jp = jacobian_along(arm, e, dur, &z.column(col), h, tol)?;
        let jm = jacobian_along(arm, e, dur, &z.column(col), -h, tol)?;
        wz.set_column(col, &((jp - jm).transpose() * mu / (2.0 * h)));
    }
    Ok(projected(z, wz))
}

/// `Zᵀ W`, symmetrised.
fn projected(z: &DMatrix<f64>, w: DMatrix<f64>) -> DMatrix<f64> {
    let hr = z.transpose() * w;
    (&hr + hr.transpose()) * 0.5
}

/// [`reduced_hessian`] on either side of a double switching (`delta`: [`delta_gradient`]),
/// by steps `h` and `2h`: `[step][order]`, order 0 M1 first (`δ > 0`), 1 M2 first. The
/// problem is C² on each side only, so each column's derivative is the one-sided
/// second-order difference from that side, `(−3G(0) + 4G(±k) − G(±2k))/(±2k)` of
/// `G(s) = J(d + s z)ᵀμ` for `k = h, 2h` (each `G` integrated once, at `tol`); `j` is the
/// Jacobian at `dur`.
#[allow(clippy::too_many_arguments)]
fn reduced_hessians_by_order(
    arm: &Arm,
    e: &Endpoints,
    dur: &Durations,
    z: &DMatrix<f64>,
    mu: &DVector<f64>,
    j: &DMatrix<f64>,
    delta: &[f64],
    h: f64,
    tol: Tolerance,
) -> Result<[[DMatrix<f64>; 2]; 2], IntegrationError> {
    let k = z.ncols();
    let g0 = j.transpose() * mu;
    let steps = [h, 2.0 * h];
    let zero = || DMatrix::zeros(dur.len(), k);
    let mut wz = [[zero(), zero()], [zero(), zero()]];
    for col in 0..k {
        let g_at = |s: f64| -> Result<DVector<f64>, IntegrationError> {
            Ok(jacobian_along(arm, e, dur, &z.column(col), s, tol)?.transpose() * mu)
        };
        // G at ±h, ±2h, ±4h: the two steps share ±2h.
        let mut g = Vec::with_capacity(6);
        for side in [1.0, -1.0] {
            for m in [1.0, 2.0, 4.0] {
                g.push(g_at(side * m * h)?);
            }
        }
        // Along +z, δ grows where z·∇δ ≥ 0: the forward difference is then M1 first's.
        let dz: f64 = delta.iter().enumerate().map(|(i, a)| a * z[(i, col)]).sum();
        for (n, &hk) in steps.iter().enumerate() {
            let one_sided = |side: usize| {
                let s = if side == 0 { 1.0 } else { -1.0 };
                (-3.0 * &g0 + 4.0 * &g[3 * side + n] - &g[3 * side + n + 1]) / (2.0 * s * hk)
            };
            let (forward, backward) = (one_sided(0), one_sided(1));
            let (m1_first, m2_first) = if dz >= 0.0 {
                (forward, backward)
            } else {
                (backward, forward)
            };
            wz[n][0].set_column(col, &m1_first);
            wz[n][1].set_column(col, &m2_first);
        }
    }
    Ok(wz.map(|w| w.map(|w| projected(z, w))))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn relay(m1: Vec<f64>, m2: Vec<f64>) -> Relay {
        Relay::new([2.0, 1.0], [1, -1], [m1, m2], 2.0).unwrap()
    }

    #[test]
    fn a_double_switching_is_one_pair_within_the_window() {
        assert_eq!(double_switch(&relay(vec![1.0], vec![0.5, 1.5])), Ok(None));
        // Within 1e-9 + 1e-6·T of each other: M1's 0th and M2's 1st.
        let u = relay(vec![1.0], vec![0.5, 1.0 + 1.5e-6, 1.5]);
        assert_eq!(double_switch(&u), Ok(Some((0, 1))));
        assert_eq!(
            double_switch(&relay(vec![1.0], vec![0.5, 1.0 + 3e-6])),
            Ok(None)
        );
        let two = double_switch(&relay(vec![0.5, 1.0], vec![0.5, 1.0]));
        assert!(two.unwrap_err().contains("more than once"));
    }

    #[test]
    fn the_verdict_of_a_double_switching_is_its_worse_order() {
        let v = |status, lam_min| Verdict {
            status,
            lam_min,
            error: 0.0,
            direction: vec![1.0],
        };
        use SecondOrderStatus::{Inconclusive, NotAMinimum, StrictLocalMinimum};
        let order = |a, b| named_order(&[a, b]);
        assert_eq!(
            order(v(StrictLocalMinimum, 2.0), v(StrictLocalMinimum, 1.0)),
            1
        );
        assert_eq!(
            order(v(StrictLocalMinimum, 1.0), v(StrictLocalMinimum, 1.0)),
            0
        );
        // A zero eigenvalue on a larger scale outranks a small positive one.
        assert_eq!(order(v(StrictLocalMinimum, 1e-3), v(Inconclusive, 1e-2)), 1);
        assert_eq!(order(v(Inconclusive, 0.0), v(NotAMinimum, -1.0)), 1);
        assert_eq!(order(v(NotAMinimum, -0.1), v(NotAMinimum, -1.0)), 0);
    }

    #[test]
    fn delta_is_the_m2_switching_time_minus_the_m1_one() {
        // Arcs: M1 [0.4, 0.6 | 1.0], M2 [0.2, 0.8 | 1.0]; M1's 1st switching (t = 1.0)
        // against M2's 1st (t = 1.0): δ = τ₂ − τ₁ = (d₂₀ + d₂₁) − (d₁₀ + d₁₁).
        let dur = Durations::from_relay(&relay(vec![0.4, 1.0], vec![0.2, 1.0]));
        assert_eq!(
            delta_gradient(&dur, (1, 1)),
            vec![-1.0, -1.0, 0.0, 1.0, 1.0, 0.0]
        );
    }
}
