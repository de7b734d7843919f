//! The maximum principle: certificates and the true optimum, against independent truth
//! (section 2 is time-optimal at l = 0; NOTES' direct transcription at l = 0.5).

mod common;

use common::{Rng, paper_example};
use regionmap::integrate::{self, Tolerance};
use regionmap::model::{Arm, Endpoints};
use regionmap::modes::{Mode, OneSwitch, SwitchTimes};
use regionmap::optimal::{self, PmpStatus};
use regionmap::solve::{self, SolverOptions};

fn best_relay(arm: &Arm, e: &Endpoints) -> (regionmap::control::Relay, f64) {
    let best = solve::solve(arm, e, &SolverOptions::default())
        .best()
        .cloned()
        .expect("solved");
    (
        best.mode.relay(arm, best.times).unwrap(),
        best.times.t_final,
    )
}

#[test]
fn on_phi0_at_l0_the_one_switch_control_is_an_extremal() {
    for m1_max in [0.5, 1.0, 2.0] {
        let arm = Arm::new(1.0 / 3.0, 1.0 / 3.0, 0.0, m1_max).unwrap();
        // Both drives switch once at T/2 = 1: the end point of mode (α, β) = (0, 0), (0, 1).
        for beta in [0i8, 1] {
            let sb = if beta == 0 { 1 } else { -1 };
            let u =
                regionmap::control::Relay::new(arm.limits(), [1, sb], [vec![1.0], vec![1.0]], 2.0)
                    .unwrap();
            let x = integrate::final_state(&arm, [0.0; 4], &u, Tolerance::uniform(1e-13)).unwrap();
            let e = Endpoints::from_origin([x[0], x[2]]);
            let c = optimal::certify(&arm, &e, &u, &Default::default()).unwrap();
            assert_eq!(
                c.status,
                PmpStatus::Extremal,
                "M1max {m1_max} beta {beta}: {:?}",
                c.reason
            );
            assert_eq!(c.null_dimension, 2);
            assert!(c.hamiltonian_drift < 1e-8 && c.hamiltonian > 0.0);
        }
    }
}

#[test]
fn in_phi1_and_phi2_at_l0_the_twice_switching_drive_is_singular() {
    let mut rng = Rng::new(3);
    let arm = Arm::new(0.4, 0.5, 0.0, 1.7).unwrap();
    let mut seen = [false; 2];
    for _ in 0..12 {
        let e = Endpoints::from_origin([rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)]);
        let answer = solve::solve(&arm, &e, &SolverOptions::default());
        let best = answer.best().unwrap();
        let u = best.mode.relay(&arm, best.times).unwrap();
        let c = optimal::certify(&arm, &e, &u, &Default::default()).unwrap();
        let twice = match best.mode.kind {
            OneSwitch::M1 => 2,
            OneSwitch::M2 => 1,
        };
        assert_eq!(
            c.status,
            PmpStatus::Singular { drive: twice },
            "{:?}: {:?}",
            e.target,
            c.reason
        );
        seen[twice - 1] = true;
    }
    assert!(seen[0] && seen[1], "both kinds covered");
}

#[test]
fn the_paper_example_is_already_optimal() {
    // NOTES: at the paper's example the three-switch control is optimal (same T to 1e-6).
    let (arm, e, _, reference) = paper_example();
    let (u, t3) = best_relay(&arm, &e);
    let c = optimal::certify(&arm, &e, &u, &Default::default()).unwrap();
    assert_eq!(c.status, PmpStatus::Extremal);
    assert!(c.hamiltonian_drift < 1e-8);
    let o = optimal::optimize(&arm, &e, &u, &Default::default()).unwrap();
    assert!((o.t_final - reference.t_final).abs() < 1e-6 && (o.t_final - t3).abs() < 1e-9);
}

#[test]
fn the_certificate_rejects_perturbed_and_slower_controls() {
    let (arm, e, mode, _) = paper_example();
    let best = solve::solve_mode(&arm, &e, mode, None, &SolverOptions::default()).unwrap();
    // Switching times moved by 1e-4: the control misses its target.
    let t = best.times;
    let moved = SwitchTimes {
        t2: t.t2 + 1e-4,
        ..t
    };
    let c = optimal::certify(
        &arm,
        &e,
        &mode.relay(&arm, moved).unwrap(),
        &Default::default(),
    )
    .unwrap();
    assert_eq!(c.status, PmpStatus::NotExtremal, "{:?}", c.reason);
    // NOTES: at l = 0.5, target (1, 2), the best three-switch control (T ≈ 2.1317) is
    // slower than the optimum (≈ 2.054): it cannot be an extremal.
    let arm5 = Arm::paper().with_l(0.5).unwrap();
    let (u, t3) = best_relay(&arm5, &e);
    assert!((t3 - 2.1317).abs() < 1e-4);
    let c = optimal::certify(&arm5, &e, &u, &Default::default()).unwrap();
    assert_eq!(c.status, PmpStatus::NotExtremal);
    assert!(c.max_violation > 1e-2);
    // Its switching functions still vanish at its switching times: H is constant.
    assert!(c.hamiltonian_drift < 1e-8, "{}", c.hamiltonian_drift);
}

#[test]
fn at_l_0_5_the_optimum_switches_twice_on_each_drive() {
    let arm = Arm::paper().with_l(0.5).unwrap();
    let e = Endpoints::from_origin([1.0, 2.0]);
    let (u, t3) = best_relay(&arm, &e);
    let o = optimal::optimize(&arm, &e, &u, &Default::default()).unwrap();
    assert!(o.t_final < 2.06, "{}", o.t_final);
    assert!(o.t_final < t3);
    assert_eq!(o.control.switch_counts(), [2, 2]);
    assert_eq!(
        o.certificate.status,
        PmpStatus::Extremal,
        "{:?}",
        o.certificate.reason
    );
    assert!(o.certificate.hamiltonian_drift < 1e-8);
    assert!(o.residual <= 1e-9);
    // Independent re-simulation of the reported control.
    let x = integrate::final_state(&arm, e.x0(), &o.control, Tolerance::uniform(1e-14)).unwrap();
    let r = [x[0] - 1.0, x[1], x[2] - 2.0, x[3]];
    assert!(r.iter().all(|v| v.abs() < 1e-9), "{r:?}");
    // Rest to rest: the momentum law ∫M1 = 0.
    assert!(o.control.m1_integral(o.t_final).abs() < 1e-9);
}

#[test]
fn the_optimum_never_exceeds_the_three_switch_time_and_is_section_2_at_l0() {
    let mut rng = Rng::new(17);
    for l in [0.0, 0.2, 0.5] {
        let arm = Arm::paper().with_l(l).unwrap();
        for _ in 0..8 {
            let e = Endpoints::from_origin([rng.uniform(-4.0, 4.0), rng.uniform(-4.0, 4.0)]);
            let (u, t3) = best_relay(&arm, &e);
            let o = optimal::optimize(&arm, &e, &u, &Default::default()).unwrap();
            assert!(
                o.t_final <= t3 + 1e-12,
                "l {l} {:?}: {} > {t3}",
                e.target,
                o.t_final
            );
            assert!(o.residual <= 1e-9);
            if l == 0.0 {
                // Section 2 is the time-optimal solution of the linear problem: nothing
                // may beat T* = max(T1*, T2*).
                let d = e.displacement();
                let psi = (arm.i1() + 1.0) * d[0] + arm.i2() * d[1];
                let t_star = (2.0 * (psi.abs() / arm.m1_max()).sqrt())
                    .max(2.0 * (arm.i2() * d[1].abs()).sqrt());
                assert!(
                    (o.t_final - t_star).abs() < 1e-9,
                    "{} vs {t_star}",
                    o.t_final
                );
            }
        }
    }
}

#[test]
fn mirrored_targets_have_the_same_optimum() {
    let arm = Arm::paper().with_l(0.5).unwrap();
    for target in [[1.0, 2.0], [2.5, -1.0], [-3.0, 4.0]] {
        let e = Endpoints::from_origin(target);
        let (u, _) = best_relay(&arm, &e);
        let (v, _) = best_relay(&arm, &e.mirrored());
        let a = optimal::optimize(&arm, &e, &u, &Default::default()).unwrap();
        let b = optimal::optimize(&arm, &e.mirrored(), &v, &Default::default()).unwrap();
        assert!(
            (a.t_final - b.t_final).abs() < 1e-8,
            "{target:?}: {} vs {}",
            a.t_final,
            b.t_final
        );
    }
}

#[test]
fn normalisation_drops_switches_at_the_ends_and_cancelling_pairs() {
    let u = regionmap::control::Relay::new(
        [2.0, 1.0],
        [1, 1],
        [vec![0.0, 0.5, 0.5, 1.0], vec![0.3, 2.0]],
        2.0,
    )
    .unwrap();
    let n = optimal::normalized(&u);
    assert_eq!(n.first_sign(), [-1, 1]);
    assert_eq!(n.switches(0), &[1.0]);
    assert_eq!(n.switches(1), &[0.3]);
    let _ = Mode::new(OneSwitch::M1, 0, 0);
}
