//! The switching-time problem of a relay structure: the arc durations of both drives as
//! unknowns, the end conditions (3.2) and `Σ d₁ = Σ d₂` as constraints, with their exact
//! Jacobian from the variational equations. Shared by the optimisation (`sto`) and the
//! second-order test (`second_order`).

use nalgebra::{DMatrix, DVector};

use crate::control::Relay;
use crate::integrate::{self, IntegrationError, Tolerance};
use crate::model::{Arm, Endpoints, State};

/// Arc durations of both drives and the fixed first signs.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Durations {
    pub(crate) first: [i8; 2],
    pub(crate) limits: [f64; 2],
    pub(crate) d: [Vec<f64>; 2],
}

impl Durations {
    pub(crate) fn from_relay(u: &Relay) -> Self {
        let d = std::array::from_fn(|i| {
            let mut prev = 0.0;
            let mut out: Vec<f64> = u
                .switches(i)
                .iter()
                .map(|&s| {
                    let v = s - prev;
                    prev = s;
                    v
                })
                .collect();
            out.push(u.t_final() - prev);
            out
        });
        Self {
            first: u.first_sign(),
            limits: u.limits(),
            d,
        }
    }

    pub(crate) fn t_final(&self) -> f64 {
        self.d[0].iter().sum()
    }

    pub(crate) fn len(&self) -> usize {
        self.d[0].len() + self.d[1].len()
    }

    pub(crate) fn flat(&self) -> Vec<f64> {
        self.d[0].iter().chain(&self.d[1]).copied().collect()
    }

    pub(crate) fn with_flat(&self, v: &[f64]) -> Self {
        let n0 = self.d[0].len();
        Self {
            first: self.first,
            limits: self.limits,
            d: [v[..n0].to_vec(), v[n0..].to_vec()],
        }
    }

    /// The relay: M2's switches clamped into `[0, T]` (the constraint `Σ d₂ = T` makes
    /// that a no-op at feasible points).
    pub(crate) fn relay(&self) -> Relay {
        let t = self.t_final().max(0.0);
        let switches = std::array::from_fn(|i| {
            let mut acc = 0.0;
            let n = self.d[i].len() - 1;
            self.d[i][..n]
                .iter()
                .map(|v| {
                    acc += v.max(0.0);
                    acc.min(t)
                })
                .collect()
        });
        Relay::new(self.limits, self.first, switches, t).expect("ordered by construction")
    }
}

/// Constraint values `c` (5) and Jacobian `J` (5 × n) at `dur`: the end state's miss
/// times [`Endpoints::orientation`] (mirrored targets give the same `c` and `J`), and
/// `T₁ − T₂`, the drives' total durations.
pub(crate) fn constraints(
    arm: &Arm,
    e: &Endpoints,
    dur: &Durations,
    tol: Tolerance,
) -> Result<(DVector<f64>, DMatrix<f64>), IntegrationError> {
    let u = dur.relay();
    let s = integrate::sensitivity(arm, e.x0(), &u, tol)?;
    let xf = e.x_target();
    let n0 = dur.d[0].len();
    let n = dur.len();
    let mut c = DVector::zeros(5);
    let o = e.orientation();
    for i in 0..4 {
        c[i] = o * (s.x_final[i] - xf[i]);
    }
    c[4] = dur.d[0].iter().sum::<f64>() - dur.d[1].iter().sum::<f64>();
    let mut j = DMatrix::zeros(5, n);
    // ∂x(T)/∂d_{i,k} = Σ_{switches j ≥ k of drive i} ∂x/∂τ_{i,j} (+ ∂x/∂T for drive 1).
    for drive in 0..2 {
        let sw = &s.d_switch[drive];
        let offset = if drive == 0 { 0 } else { n0 };
        let arcs = dur.d[drive].len();
        let mut acc: State = if drive == 0 { s.d_final_time } else { [0.0; 4] };
        for k in (0..arcs).rev() {
            if k < sw.len() {
                for r in 0..4 {
                    acc[r] += sw[k][r];
                }
            }
            for r in 0..4 {
                j[(r, offset + k)] = o * acc[r];
            }
            j[(4, offset + k)] = if drive == 0 { 1.0 } else { -1.0 };
        }
    }
    Ok((c, j))
}
