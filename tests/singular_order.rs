//! The order of the singular arcs that the relay search approaches, measured from the model
//! equations alone: `σ_d`'s time derivatives along the state–costate flow with the torques
//! held, by finite differences of an RK4 integration (no code of regionmap's singular-arc
//! solver). On an arc of order 1, `σ_d'' = A + B·M_d` with `B ≠ 0` gives the singular torque
//! `−A/B`; on an arc of order 2, `B ≡ 0` and `σ_d'''' = A₄ + B₄·M_d` gives it.
//!
//! - l = 0.5, (1, −3): M1's switchings bunch where regionmap computes a singular arc of M1
//!   (order 1). The independent order-1 torque at the bunch must lie in the arc's torque range.
//! - l = 0.5, (−2.513274, −5.654867): M2's switchings bunch up to T and the search ends short.
//!   There `∂σ2''/∂M2` nearly vanishes, `∂σ2''''/∂M2 < 0` (the generalised Legendre–Clebsch
//!   condition of order 2) and the order-2 torque is admissible and close to the bunch's mean
//!   torque: an arc of order 2, whose junctions with bang arcs chatter — not a relay control
//!   with finitely many switchings, and not the order-1 arc regionmap computes.
//!   regionmap's own reading of the bunch (`optimal::bunch`, exact derivatives) must name
//!   it so (`order2_singular_arc`), with the same torques.
//! - l = 0.5, (0.628319, −2π): the best relay's M1 switchings bunch up to T, of order 1 by
//!   the independent derivatives; regionmap must not call it order 2, and its order-1
//!   torques must agree.

use regionmap::control::Relay;
use regionmap::model::dynamics::switching_function;
use regionmap::model::{Arm, Endpoints};
use regionmap::optimal;
use regionmap::status::ShortReason;

mod common;

use common::{Z, costate_advance as advance};

fn sigma(arm: &Arm, z: &Z, d: usize) -> f64 {
    switching_function(arm, &[z[0], z[1], z[2], z[3]], &[z[4], z[5], z[6], z[7]], d)
}

/// `(σ_d'', σ_d'''')` along the flow with `m` held, by central differences of step `h`;
/// `σ_d''` Richardson-extrapolated from steps `h` and `h/2` (its `O(h²)` error put the
/// order-1 torque off by 3e-3 of it where that torque is large; `σ_d''''` at step `h`
/// alone, as a smaller step would amplify its rounding by 16).
fn derivatives(arm: &Arm, z: &Z, m: [f64; 2], d: usize, h: f64) -> (f64, f64) {
    let at = |k: f64| sigma(arm, &advance(arm, z, m, k), d);
    let s: Vec<f64> = (-2..=2).map(|k| at(k as f64 * h)).collect();
    let d2 = (s[1] - 2.0 * s[2] + s[3]) / (h * h);
    let d4 = (s[0] - 4.0 * s[1] + 6.0 * s[2] - 4.0 * s[3] + s[4]) / h.powi(4);
    let g = 0.5 * h;
    let d2_half = (at(-g) - 2.0 * s[2] + at(g)) / (g * g);
    ((4.0 * d2_half - d2) / 3.0, d4)
}

/// At the middle of every arc of `u` on `[from, to]`: `(t, B, M*₁, B₄, M*₂)` of drive `d`,
/// with `B = ∂σ_d''/∂M_d`, `B₄ = ∂σ_d''''/∂M_d` and the order-1 and order-2 singular torques.
fn probe(
    arm: &Arm,
    e: &Endpoints,
    u: &Relay,
    lambda0: [f64; 4],
    d: usize,
    from: f64,
    to: f64,
) -> Vec<[f64; 5]> {
    let x0 = e.x0();
    let mut z: Z = [
        x0[0], x0[1], x0[2], x0[3], lambda0[0], lambda0[1], lambda0[2], lambda0[3],
    ];
    let (mut now, mut out) = (0.0, Vec::new());
    for w in u.boundaries().windows(2) {
        let (mid, m) = (0.5 * (w[0] + w[1]), u.torque(0.5 * (w[0] + w[1])));
        z = advance(arm, &z, m, mid - now);
        now = mid;
        if (from..=to).contains(&mid) {
            let h = 0.005f64.min(0.25 * (w[1] - w[0]));
            let at = |v: f64| {
                let mut mv = m;
                mv[d] = v;
                derivatives(arm, &z, mv, d, h)
            };
            let ((a2, a4), (c2, c4)) = (at(0.0), at(1.0));
            let (b2, b4) = (c2 - a2, c4 - a4);
            out.push([mid, b2, -a2 / b2, b4, -a4 / b4]);
        }
        z = advance(arm, &z, m, w[1] - now);
        now = w[1];
    }
    out
}

/// The optimum at `target`, l = 0.5, 61×61 lattice.
fn optimum(target: [f64; 2]) -> (Arm, Endpoints, regionmap::optimal::Optimum) {
    // The relay search as it stops at 12 switchings (without going on along an order-2
    // arc: tests/chatter.rs), whose bunches are read here.
    let (arm, problem) = common::l05_grid61(0);
    let o = problem
        .solve_optimal(target)
        .unwrap()
        .analysis
        .unwrap()
        .optimum
        .unwrap();
    (arm, Endpoints::from_origin(target), o)
}

#[test]
fn the_order_1_torque_at_an_m1_bunch_lies_in_the_computed_singular_arc() {
    let (arm, e, o) = optimum([1.0, -3.0]);
    let arc = &o
        .singular
        .as_ref()
        .expect("a singular arc of M1")
        .control
        .arc;
    assert_eq!(arc.drive, 1);
    let rows = probe(
        &arm,
        &e,
        &o.control,
        o.certificate.lambda0,
        0,
        arc.t_entry,
        arc.t_exit,
    );
    assert!(rows.len() >= 3, "{rows:?}");
    let [lo, hi] = arc.torque_range;
    for r in &rows {
        println!("t {:.4}: B {:+.3e}, M1* (order 1) {:+.4}", r[0], r[1], r[2]);
        assert!(r[1] > 0.1, "Kelley coefficient {r:?}");
        assert!(
            r[2] >= lo - 0.05 && r[2] <= hi + 0.05,
            "{r:?} outside [{lo}, {hi}]"
        );
    }
}

#[test]
fn an_m2_bunch_up_to_t_approaches_a_singular_arc_of_order_2() {
    let (arm, e, o) = optimum([-2.5132741228718345, -5.654866776461628]);
    assert!(!o.certificate.status.is_certified(), "{:?}", o.note);
    let u = &o.control;
    let sw = u.switches(1);
    // The bunch: from the third switching of M2 to T (its pulses are 0.02–0.04 wide).
    let (from, to) = (sw[2], u.t_final());
    let rows = probe(&arm, &e, u, o.certificate.lambda0, 1, from, to);
    assert!(rows.len() >= 6, "{rows:?}");
    // The relay's mean torque of M2 over the bunch.
    let cuts: Vec<f64> = std::iter::once(from)
        .chain(sw[3..].iter().copied())
        .chain([to])
        .collect();
    let mean = cuts
        .windows(2)
        .map(|w| u.torque(0.5 * (w[0] + w[1]))[1] * (w[1] - w[0]))
        .sum::<f64>()
        / (to - from);
    // The arcs inside the bunch (the last one meets T and the finite differences there
    // reach past it).
    let inner = &rows[..rows.len() - 1];
    let mut m2: Vec<f64> = inner.iter().map(|r| r[4]).collect();
    m2.sort_by(f64::total_cmp);
    let median = m2[m2.len() / 2];
    for r in inner {
        println!(
            "t {:.4}: B {:+.2e}, M2* (order 1) {:+.3e}; B4 {:+.3e}, M2* (order 2) {:+.4}",
            r[0], r[1], r[2], r[3], r[4]
        );
        assert!(r[1].abs() <= 1e-3 * r[3].abs(), "not of order 2: {r:?}");
        assert!(
            r[3] < 0.0,
            "Legendre–Clebsch condition of order 2 fails: {r:?}"
        );
        assert!(
            r[4] > -1.0 && r[4] < 0.0,
            "order-2 torque not admissible: {r:?}"
        );
    }
    println!("order-2 torque median {median:.4}, the relay's mean torque on the bunch {mean:.4}");
    assert!((median - mean).abs() <= 0.15, "{median} vs {mean}");
    // regionmap's own reading of the bunch (exact derivatives) names the same arc.
    assert_eq!(o.short, Some(ShortReason::OrderTwoArc), "{:?}", o.note);
    let b = o.bunch.as_ref().expect("the bunch");
    assert_eq!((b.drive, b.order), (2, 2));
    assert_eq!(b.from, from);
    assert_eq!(b.to, to);
    assert_eq!(b.samples, inner.len());
    agrees(b.torque_range, inner.iter().map(|r| r[4]));
}

/// `range` is the smallest and largest of `values`, within 2e-3 (the finite differences with
/// steps up to 0.005 are good to about 5e-4 there; with 0.02, to 8e-3).
fn agrees(range: [f64; 2], values: impl Iterator<Item = f64>) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    println!("regionmap {range:?}, independent [{lo}, {hi}]");
    assert!((range[0] - lo).abs() <= 2e-3 && (range[1] - hi).abs() <= 2e-3);
}

#[test]
fn an_m1_bunch_of_order_1_is_not_called_order_2_and_mirrors() {
    // l = 0.5, (π/5, −2π): the best relay control's M1 switchings bunch up to T (order 1);
    // the optimum there has a short singular arc of M1, which the relays approach. The
    // relay's bunch, as regionmap reads it from the relay's own certificate:
    let target = [0.6283185307179586, -std::f64::consts::TAU];
    let (arm, e, o) = optimum(target);
    assert!(o.singular.is_some(), "{:?}", o.note);
    let (b, lambda0) = relay_bunch(&arm, &e, &o.control);
    assert_eq!((b.drive, b.order), (1, 1));
    let rows = probe(&arm, &e, &o.control, lambda0, 0, b.from, b.to);
    // Every arc of the bunch is sampled but the last where the bunch runs up to T.
    let inner = &rows[..rows.len() - usize::from(b.up_to_t)];
    assert_eq!(inner.len(), b.samples);
    for r in inner {
        println!("t {:.4}: B {:+.3e}, M1* (order 1) {:+.4}", r[0], r[1], r[2]);
        assert!(r[1].abs() > 0.1, "of order 1: {r:?}");
    }
    agrees(b.order_one_torque_range, inner.iter().map(|r| r[2]));
    // The central symmetry: the mirrored target, the mirrored bunch.
    let (_, me, m) = optimum([-target[0], -target[1]]);
    let (mb, _) = relay_bunch(&arm, &me, &m.control);
    assert_eq!((mb.drive, mb.order, mb.samples), (1, 1, b.samples));
    let [lo, hi] = b.order_one_torque_range;
    let [mlo, mhi] = mb.order_one_torque_range;
    assert!(
        (mlo + hi).abs() <= 1e-6 && (mhi + lo).abs() <= 1e-6,
        "{mb:?} vs {b:?}"
    );
}

/// The bunch of relay `u` as regionmap reads it ([`optimal::bunch`]) from `u`'s own
/// certificate, and that certificate's `λ(0)`.
fn relay_bunch(arm: &Arm, e: &Endpoints, u: &Relay) -> (optimal::Bunch, [f64; 4]) {
    let opts = optimal::OptimumOptions::default();
    let c = optimal::certify(arm, e, u, &opts.certify).unwrap();
    let b = optimal::bunch(arm, e, u, &c, opts.tol)
        .unwrap()
        .expect("a bunch");
    (b, c.lambda0)
}
