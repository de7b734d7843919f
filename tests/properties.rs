//! Property tests (proptest): the validators accept exactly what their rules say and never
//! panic; random valid arms and targets give answers that re-simulate, or a named status.

use proptest::prelude::*;
use regionmap::integrate;
use regionmap::model::{Arm, Endpoints};
use regionmap::pipeline::{Options, Problem};
use regionmap::status::PointStatus;

/// Any f64, with the edges and the extremes more often than uniform bits give them.
fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        prop::num::f64::ANY,
        -1e5..1e5f64,
        -2.0..200.0f64,
        Just(0.0),
        Just(-0.0),
        Just(f64::INFINITY),
        Just(f64::NAN),
        Just(1e-4),
        Just(1e4),
        Just(1e-3),
        Just(1e3),
        Just(100.0),
    ]
}

/// The rules of `Arm::new`, written again from the README's table.
fn arm_rules(i1: f64, i2: f64, l: f64, m: f64) -> bool {
    let finite = [i1, i2, l, m].iter().all(|v| v.is_finite());
    finite
        && (0.0..=1e4).contains(&i1)
        && (1e-4..=1e4).contains(&i2)
        && (0.0..=100.0).contains(&l)
        && (1e-3..=1e3).contains(&m)
        && (i1 + 1.0) * i2 > l * l
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn arm_validation_accepts_exactly_its_rules(
        i1 in any_f64(), i2 in any_f64(), l in any_f64(), m in any_f64()
    ) {
        prop_assert_eq!(Arm::new(i1, i2, l, m).is_ok(), arm_rules(i1, i2, l, m));
    }

    #[test]
    fn option_validation_accepts_exactly_its_rules(
        tol in any_f64(), grid in 0usize..3000, extent in any_f64(), max_iter in 0usize..2000
    ) {
        let o = Options { tol, grid, extent, max_iter, ..Options::default() };
        let rules = (1e-14..=1e-9).contains(&tol)
            && (2..=2001).contains(&grid)
            && (f64::MIN_POSITIVE..=4.0 * std::f64::consts::PI).contains(&extent)
            && max_iter <= 1000;
        prop_assert_eq!(o.validate().is_ok(), rules);
    }

    #[test]
    fn angle_pairs_parse_back_and_garbage_is_refused_without_panic(
        a in -1e6..1e6f64, b in -1e6..1e6f64, junk in ".{0,20}"
    ) {
        let parsed = regionmap::cli::args::parse_pair(&format!(" {a} , {b} ")).unwrap();
        prop_assert_eq!(parsed, [a, b]);
        let _ = regionmap::cli::args::parse_pair(&junk);
        let _ = regionmap::cli::args::number::<f64>(&junk);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Random valid arms and targets: an `ok` answer meets its end conditions when its
    /// control is re-simulated here at a tighter tolerance; anything else is a named
    /// status. Never a panic.
    #[test]
    fn every_ok_answer_re_simulates_or_the_status_names_why_not(
        i1 in 0.0..3.0f64, i2 in 0.05..3.0f64, l in 0.0..1.0f64, m in 0.3..5.0f64,
        t1 in -3.0..3.0f64, t2 in -3.0..3.0f64,
    ) {
        prop_assume!((i1 + 1.0) * i2 > 1.05 * l * l);
        let arm = Arm::new(i1, i2, l, m).unwrap();
        let p = Problem::builder().arm(arm).grid(21).extent(3.2).build().unwrap();
        let t = p.solve([t1, t2]).unwrap();
        match t.answer.best() {
            Some(best) => {
                prop_assert_eq!(t.answer.status(), PointStatus::Ok);
                let u = best.mode.relay(&arm, best.times).unwrap();
                let e = Endpoints { start: [0.0, 0.0], target: [t1, t2] };
                let x = integrate::final_state(&arm, e.x0(), &u, integrate::Tolerance::uniform(1e-13)).unwrap();
                let xt = e.x_target();
                let err = (0..4).map(|i| (x[i] - xt[i]).abs()).fold(0.0, f64::max);
                prop_assert!(err <= 1e-9, "end error {err:e} for {:?}", best);
            }
            None => prop_assert_ne!(t.answer.status(), PointStatus::Ok),
        }
    }
}
