//! What a bunch of switchings approaches, where the relay search ends short of an extremal.
//!
//! On a singular arc of drive `d` of order 1, `σ_d'' = A + B·M_d` with the Kelley
//! coefficient `B ≠ 0`; regionmap computes those arcs. On an arc of order 2, `B` vanishes
//! and `σ_d'''' = A₄ + B₄·M_d` gives the torque `−A₄/B₄`; the generalised Legendre–Clebsch
//! condition of order 2 is `B₄ ≤ 0` (σ = ∂H/∂M, H maximised). Bang arcs cannot join such
//! an arc in finitely many switchings where its torque is inside the bounds: the
//! junctions chatter (Fuller's phenomenon), and relay controls with ever more switchings
//! only approach it. The coefficients are exact (nested dual numbers) at the middle of
//! every arc of the bunch, on the relay control's own state–costate flow.

use super::certificate::Certificate;
use std::ops::{Add, Div, Mul, Neg, Sub};

use super::singular::{ZFlow, affine_root, cluster, sigma_d4, singular_torque, z_options};
use crate::control::Relay;
use crate::integrate::dop853::{self, Flow};
use crate::integrate::{IntegrationError, Tolerance};
use crate::model::dynamics::Scalar;
use crate::model::{Arm, Endpoints};
use crate::status::BunchKey;

/// `|B|` at most this share of the smallest `|B₄|` counts as a vanishing order-1
/// coefficient. On an arc of order 2, `B` vanishes with σ_d, and on the bunch it is of the
/// size of σ_d (below 3e-5, 2.6e-6 of `|B₄|` at most, on the 118 such bunches of the
/// l = 0.5 61×61 grid); on the 14 order-1 bunches there it is 0.27 to 1.03, more than 1/61
/// of `|B₄|`.
pub const ORDER_TWO_RTOL: f64 = 1e-3;

/// The derivatives' torque coefficients of one drive over a bunch of its switchings.
#[derive(Debug, Clone, PartialEq)]
pub struct Bunch {
    /// The drive, 1 or 2.
    pub drive: usize,
    /// First switching of the bunch.
    pub from: f64,
    /// Its last switching, or T where the bunch runs up to T.
    pub to: f64,
    /// The bunch runs up to T (`to` is T): the drive chatters into the target.
    pub up_to_t: bool,
    /// The arcs sampled (one point at the middle of each; not the last arc, where the
    /// bunch runs up to T).
    pub samples: usize,
    /// Largest `|∂σ_d''/∂M_d|` (the order-1 Kelley coefficient), λ normalised to `H = 1`.
    pub order_one_max: f64,
    /// Smallest and largest order-1 torque `−A/B` (unclamped).
    pub order_one_torque_range: [f64; 2],
    /// Smallest and largest `B₄ = ∂σ_d''''/∂M_d`.
    pub order_two_range: [f64; 2],
    /// Smallest and largest order-2 torque `−A₄/B₄` (unclamped).
    pub torque_range: [f64; 2],
    /// The drive's torque bound.
    pub limit: f64,
    /// 2 where the coefficients show an arc of order 2 (`|B|` within [`ORDER_TWO_RTOL`]
    /// of the smallest `|B₄|`, `B₄ < 0` throughout, the order-2 torque strictly inside
    /// `±limit`), else 1.
    pub order: u8,
}

impl Bunch {
    /// The bunch of the mirrored relay `M → −M` (from the start (0, 0)): the torques'
    /// ranges negated, the Kelley coefficients (`σ` and `M` both flip) the same.
    pub fn mirrored(&self) -> Self {
        let neg = |r: [f64; 2]| [-r[1], -r[0]];
        Self {
            order_one_torque_range: neg(self.order_one_torque_range),
            torque_range: neg(self.torque_range),
            ..self.clone()
        }
    }

    /// The rule of `order` 2.
    fn is_order_two(&self) -> bool {
        let limit = self.limit;
        let [b4_lo, b4_hi] = self.order_two_range;
        let [lo, hi] = self.torque_range;
        self.samples > 0
            && b4_hi < 0.0
            && self.order_one_max <= ORDER_TWO_RTOL * b4_hi.abs()
            && -limit < lo
            && hi < limit
            && b4_lo.is_finite()
    }

    /// The bunch's name in the grid CSV's `T_opt_bunch` column: the drive and order,
    /// `_to_T` where it runs up to T (`M2_order2`, `M2_order2_to_T`, `M1_order1`, …).
    ///
    /// ```
    /// # use regionmap::optimal::Bunch;
    /// # let b = |drive, order, up_to_t| Bunch { drive, from: 1.0, to: 2.0, up_to_t, samples: 3,
    /// #     order_one_max: 0.0, order_one_torque_range: [0.0; 2], order_two_range: [-1.0; 2],
    /// #     torque_range: [0.0; 2], limit: 1.0, order };
    /// assert_eq!(b(2, 2, true).key().to_string(), "M2_order2_to_T");
    /// assert_eq!(b(1, 1, false).key().to_string(), "M1_order1");
    /// ```
    pub fn key(&self) -> BunchKey {
        BunchKey {
            drive: self.drive,
            order: self.order,
            up_to_t: self.up_to_t,
        }
    }

    /// One clause for a note: where the bunch lies and what its coefficients say.
    pub fn describe(&self) -> String {
        let (d, limit) = (self.drive, self.limit);
        let head = format!(
            "M{d}'s switchings bunch on [{:.4}, {:.4}]",
            self.from, self.to
        );
        if self.order == 2 {
            format!(
                "{head}: ∂σ{d}''/∂M{d} vanishes there (≤ {:.1e}), ∂σ{d}''''/∂M{d} in [{:.3}, {:.3}] \
                 (Legendre–Clebsch of order 2 holds), order-2 torque {:.4} … {:.4}",
                self.order_one_max,
                self.order_two_range[0],
                self.order_two_range[1],
                self.torque_range[0],
                self.torque_range[1]
            )
        } else {
            format!(
                "{head}: of order 1 (|∂σ{d}''/∂M{d}| up to {:.3}), order-1 torque {:.4} … {:.4} \
                 (bound ±{limit})",
                self.order_one_max, self.order_one_torque_range[0], self.order_one_torque_range[1]
            )
        }
    }
}

/// `f64` under another name: the order-2 coefficients nest dual numbers four deep, and
/// on their own base type none of those instantiations of the dynamics is shared with the
/// hot paths on `f64` (shared, they cost the optimal sweep 7–10 % through the compiler's
/// inlining; measured at l = 0.5, 61×61).
#[derive(Debug, Clone, Copy)]
struct Apart(f64);

macro_rules! apart_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for Apart {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                Apart(self.0 $op o.0)
            }
        }
    };
}
apart_op!(Add, add, +);
apart_op!(Sub, sub, -);
apart_op!(Mul, mul, *);
apart_op!(Div, div, /);

impl Neg for Apart {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Apart(-self.0)
    }
}

impl Scalar for Apart {
    #[inline(always)]
    fn cst(v: f64) -> Self {
        Apart(v)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.0.sin_cos();
        (Apart(s), Apart(c))
    }
}

/// The torque of drive `d` that makes `σ_d'''' = A₄ + B₄·M_d` vanish (the torques held
/// along the flow; exact on an arc of order 2, where `σ_d''` and `σ_d'''` do not depend
/// on `M_d`), and `B₄ = ∂σ_d''''/∂M_d`.
fn order_two_torque(arm: &Arm, z: &[f64; 8], m: [f64; 2], d: usize) -> (f64, f64) {
    let za = z.map(Apart);
    affine_root(|md| {
        let mut mm = m;
        mm[d] = md;
        sigma_d4(arm, &za, &mm.map(Apart), d).0
    })
}

/// The bunch of switchings of the drive where the certificate `c` of `u` finds its
/// largest violation, with the torque coefficients at the middle of each of its arcs.
/// `None` where that drive has no bunch (gaps below `0.1·T`) or `H(0) ≤ 0`.
///
/// ```
/// use regionmap::{optimal, pipeline::Problem};
/// // At l = 0.5, target (−2.513274, −5.654867), M2's switchings bunch up to T.
/// let problem = Problem::builder()
///     .arm(regionmap::model::Arm::paper().with_l(0.5).unwrap())
///     .grid(61)
///     .build()
///     .unwrap();
/// let o = problem
///     .solve_optimal([-2.5132741228718345, -5.654866776461628])
///     .unwrap()
///     .analysis
///     .unwrap()
///     .optimum
///     .unwrap();
/// let b = o.bunch.as_ref().unwrap();
/// assert_eq!(b.drive, 2);
/// assert_eq!(b.order, 2);
/// ```
pub fn bunch(
    arm: &Arm,
    e: &Endpoints,
    u: &Relay,
    c: &Certificate,
    tol: Tolerance,
) -> Result<Option<Bunch>, IntegrationError> {
    let Some((drive, at)) = c.violation_at else {
        return Ok(None);
    };
    let d = drive - 1;
    let Some((lo, hi)) = cluster(u, d, at) else {
        return Ok(None);
    };
    if c.hamiltonian.is_nan() || c.hamiltonian <= 0.0 {
        return Ok(None);
    }
    let sw = u.switches(d);
    let t_final = u.t_final();
    let from = sw[lo];
    let up_to_t = hi + 1 == sw.len() && t_final - sw[hi] < 0.1 * t_final;
    let to = if up_to_t { t_final } else { sw[hi] };
    let x0 = e.x0();
    let lam = c.lambda0.map(|v| v / c.hamiltonian);
    let mut z = [x0[0], x0[1], x0[2], x0[3], lam[0], lam[1], lam[2], lam[3]];
    let mut b = Bunch {
        drive,
        from,
        to,
        up_to_t,
        samples: 0,
        order_one_max: 0.0,
        order_one_torque_range: [f64::INFINITY, f64::NEG_INFINITY],
        order_two_range: [f64::INFINITY, f64::NEG_INFINITY],
        torque_range: [f64::INFINITY, f64::NEG_INFINITY],
        limit: u.limits()[d],
        order: 1,
    };
    let (mut now, mut h) = (0.0, 0.0);
    let mut advance = |z: &mut [f64; 8], to: f64, m: [f64; 2]| -> Result<(), IntegrationError> {
        if to > now {
            let rhs = ZFlow::held(arm, m);
            let end = dop853::integrate(
                &rhs,
                now,
                *z,
                to,
                z_options(tol, h),
                false,
                |_, _, _, _, _| Flow::Continue,
            )?;
            (*z, h, now) = (end.y, end.h_next, to);
        }
        Ok(())
    };
    for w in u.boundaries().windows(2) {
        let mid = 0.5 * (w[0] + w[1]);
        let m = u.torque(mid);
        // Not the arc that ends at T: B₄ tends to 0 there and −A₄/B₄ is undetermined.
        if w[0] >= from && w[1] <= to && w[1] < t_final {
            advance(&mut z, mid, m)?;
            let (torque1, kelley) = singular_torque(arm, &z, m, d);
            let (torque, b4) = order_two_torque(arm, &z, m, d);
            b.samples += 1;
            b.order_one_max = b.order_one_max.max(kelley.abs());
            let r = b.order_one_torque_range;
            b.order_one_torque_range = [r[0].min(torque1), r[1].max(torque1)];
            b.order_two_range = [b.order_two_range[0].min(b4), b.order_two_range[1].max(b4)];
            b.torque_range = [b.torque_range[0].min(torque), b.torque_range[1].max(torque)];
        }
        advance(&mut z, w[1], m)?;
    }
    if b.is_order_two() {
        b.order = 2;
    }
    Ok(Some(b))
}
