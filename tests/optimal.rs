//! The maximum principle: certificates and the true optimum, against independent truth
//! (section 2 is time-optimal at l = 0; NOTES' direct transcription at l = 0.5).

mod common;

use common::{Rng, answer, paper_example};
use regionmap::integrate::{self, Tolerance};
use regionmap::model::{Arm, Endpoints};
use regionmap::modes::{Mode, OneSwitch, SwitchTimes};
use regionmap::optimal::{self, PmpStatus};
use regionmap::pipeline::Problem;
use regionmap::three_switch::{self as solve, SolverOptions};

fn best_relay(arm: &Arm, e: &Endpoints) -> (regionmap::control::Relay, f64) {
    let best = answer(arm, e).best().cloned().expect("solved");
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
        let answer = answer(&arm, &e);
        let best = answer.best().unwrap();
        let u = best.mode.relay(&arm, best.times).unwrap();
        let c = optimal::certify(&arm, &e, &u, &Default::default()).unwrap();
        let twice = match best.mode.kind {
            OneSwitch::M1 => 2,
            OneSwitch::M2 => 1,
        };
        assert_eq!(
            c.status,
            PmpStatus::Singular,
            "{:?}: {:?}",
            e.target,
            c.reason
        );
        assert_eq!(c.singular_drive, Some(twice));
        // The search keeps it, and its second order names the free drive: the first-order
        // conditions hold there (section 2 is time-optimal), they do not fail.
        let o = optimal::optimize(&arm, &e, &u, &Default::default()).unwrap();
        assert_eq!(
            o.second_order.status,
            regionmap::status::SecondOrderStatus::NotApplicable
        );
        let free = format!("σ{twice} vanishes identically");
        assert!(
            o.second_order.reason.contains(&free),
            "{}",
            o.second_order.reason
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
    assert_relay_meets(&arm, &o, [1.0, 2.0]);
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
    // From the origin the mirror is exact in binary64, and so is the search: the same T,
    // switchings and certificate bit for bit, the first signs opposite (at [1, −3] with a
    // singular arc).
    let arm = Arm::paper().with_l(0.5).unwrap();
    for target in [[1.0, 2.0], [2.5, -1.0], [-3.0, 4.0], [1.0, -3.0]] {
        let e = Endpoints::from_origin(target);
        let (u, _) = best_relay(&arm, &e);
        let (v, _) = best_relay(&arm, &e.mirrored());
        let a = optimal::optimize(&arm, &e, &u, &Default::default()).unwrap();
        let b = optimal::optimize(&arm, &e.mirrored(), &v, &Default::default()).unwrap();
        assert_eq!(a.t_final, b.t_final, "{target:?}");
        for d in 0..2 {
            assert_eq!(a.control.switches(d), b.control.switches(d), "{target:?}");
        }
        let (sa, sb) = (a.control.first_sign(), b.control.first_sign());
        assert_eq!([sa[0], sa[1]], [-sb[0], -sb[1]], "{target:?}");
        assert_eq!(a.residual, b.residual, "{target:?}");
        assert_eq!(a.certificate.max_violation, b.certificate.max_violation);
        assert_eq!(a.second_order.min_eigenvalue, b.second_order.min_eigenvalue);
        assert_eq!(a.singular.is_some(), b.singular.is_some(), "{target:?}");
        // And `Optimum::mirrored` (what a map mirrors half its grid with) is that optimum:
        // every field, the dense costate samples, the singular arc and the notes included.
        assert_eq!(
            format!("{:?}", a.mirrored()),
            format!("{b:?}"),
            "{target:?}"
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

/// `x(T)` under the torques of `samples` (bang values off the singular arc, a cubic
/// Catmull–Rom interpolant of the reported singular torque on it), integrated by the
/// `differential-equations` crate: independent of the shooting's own feedback law.
fn resimulate_singular(arm: &Arm, o: &optimal::Optimum) -> [f64; 4] {
    let s = o.singular.as_ref().unwrap();
    let arc = &s.control.arc;
    let d = arc.drive - 1;
    let on_arc: Vec<(f64, f64)> = o
        .certificate
        .samples
        .iter()
        .filter(|c| c.t >= arc.t_entry && c.t <= arc.t_exit && c.m[d].abs() < s.control.limits[d])
        .map(|c| (c.t, c.m[d]))
        .collect();
    assert!(on_arc.len() > 50, "{} samples on the arc", on_arc.len());
    let bang = |t: f64| -> [f64; 2] {
        std::array::from_fn(|k| {
            let lim = s.control.limits[k];
            let sw = &s.control.switches[k];
            if k == d && t >= arc.t_exit {
                let n = sw.iter().filter(|&&v| v > arc.t_exit && v <= t).count();
                return f64::from(arc.sign_after) * lim * if n % 2 == 0 { 1.0 } else { -1.0 };
            }
            let n = sw.iter().filter(|&&v| v <= t).count();
            f64::from(s.control.first_sign[k]) * lim * if n % 2 == 0 { 1.0 } else { -1.0 }
        })
    };
    let singular = |t: f64| -> f64 {
        let i = on_arc
            .partition_point(|p| p.0 <= t)
            .clamp(1, on_arc.len() - 1)
            - 1;
        let p = |k: isize| on_arc[(i as isize + k).clamp(0, on_arc.len() as isize - 1) as usize];
        let (p0, p1, p2, p3) = (p(-1), p(0), p(1), p(2));
        let h = p2.0 - p1.0;
        let u = (t - p1.0) / h;
        // Non-uniform Catmull–Rom tangents.
        let m1 = (p2.1 - p0.1) / (p2.0 - p0.0).max(1e-300) * h;
        let m2 = (p3.1 - p1.1) / (p3.0 - p1.0).max(1e-300) * h;
        let (u2, u3) = (u * u, u * u * u);
        (2.0 * u3 - 3.0 * u2 + 1.0) * p1.1
            + (u3 - 2.0 * u2 + u) * m1
            + (-2.0 * u3 + 3.0 * u2) * p2.1
            + (u3 - u2) * m2
    };
    let torque = |t: f64| {
        let mut m = bang(t);
        if t >= arc.t_entry && t < arc.t_exit {
            m[d] = singular(t);
        }
        m
    };
    let mut cuts: Vec<f64> = vec![0.0, arc.t_entry, arc.t_exit, s.control.t_final];
    cuts.extend(s.control.switches[0].iter().chain(&s.control.switches[1]));
    cuts.sort_by(f64::total_cmp);
    let mut x = [0.0, 0.0, 0.0, 0.0];
    for w in cuts.windows(2) {
        let mid = 0.5 * (w[0] + w[1]);
        let m_arc = torque(mid);
        let on = mid > arc.t_entry && mid < arc.t_exit;
        let f = move |t: f64| if on { torque(t) } else { m_arc };
        x = common::reference_piece(arm, x, w[0], w[1], &f);
    }
    x
}

/// The singular arc of a certified singular optimum of M1, checked: extremal, end
/// conditions, constant H, Kelley condition, torque inside ±2.
fn certified_m1_arc(o: &optimal::Optimum) -> &optimal::SingularArc {
    let arc = &o.singular.as_ref().expect("a singular arc").control.arc;
    assert_eq!(arc.drive, 1);
    assert_eq!(
        o.certificate.status,
        PmpStatus::Extremal,
        "{:?}",
        o.certificate.reason
    );
    assert!(o.residual <= 1e-9 && o.certificate.hamiltonian_drift < 1e-8);
    assert!(arc.kelley_min > 0.0);
    assert!(arc.torque_range[0] > -2.0 && arc.torque_range[1] < 2.0);
    arc
}

/// What every certified singular optimum of M1 must satisfy ([`certified_m1_arc`]), and
/// below every relay control (which approach it from above).
fn assert_singular_m1_optimum(o: &optimal::Optimum) {
    certified_m1_arc(o);
    assert!(o.t_final < o.control.t_final() && o.control.t_final() - o.t_final < 1e-4);
}

/// [`resimulate_singular`] of `o` (with dense samples) meets `target` within 1e-9.
/// `o`'s relay from rest at the origin, re-simulated at 1e-14, ends at `target` at rest
/// to 1e-9.
fn assert_relay_meets(arm: &Arm, o: &optimal::Optimum, target: [f64; 2]) {
    let x = integrate::final_state(arm, [0.0; 4], &o.control, Tolerance::uniform(1e-14)).unwrap();
    let r = [x[0] - target[0], x[1], x[2] - target[1], x[3]];
    assert!(r.iter().all(|v| v.abs() < 1e-9), "{r:?}");
}

fn assert_resimulated_meets(arm: &Arm, o: &optimal::Optimum, target: [f64; 2]) {
    let x = resimulate_singular(arm, o);
    let r = [x[0] - target[0], x[1], x[2] - target[1], x[3]];
    eprintln!("re-simulated end-state error {r:?}");
    assert!(r.iter().all(|v| v.abs() < 1e-9), "{r:?}");
}

/// The default options with 4000 samples per unit of a singular torque (instead of 400),
/// for re-simulation by the reference integrator to 1e-9.
fn dense_samples() -> optimal::OptimumOptions {
    let mut dense = optimal::OptimumOptions::default();
    dense.certify.samples_per_unit = 4000.0;
    dense
}

/// The optimum at `target` (l = 0.5) from the best three-switch relay, with dense samples of
/// the singular torque, a certified singular optimum of M1 ([`assert_singular_m1_optimum`])
/// below the three-switch T; its torque history
/// re-simulated by another integrator (to the interpolation error of the samples, O(h³) =
/// 1e-10 at h = 2.5e-4) meets the target; the mirrored target has the same optimum; a
/// tighter tolerance changes T by less than 1e-9.
fn checked_singular_optimum(target: [f64; 2]) -> optimal::Optimum {
    let arm = Arm::paper().with_l(0.5).unwrap();
    let e = Endpoints::from_origin(target);
    let (u, t3) = best_relay(&arm, &e);
    let dense = dense_samples();
    let o = optimal::optimize(&arm, &e, &u, &dense).unwrap();
    assert_singular_m1_optimum(&o);
    let arc = &o.singular.as_ref().unwrap().control.arc;
    assert!(o.t_final < t3);
    assert_resimulated_meets(&arm, &o, target);
    let (v, _) = best_relay(&arm, &e.mirrored());
    let m = optimal::optimize(&arm, &e.mirrored(), &v, &Default::default()).unwrap();
    let ms = m.singular.as_ref().expect("a singular arc, mirrored");
    assert!((m.t_final - o.t_final).abs() < 1e-9);
    assert!((ms.control.arc.t_entry - arc.t_entry).abs() < 1e-7);
    assert_tighter_tolerance_agrees(&arm, &e, &u, &o);
    o
}

/// The singular optimum `o` found again from `start` at the integration tolerance 1e-13:
/// singular, T within 1e-9 (convergence under a tighter tolerance).
fn assert_tighter_tolerance_agrees(
    arm: &Arm,
    e: &Endpoints,
    start: &regionmap::control::Relay,
    o: &optimal::Optimum,
) {
    let tight = optimal::OptimumOptions {
        tol: Tolerance::uniform(1e-13),
        ..Default::default()
    };
    let t = optimal::optimize(arm, e, start, &tight).unwrap();
    assert!(t.singular.is_some());
    assert!(
        (t.t_final - o.t_final).abs() < 1e-9,
        "{} vs {}",
        t.t_final,
        o.t_final
    );
}

#[test]
fn at_l_0_5_target_1_m3_the_optimum_has_a_singular_arc_of_m1() {
    let o = checked_singular_optimum([1.0, -3.0]);
    let arc = &o.singular.as_ref().unwrap().control.arc;
    // Direct transcription (scripts/compare, CasADi + IPOPT, N = 200): T = 1.717133, M1
    // off its bounds on [1.168, 1.477], sign changes [3, 1]. The mesh places the arc to
    // within two intervals (0.017); T_DT is an upper bound up to its O(h²) error.
    assert!((arc.t_entry - 1.168).abs() < 0.017 && (arc.t_exit - 1.477).abs() < 0.017);
    assert!((o.t_final - 1.717133).abs() < 1e-4);
    assert_eq!(o.switch_counts(), [3, 1]);
}

#[test]
fn a_singular_torque_beyond_its_bound_at_the_entry_becomes_a_bang_arc() {
    // l = 0.5, (π/3, −11π/15), a point of the 61×61 lattice where M1's switchings bunch up
    // to T. Shooting from the bunch converges to an arc whose singular torque leaves
    // [−2, 2] after its entry (up to 8.4), which is no extremal; with that end of the arc
    // cut off as a bang arc at +2 (M1 switching to +2 where the arc began), the singular
    // extremal certifies.
    let o = checked_singular_optimum([1.0471975511965976, -2.3038346126325147]);
    let arc = &o.singular.as_ref().unwrap().control.arc;
    // Entered from a bang arc at +2 (the cut-off end).
    assert_eq!(arc.sign_before, 1);
    // Direct transcription (scripts/compare, CasADi + IPOPT, N = 200, the same T from all
    // six starts): T = 1.582803, M1 off its bounds on [1.298, 1.583] (the last bang arc,
    // 0.006 long, is shorter than the mesh, 0.008).
    assert!((arc.t_entry - 1.298).abs() < 0.016, "entry {}", arc.t_entry);
    assert!(o.t_final <= 1.582803 + 1e-4 && (o.t_final - 1.582803).abs() < 1e-4);
}

#[test]
fn a_cut_entry_whose_switch_would_sit_at_a_double_zero_of_sigma_starts_off_it() {
    // l = 0.5, (3π/5, −13π/15), a point of the 61×61 lattice where M1's switchings bunch
    // (order 1). The arc found from the bunch has its singular torque above +2 at its
    // entry (2.05); cut off there as a bang arc at +2, with M1 switching to +2 at the old
    // entry, where σ1 = σ1' = 0, Newton does not converge (the search ended short there in
    // `solve` and the sweep, and from the three-switch control at the mirrored target);
    // started halfway along the cut part, it converges to a singular extremal entered
    // from a short bang arc at +2.
    let o = checked_singular_optimum([1.8849555921538759, -2.7227136331111543]);
    let s = o.singular.as_ref().unwrap();
    let arc = &s.control.arc;
    assert_eq!(arc.sign_before, 1);
    // M1 switches to +2 shortly before the entry.
    let to_plus = *s.control.switches[0].last().unwrap();
    assert!(
        to_plus < arc.t_entry && arc.t_entry - to_plus < 0.01,
        "{to_plus}"
    );
    // Direct transcription (scripts/compare, CasADi + IPOPT, N = 200, the same T from all
    // six starts): T = 1.835430, M1 off its bounds on [0.982, 1.23] (the torque enters
    // near +2: DT's bound threshold places the entry later), sign changes [3, 1].
    assert!((arc.t_entry - 0.982).abs() < 0.02, "entry {}", arc.t_entry);
    assert!((arc.t_exit - 1.23).abs() < 0.02, "exit {}", arc.t_exit);
    assert!(o.t_final <= 1.835430 + 1e-4 && (o.t_final - 1.835430).abs() < 1e-4);
    assert_eq!(o.switch_counts(), [3, 1]);
}

#[test]
fn a_bunch_with_a_lone_switching_at_its_start_is_solved_without_it() {
    // l = 0.5, (π/5, −2π), a point of the 61×61 lattice: the best relay's M1 switchings
    // run 1.654, then 1.813, 1.818, 1.819, 1.830 (gaps below 0.1·T: one bunch); an arc in
    // place of all five gives no extremal (the order-1 torque is −4.3 between the first
    // two). Without the lone first switching the arc certifies.
    let o = checked_singular_optimum([0.6283185307179586, -std::f64::consts::TAU]);
    let s = o.singular.as_ref().unwrap();
    let arc = &s.control.arc;
    // The lone switching stays a bang switching before the entry.
    assert!(
        s.control.switches[0]
            .iter()
            .any(|&t| (t - 1.654).abs() < 1e-3)
    );
    assert!(arc.t_entry > 1.8 && arc.t_exit < 1.84, "{arc:?}");
    // Direct transcription (scripts/compare, CasADi + IPOPT, N = 200, the same T from all
    // six starts): T = 1.961057, sign changes [5, 1] (the arc, 0.016 long, spans less
    // than two mesh intervals).
    assert!(o.t_final <= 1.961057 + 1e-4 && (o.t_final - 1.961057).abs() < 1e-4);
    assert_eq!(o.switch_counts(), [5, 1]);
}

/// The optimum at `target` (l = 0.2) on the 61×61 lattice's chain, a certified singular
/// optimum of M1 found from the chain's chattering relay ([`assert_singular_m1_optimum`]);
/// the same arc from the relay's own certificate with dense samples, its torque
/// history re-simulated by another integrator, meets the target; a tighter tolerance
/// changes T by less than 1e-9; the mirrored target, on its own chain, has the same T.
/// The singular extremal of `o`'s relay solved again with `per_unit` certificate samples
/// per unit of time: certified, the same T within 1e-9, and its torque history re-simulated
/// by the reference integrator meets `target` ([`assert_resimulated_meets`]).
fn assert_dense_singular_meets(arm: &Arm, o: &optimal::Optimum, target: [f64; 2], per_unit: f64) {
    let e = Endpoints::from_origin(target);
    let mut dense = optimal::OptimumOptions::default();
    dense.certify.samples_per_unit = per_unit;
    let c = optimal::certify(arm, &e, &o.control, &dense.certify).unwrap();
    let d =
        optimal::singular_extremal(arm, &e, &o.control, &c, &dense).expect("a singular extremal");
    assert_eq!(d.certificate.status, PmpStatus::Extremal);
    assert!((d.control.t_final - o.t_final).abs() < 1e-9);
    let resim = optimal::Optimum {
        t_final: d.control.t_final,
        certificate: d.certificate.clone(),
        singular: Some(d),
        ..o.clone()
    };
    assert_resimulated_meets(arm, &resim, target);
}

/// A certified singular optimum of M1 ([`certified_m1_arc`]) against direct
/// transcription's (N = 200): the arc where direct transcription has M1 off its bounds (`arc_dt`, to within `mesh`, about one interval),
/// T at most T_DT and less than 1e-4 below it (T_DT is an upper bound up to its O(h²)
/// error).
fn assert_m1_arc_as_dt(o: &optimal::Optimum, t_dt: f64, arc_dt: [f64; 2], mesh: f64) {
    let arc = certified_m1_arc(o);
    let near = |a: f64, b: f64| (a - b).abs() < mesh;
    assert!(
        near(arc.t_entry, arc_dt[0]) && near(arc.t_exit, arc_dt[1]),
        "{arc:?}"
    );
    assert!(
        o.t_final <= t_dt && o.t_final > t_dt - 1e-4,
        "{}",
        o.t_final
    );
}

fn checked_lattice_singular(target: [f64; 2]) -> optimal::Optimum {
    let arm = Arm::paper().with_l(0.2).unwrap();
    let problem = regionmap::pipeline::Problem::builder()
        .arm(arm)
        .grid(61)
        .build()
        .unwrap();
    let e = Endpoints::from_origin(target);
    let optimum = |target: [f64; 2]| {
        let t = problem.solve_optimal(target).unwrap();
        t.analysis.unwrap().optimum.unwrap()
    };
    let o = optimum(target);
    assert!(o.singular.is_some(), "{:?}", o.note);
    assert_singular_m1_optimum(&o);
    let at = |opts: &optimal::OptimumOptions| {
        let c = optimal::certify(&arm, &e, &o.control, &opts.certify).unwrap();
        optimal::singular_extremal(&arm, &e, &o.control, &c, opts).expect("a singular extremal")
    };
    assert_dense_singular_meets(&arm, &o, target, 4000.0);
    let tight = optimal::OptimumOptions {
        tol: Tolerance::uniform(1e-13),
        ..Default::default()
    };
    assert!((at(&tight).control.t_final - o.t_final).abs() < 1e-9);
    let m = optimum([-target[0], -target[1]]);
    assert!(m.singular.is_some() && (m.t_final - o.t_final).abs() < 1e-9);
    o
}

#[test]
fn a_bunch_whose_lone_end_switching_passes_the_gap_rule_is_solved_without_it() {
    // l = 0.2, (3.560472, −2π), a point of the 61×61 lattice: the sweep's chain ends with
    // M1 switching 2.4876, then 2.5725 … 2.6624 (five, gaps 0.012–0.036), then 2.7703. The
    // first switching lies 0.085 before the bunch, just under 4 times the median gap
    // (0.088): the arc in place of the whole run, and without the last switching only,
    // gives no extremal (the search ended short there, `max_switchings`); without both
    // lone switchings, the singular extremal certifies.
    let o = checked_lattice_singular([3.560471674068432, -std::f64::consts::TAU]);
    let s = o.singular.as_ref().unwrap();
    let arc = &s.control.arc;
    assert_eq!((arc.sign_before, arc.sign_after), (1, -1));
    // Both lone switchings stay bang switchings, one before the entry, one after the exit.
    let sw = &s.control.switches[0];
    assert!(
        sw.iter().any(|&t| t < arc.t_entry && arc.t_entry - t < 0.1),
        "{sw:?}"
    );
    assert!(
        sw.iter().any(|&t| t > arc.t_exit && t - arc.t_exit < 0.1),
        "{sw:?}"
    );
    // Direct transcription (scripts/compare, CasADi + IPOPT, N = 200, the same T from all
    // six starts; docs/compare-dt-lone-switching-cuts.txt): T = 2.846196, sign changes
    // [6, 1] (the passage through the arc from + to − counting as one).
    assert!(o.t_final <= 2.846196 + 1e-4 && (o.t_final - 2.846196).abs() < 1e-4);
    assert_eq!(o.switch_counts(), [6, 1]);
}

#[test]
fn a_cut_exit_certifies_once_newton_is_let_through_its_slow_damped_start() {
    // l = 0.2, (3.770, −6.074), a point of the 61×61 lattice: from the chain's chattering
    // relay (M1 switching ten times) the arc solved first has its singular torque beyond
    // −2 before its exit (to +2); with that end cut off as a bang arc at −2, Newton keeps
    // 0.14 … 0.46 of the residual per step for six steps before converging
    // quadratically, where it used to give up after three (the search ended short there,
    // `max_switchings`).
    let o = checked_lattice_singular([3.7699111843077517, -6.073745796940266]);
    let s = o.singular.as_ref().unwrap();
    let arc = &s.control.arc;
    // Left to −2 (the cut-off end), then M1 switches to +2 up to T.
    assert_eq!((arc.sign_before, arc.sign_after), (-1, -1));
    let last = *s.control.switches[0].last().unwrap();
    assert!(last > arc.t_exit && last < s.control.t_final, "{last}");
    // Direct transcription (scripts/compare, CasADi + IPOPT, N = 200, the same T from all
    // six starts; docs/compare-dt-lone-switching-cuts.txt): T = 2.817624, sign changes
    // [4, 1].
    assert!(o.t_final <= 2.817624 + 1e-4 && (o.t_final - 2.817624).abs() < 1e-4);
    assert_eq!(o.switch_counts(), [4, 1]);
}

#[test]
fn the_costate_sign_is_fixed_by_h_nonnegative() {
    // At l = 0.5, target (π, −4π/3), sign agreement alone would pick the costate with
    // H < 0 (σ1 "wrong" only near t = 0); the maximum principle requires H ≥ 0, and with
    // that costate the three-switch control is far from optimal.
    let arm = Arm::paper().with_l(0.5).unwrap();
    let e = Endpoints::from_origin([std::f64::consts::PI, -4.0 * std::f64::consts::FRAC_PI_3]);
    let (u, t3) = best_relay(&arm, &e);
    let c = optimal::certify(&arm, &e, &u, &Default::default()).unwrap();
    assert!(c.hamiltonian > 0.0, "H = {}", c.hamiltonian);
    assert_eq!(c.status, PmpStatus::NotExtremal);
    let o = optimal::optimize(&arm, &e, &u, &Default::default()).unwrap();
    assert_eq!(
        o.certificate.status,
        PmpStatus::Extremal,
        "{:?}",
        o.certificate.reason
    );
    assert!(o.certificate.hamiltonian > 0.0);
    assert!(o.t_final < 0.9 * t3, "{} vs {t3}", o.t_final);
    let x = integrate::final_state(&arm, e.x0(), &o.control, Tolerance::uniform(1e-14)).unwrap();
    let xf = e.x_target();
    assert!((0..4).all(|i| (x[i] - xf[i]).abs() < 1e-9), "{x:?}");
    // Over random targets and arms, every certificate with a unique costate has H ≥ 0.
    let mut rng = Rng::new(29);
    for _ in 0..40 {
        let arm = Arm::new(
            rng.uniform(0.1, 0.6),
            rng.uniform(0.3, 0.6),
            rng.uniform(0.0, 0.5),
            rng.uniform(0.5, 2.5),
        )
        .unwrap();
        let e = Endpoints::from_origin([rng.uniform(-6.0, 6.0), rng.uniform(-6.0, 6.0)]);
        let (u, _) = best_relay(&arm, &e);
        let c = optimal::certify(&arm, &e, &u, &Default::default()).unwrap();
        if c.null_dimension == 1 {
            assert!(
                c.hamiltonian >= -1e-9,
                "{:?}: H = {}",
                e.target,
                c.hamiltonian
            );
        }
    }
}

/// The l = 0.5 problem on the 61×61 lattice (the grid of the coverage figures).
#[test]
fn a_neighbours_singular_extremal_certifies_where_the_chain_ends_short() {
    // l = 0.5 on the 61×61 grid, (−1.466077, 2.094395): the chain of parents brings a
    // chattering relay control (M1 switchings bunching up) that is no extremal; the
    // lateral repair continues a neighbour's singular extremal of M1 to it. It must be
    // certified, meet the end conditions on re-simulation, and beat every relay control
    // the search found (a singular arc is their limit).
    let (arm, problem) = common::l05_grid61(regionmap::optimal::CHATTER_SWITCHES);
    let target = [-1.4660765716752369, 2.0943951023931953];
    let t = problem.solve_optimal(target).unwrap();
    let o = t.analysis.unwrap().optimum.unwrap();
    assert_eq!(o.certificate.status, PmpStatus::Extremal, "{:?}", o.note);
    let s = o.singular.as_ref().expect("a singular arc");
    assert_eq!(s.control.arc.drive, 1);
    assert!(o.residual <= 1e-9, "residual {}", o.residual);
    assert!(
        o.t_final < o.control.t_final(),
        "{} vs {}",
        o.t_final,
        o.control.t_final()
    );
    // The torque on the arc stays within M1's bounds.
    let [lo, hi] = s.control.arc.torque_range;
    assert!(
        lo >= -arm.limits()[0] && hi <= arm.limits()[0],
        "{lo} … {hi}"
    );
}

#[test]
fn where_the_search_ends_short_it_says_why_and_the_reason_is_true() {
    // l = 0.5 on the 61×61 grid: (−2.513274, −5.654867) ends with M2's switchings bunching
    // up towards T (the pattern of a singular arc); (1, 2) is certified.
    use regionmap::status::ShortReason;
    // The search as it stops at 12 switchings (going on along the order-2 arc it
    // certifies a relay within tolerance there: tests/chatter.rs).
    let (arm, problem) = common::l05_grid61(0);
    let opts = regionmap::optimal::OptimumOptions::default();
    let short = problem
        .solve_optimal([-2.5132741228718345, -5.654866776461628])
        .unwrap()
        .analysis
        .unwrap()
        .optimum
        .unwrap();
    // Not certified, and the certificate itself says so: a violation above the tolerance.
    assert!(!short.certificate.status.is_certified());
    assert!(short.certificate.max_violation > opts.certify.violation_tol);
    let n: usize = short.control.switch_counts().iter().sum();
    match short.short {
        // Another needle (two switchings) would pass the limit.
        Some(ShortReason::MaxSwitchings) => assert!(n + 2 > optimal::MAX_SWITCHES, "{n}"),
        Some(ShortReason::NegligibleGain) => assert!(short.needles > 0),
        // The bunch read as an arc of order 2 (checked against independent derivatives
        // in tests/singular_order.rs); the note still says where the search stopped.
        Some(ShortReason::OrderTwoArc) => {
            let b = short.bunch.as_ref().expect("the bunch read");
            assert_eq!((b.drive, b.order), (2, 2));
            let note = short.note.as_deref().unwrap_or_default();
            if note.starts_with("stopped: more than") {
                assert!(n + 2 > optimal::MAX_SWITCHES, "{n}");
            } else {
                assert!(
                    note.starts_with("stopped: the last needle") && short.needles > 0,
                    "{note}"
                );
            }
        }
        other => panic!("unexpected reason {other:?}: {:?}", short.note),
    }
    // Still a control that reaches the target.
    let x =
        integrate::final_state(&arm, [0.0; 4], &short.control, Tolerance::uniform(1e-13)).unwrap();
    let goal = Endpoints::from_origin([-2.5132741228718345, -5.654866776461628]).x_target();
    let miss = (0..4).fold(0.0f64, |m, i| m.max((x[i] - goal[i]).abs()));
    assert!(miss <= 1e-9, "miss {miss}");
    let certified = problem
        .solve_optimal([1.0, 2.0])
        .unwrap()
        .analysis
        .unwrap()
        .optimum
        .unwrap();
    assert!(certified.certificate.status.is_certified());
    assert_eq!(certified.short, None);
}

/// `x(T)` of relay `u` from rest at 0, arc by arc, by the `differential-equations` crate
/// ([`common::reference_piece`]).
fn resimulate_relay(arm: &Arm, u: &regionmap::control::Relay) -> [f64; 4] {
    let mut x = [0.0; 4];
    for arc in u.arcs() {
        x = common::reference_piece(arm, x, arc.t0, arc.t1, &|_| arc.m);
    }
    x
}

fn end_error(x: [f64; 4], target: [f64; 2]) -> f64 {
    [x[0] - target[0], x[1], x[2] - target[1], x[3]]
        .iter()
        .fold(0.0, |m, v| m.max(v.abs()))
}

/// Near the mass matrix's bound (l = 0.6 of at most 0.667) the integration at the default
/// tolerance 1e-12 ends up to 3.4e-9 off, more than the end conditions' 1e-9: the search
/// then found no usable point from the three-switch control and reported a slower
/// extremal of the chain (T = 2.94 against 2.44), and the certificate called the
/// three-switch control one that misses its target. Checked against another integrator:
/// the three-switch control meets the target, so the certified optimum must be faster
/// and meet it too, and a tighter tolerance must not move it.
#[test]
fn near_the_mass_matrix_bound_the_optimum_is_verified_by_the_tighter_re_simulation() {
    let arm = Arm::paper().with_l(0.6).unwrap();
    // A node of the 31×31 lattice, where the optimal sweep reported T_opt > T.
    let target = [-5.8643062867009474, -3.7699111843077517];
    let problem = Problem::builder().arm(arm).grid(31).build().unwrap();
    let t = problem.solve_optimal(target).unwrap();
    let best = t.answer.best().unwrap();
    let u3 = best.mode.relay(&arm, best.times).unwrap();
    let e = t.endpoints;
    assert!(end_error(resimulate_relay(&arm, &u3), target) < 1e-9);
    // The certificate judges the end conditions as the crate does: not "misses its target".
    let pmp = optimal::certify(&arm, &e, &u3, &Default::default()).unwrap();
    assert!(pmp.residual <= 1e-9, "{:?}", pmp.reason);
    let o = t.analysis.as_ref().unwrap().optimum.as_ref().unwrap();
    assert_eq!(o.certificate.status, PmpStatus::Extremal, "{:?}", o.note);
    assert!(
        o.t_final <= best.times.t_final,
        "{} > {}",
        o.t_final,
        best.times.t_final
    );
    assert!(end_error(resimulate_relay(&arm, &o.control), target) < 1e-9);
    // At a tolerance ten times tighter the search from the three-switch control reaches
    // the same T.
    let mut tight = problem.optimum_options();
    tight.tol = Tolerance::uniform(1e-13);
    tight.certify.tol = Tolerance::uniform(1e-13);
    let ot = optimal::optimize(&arm, &e, &u3, &tight).unwrap();
    assert!(
        (ot.t_final - o.t_final).abs() < 1e-9,
        "{} vs {}",
        ot.t_final,
        o.t_final
    );
}

/// `∂T/∂φᵢᵀ = λ_{φᵢ}(T)/H` ([`optimal::Optimum::time_gradient`]) against
/// central differences of the minimum time, each side re-optimised from the optimum: two
/// bang-bang optima (one at l = 0.6, near the mass matrix's bound) and a singular one.
#[test]
fn the_end_costate_over_h_is_the_gradient_of_the_minimum_time() {
    for (l, target) in [(0.5, [1.0, 2.0]), (0.5, [-2.0, 1.5]), (0.6, [4.0, 2.5])] {
        let arm = Arm::paper().with_l(l).unwrap();
        let e = Endpoints::from_origin(target);
        let (u, _) = best_relay(&arm, &e);
        let o = optimal::optimize(&arm, &e, &u, &Default::default()).unwrap();
        assert_eq!(o.certificate.status, PmpStatus::Extremal, "{target:?}");
        // (−2, 1.5) has a singular arc of M1: its costate is the shooting's.
        assert_eq!(o.singular.is_some(), target == [-2.0, 1.5], "{target:?}");
        let grad = o.time_gradient().expect("a certified optimum");
        let h = 1e-4;
        for (i, g) in grad.iter().enumerate() {
            let t_at = |s: f64| {
                let mut x = target;
                x[i] += s * h;
                let e = Endpoints::from_origin(x);
                let q = optimal::optimize(&arm, &e, &o.control, &Default::default()).unwrap();
                assert_eq!(q.structure(), o.structure(), "{target:?} {i} {s}");
                q.t_final
            };
            let fd = (t_at(1.0) - t_at(-1.0)) / (2.0 * h);
            assert!(
                (g - fd).abs() < 1e-6 * fd.abs().max(1.0),
                "{target:?} {i}: {g} against {fd}"
            );
        }
    }
}

/// `Problem::solve_optimal`'s optimum at `target` for `arm` (what `solve --optimal`
/// reports), asserted certified.
fn certified_optimum_of_solve(arm: Arm, target: [f64; 2]) -> optimal::Optimum {
    certified_optimum_on(&Problem::builder().arm(arm).build().unwrap(), target)
}

/// The certified optimum of `p` at the mirrored target has `o`'s T (within 1e-9).
fn assert_mirror_agrees_on(p: &Problem, target: [f64; 2], o: &optimal::Optimum) {
    let m = certified_optimum_on(p, [-target[0], -target[1]]);
    assert_same_t(m.t_final, o.t_final);
}

/// Two optima of the same extremal: T within 1e-9.
fn assert_same_t(a: f64, b: f64) {
    assert!((a - b).abs() < 1e-9, "{a} {b}");
}

/// [`certified_optimum_of_solve`] for problem `p`.
fn certified_optimum_on(p: &Problem, target: [f64; 2]) -> optimal::Optimum {
    let t = p.solve_optimal(target).unwrap();
    let o = t.analysis.unwrap().optimum.unwrap();
    let status = &o.certificate;
    assert!(status.status.is_certified(), "{:?}", status.reason);
    o
}

/// Near the mass matrix's bound (l = 0.6 of at most 0.667) restorations stall at the
/// integration's own error, just above their aim; accepted within a factor of 10, the
/// chain keeps its optimum and `solve --optimal` at (2π, 3.770) reaches direct
/// transcription's 2.459007 (`docs/compare-dt-l0.6.txt`, six IPOPT starts; without the
/// slack it ends at 3.153574), certified, its control re-simulated at 1e-14 to 1e-9.
#[test]
fn near_the_mass_matrix_bound_the_search_reaches_direct_transcriptions_optimum() {
    let arm = Arm::paper().with_l(0.6).unwrap();
    let target = [std::f64::consts::TAU, 3.7699111843077517];
    let o = certified_optimum_of_solve(arm, target);
    assert!(o.singular.is_none());
    assert!(o.t_final <= 2.459007 + 1e-4, "{}", o.t_final);
    assert_relay_meets(&arm, &o, target);
}

/// Direct transcription's optimum at l = 0.6, (2π, 2π/15) (scripts/compare, CasADi + IPOPT,
/// N = 200, the same from all six starts, `docs/compare-dt-l0.6-homotopy.txt`).
const DT_L06_2PI: f64 = 2.596475;

/// Its control read off the transcription's mesh (h = 0.013): M1 `+ −`, M2 `− + − + − +`,
/// with M1's switching and M2's third 0.0001 apart; `sign` = +1 for the target, −1 for
/// the mirrored one.
fn dt_relay_l06_2pi(arm: &Arm, sign: i8) -> regionmap::control::Relay {
    let m2 = vec![0.4742, 1.0004, 1.2983, 1.5761, 1.9793];
    regionmap::control::Relay::new(arm.limits(), [sign, -sign], [vec![1.2982], m2], 2.59647)
        .unwrap()
}

/// Near the mass matrix's bound the end state is so sensitive to the switchings that
/// direct transcription's control, rounded to its mesh, misses the target by 1.65 (in
/// velocity) and one Gauss–Newton restoration from it stalls (at 0.47): the restoration
/// goes on along the homotopy c(d) = (1 − λ) c(d₀) and the search certifies direct
/// transcription's optimum, within its O(h²) error, with its switching counts; the
/// mirrored target gives the same T, and the control re-simulated at 1e-14 meets it.
#[test]
fn near_the_mass_matrix_bound_a_start_far_off_the_target_is_restored_along_a_homotopy() {
    let arm = Arm::paper().with_l(0.6).unwrap();
    let target = [std::f64::consts::TAU, 2.0 * std::f64::consts::PI / 15.0];
    let e = Endpoints::from_origin(target);
    let u = dt_relay_l06_2pi(&arm, 1);
    let miss = integrate::end_residual(&arm, &e, &u, Tolerance::uniform(1e-12)).unwrap();
    assert!(miss > 1.0, "{miss}");
    let o = optimal::optimize(&arm, &e, &u, &Default::default()).unwrap();
    assert_eq!(o.certificate.status, PmpStatus::Extremal);
    assert!((o.t_final - DT_L06_2PI).abs() < 1e-4, "{}", o.t_final);
    assert_eq!(o.switch_counts(), [1, 5]);
    assert_relay_meets(&arm, &o, target);
    let m = optimal::optimize(
        &arm,
        &e.mirrored(),
        &dt_relay_l06_2pi(&arm, -1),
        &Default::default(),
    )
    .unwrap();
    let mirror_gap = (m.t_final - o.t_final).abs();
    assert!(mirror_gap < 1e-9, "{mirror_gap}");
}

/// The same target through `solve --optimal`'s search (`Problem::solve_optimal`): a start
/// of its chain that one restoration could not bring to its node is restored along the
/// homotopy, and the search reaches direct transcription's optimum (before: 3.171514, a
/// slower local minimum, 22 % above).
#[test]
fn near_the_mass_matrix_bound_the_search_reaches_the_optimum_a_homotopy_restores() {
    let arm = Arm::paper().with_l(0.6).unwrap();
    let target = [std::f64::consts::TAU, 2.0 * std::f64::consts::PI / 15.0];
    let o = certified_optimum_of_solve(arm, target);
    assert!(o.t_final <= DT_L06_2PI + 1e-4, "{}", o.t_final);
    assert_relay_meets(&arm, &o, target);
}

/// Direct transcription's T at l = 0.6, (5.445, −0.419) (N = 200, all six starts,
/// `docs/compare-dt-l0.6-bound.txt`).
const DT_L06_BOUND: f64 = 2.441203;

/// Its sign changes (M1, M2), as regionmap's switching counts.
const DT_L06_BOUND_COUNTS: [usize; 2] = [1, 5];

/// Near the mass matrix's bound the chain of the 31×31 lattice brings no start near the
/// optimum at (5.445, −0.419), and the three-switch modes of the kind with M2 switching
/// once stop on a constraint: from such a mode's control on its constraint, with a pulse
/// of the other sign in one arc, the search reaches direct transcription's optimum
/// (before: 3.056254, a slower local minimum 25 % above); the mirrored target gives the
/// same T.
#[test]
fn near_the_mass_matrix_bound_a_mode_stopped_on_its_constraint_starts_the_optimum() {
    let arm = Arm::paper().with_l(0.6).unwrap();
    let target = [5.445427266222309, -0.41887902047863906];
    let p = Problem::builder().arm(arm).grid(31).build().unwrap();
    let o = certified_optimum_on(&p, target);
    assert!((o.t_final - DT_L06_BOUND).abs() < 1e-4, "{}", o.t_final);
    assert_eq!(o.switch_counts(), DT_L06_BOUND_COUNTS);
    assert_relay_meets(&arm, &o, target);
    assert_mirror_agrees_on(&p, target, &o);
}

/// Direct transcription's optimum with an arc of M1 (N = 200): T, the arc off M1's
/// bounds, the bang signs before and after it, and the sign changes of both drives.
struct DtArc {
    t: f64,
    arc: [f64; 2],
    signs: (i8, i8),
    counts: [usize; 2],
}

/// `o` has direct transcription's arc of M1 ([`assert_m1_arc_as_dt`], within one mesh
/// interval), its bang signs before and after the arc, and its sign changes.
fn assert_as_dt_arc(o: &optimal::Optimum, dt: &DtArc) {
    assert_m1_arc_as_dt(o, dt.t, dt.arc, 0.012);
    let arc = &o.singular.as_ref().unwrap().control.arc;
    assert_eq!((arc.sign_before, arc.sign_after), dt.signs);
    assert_eq!(o.switch_counts(), dt.counts);
}

/// The optimum `optimize` finds at `e` from `start(1)` (dense samples of the singular
/// torque), a certified arc of M1 as direct transcription's `dt` ([`assert_m1_arc_as_dt`],
/// within one mesh interval), re-simulated by the reference integrator; from `start(-1)`
/// the mirrored target has the same T, and a tighter tolerance agrees.
fn checked_m1_arc_as_dt(
    arm: &Arm,
    e: &Endpoints,
    start: impl Fn(i8) -> regionmap::control::Relay,
    dt: DtArc,
) -> optimal::Optimum {
    let dense = dense_samples();
    let o = optimal::optimize(arm, e, &start(1), &dense).unwrap();
    assert_as_dt_arc(&o, &dt);
    assert_resimulated_meets(arm, &o, e.target);
    let m = optimal::optimize(arm, &e.mirrored(), &start(-1), &Default::default()).unwrap();
    assert!(m.singular.is_some() && (m.t_final - o.t_final).abs() < 1e-9);
    assert_tighter_tolerance_agrees(arm, e, &start(1), &o);
    o
}

/// (4π/3, 2π/15), at l = 0.6 a target whose optimum has an arc of M1 inside the motion.
const L06_INSIDE: [f64; 2] = [
    4.0 * std::f64::consts::PI / 3.0,
    2.0 * std::f64::consts::PI / 15.0,
];

/// Direct transcription's optimum there (N = 200, four of six starts).
const DT_L06_INSIDE: DtArc = DtArc {
    t: 2.305068,
    arc: [1.833, 2.201],
    signs: (-1, -1),
    counts: [1, 1],
};

/// At l = 0.6, (4π/3, 2π/15), the optimum has a singular arc of M1 inside the motion,
/// entered and left at −M1⁰: direct transcription (scripts/compare, CasADi + IPOPT,
/// N = 200, four of six starts) reaches T = 2.305068 with M1 `+ − s −` (off its bounds on
/// [1.833, 2.201], torque −0.89 … −1.05) and M2 `− +`. From a relay near it (M1's arc
/// drawn as one pulse of +M1⁰, T 1.5 % long) the search computes it: certified, below
/// direct transcription by less than its O(h²) error, re-simulated by the reference
/// integrator, the same for the mirrored target and under a tighter tolerance. (The
/// search reached it only from such a start, 3.139927 before, until the modes stopped on a
/// constraint became starts: next test.)
#[test]
fn near_the_mass_matrix_bound_a_singular_arc_of_m1_inside_the_motion_is_computed() {
    let arm = Arm::paper().with_l(0.6).unwrap();
    let e = Endpoints::from_origin(L06_INSIDE);
    let start = |sign: i8| {
        let m1 = vec![1.08, 1.95, 2.05];
        regionmap::control::Relay::new(arm.limits(), [sign, -sign], [m1, vec![0.478]], 2.34)
            .unwrap()
    };
    let o = checked_m1_arc_as_dt(&arm, &e, start, DT_L06_INSIDE);
    // The relay it was read from (five pulses of M1 on the arc) is slower.
    assert!(o.t_final < o.control.t_final() && o.control.t_final() - o.t_final < 1e-3);
}

/// The same optimum through the search of the 31×31 lattice (`Problem::solve_optimal`,
/// as `sweep --optimal --grid 31`): nodes next to it have no three-switch solution, and
/// there a mode's control on its constraint of (3.1), with a pulse, starts the optimum
/// that the search then carries to the target (before: 3.139927, 36 % above).
#[test]
fn near_the_mass_matrix_bound_the_lattice_search_reaches_the_singular_arc_of_m1() {
    checked_lattice_m1_arc(L06_INSIDE, DT_L06_INSIDE);
}

/// The certified optimum of the 31×31 lattice at `target` (l = 0.6, `Problem::solve_optimal`,
/// as `sweep --optimal --grid 31`) has direct transcription's arc of M1 (ends within its
/// mesh, T below it by less than 1e-4, the same signs before and after it, the same sign
/// changes); continued in place with dense samples of its singular torque (the default's
/// 400 per unit, interpolated, re-simulate to 2e-9) it has the same T and, re-simulated by
/// the reference integrator, meets the target; the mirrored target gives the same T.
fn checked_lattice_m1_arc(target: [f64; 2], dt: DtArc) {
    let arm = Arm::paper().with_l(0.6).unwrap();
    let p = Problem::builder().arm(arm).grid(31).build().unwrap();
    let o = certified_optimum_on(&p, target);
    assert_as_dt_arc(&o, &dt);
    let dense = dense_samples();
    let e = Endpoints::from_origin(target);
    let d = optimal::continue_optimum(&arm, &e, &o, &dense).unwrap();
    assert_same_t(d.t_final, o.t_final);
    assert_resimulated_meets(&arm, &d, target);
    assert_mirror_agrees_on(&p, target, &o);
}

/// Direct transcription's optimum at l = 0.6, (26π/15, 4π/15) (N = 200, all six starts,
/// `docs/compare-dt-l0.6-jump.txt`).
const DT_L06_JUMP: DtArc = DtArc {
    t: 2.578114,
    arc: [1.882, 2.011],
    signs: (-1, -1),
    counts: [1, 3],
};

/// At l = 0.6, (26π/15, 4π/15) on the 31×31 lattice, the chain and the starts of the
/// node's own search end at M1 `+ − + −`, M2 `− + −`, T = 3.314873, certified and a strict
/// local minimum, 25 % slower than the singular optimum of its neighbour (24π/15, 2π/15):
/// the lateral repair continues that one to it (a neighbour faster by more than
/// `SINGULAR_JUMP`) and reaches direct transcription's optimum, M1 `+ − s −` (off its
/// bounds on about [1.882, 2.011]), M2 `− + − +`.
#[test]
fn near_the_mass_matrix_bound_a_much_faster_singular_neighbour_is_continued() {
    let target = [
        26.0 * std::f64::consts::PI / 15.0,
        4.0 * std::f64::consts::PI / 15.0,
    ];
    checked_lattice_m1_arc(target, DT_L06_JUMP);
}

/// Direct transcription at l = 0.6, (4π/3, 6π/5) (`docs/compare-dt-l0.6-second-repair.txt`,
/// N = 400; N = 200 gives 2.451445 and 2.425650): from its section-2, zero and
/// three-switch starts T = 2.451361 (M1 `+ − +`, M2 `− + − + −`), from the starts seeded
/// with regionmap's structure T = 2.425549, its sign changes `[2, 2]`.
const DT_L06_SECOND: [f64; 2] = [2.451361, 2.425549];

/// At l = 0.6, (4π/3, 6π/5) on the 31×31 lattice, the chain, the node's own starts and its
/// first lateral repair end at M1 `+ − +`, M2 `− + − + −`, T = 2.451339, where direct
/// transcription's generic starts end too; a neighbour reaches M1 `− + −`, M2 `+ − +` in
/// its first repair, and a second repair (`repair_passes` 2) carries that on to this node
/// (with one pass T stays 2.451339): within 1e-4 of
/// direct transcription seeded with it, a strict local minimum, its relay re-simulated at
/// 1e-14, the mirrored target the same.
#[test]
fn near_the_mass_matrix_bound_a_second_lateral_repair_carries_a_faster_optimum_on() {
    let arm = Arm::paper().with_l(0.6).unwrap();
    let p = Problem::builder()
        .arm(arm)
        .grid(31)
        .repair_passes(2)
        .build()
        .unwrap();
    let target = [
        4.0 * std::f64::consts::PI / 3.0,
        6.0 * std::f64::consts::PI / 5.0,
    ];
    let o = certified_optimum_on(&p, target);
    let [generic, seeded] = DT_L06_SECOND;
    assert!(o.singular.is_none());
    assert_eq!((o.switch_counts(), o.first_sign()), ([2, 2], [-1, 1]));
    assert!((o.t_final - seeded).abs() < 1e-4, "{}", o.t_final);
    assert!(o.t_final < generic - 0.02, "{}", o.t_final);
    // With one pass, the slower optimum direct transcription's generic starts end at.
    let one = Problem::builder().arm(arm).grid(31).build().unwrap();
    assert!((certified_optimum_on(&one, target).t_final - generic).abs() < 1e-4);
    assert_eq!(
        o.second_order.status,
        regionmap::status::SecondOrderStatus::StrictLocalMinimum
    );
    assert_relay_meets(&arm, &o, target);
    assert_mirror_agrees_on(&p, target, &o);
}

/// At l = 0.6, (5.445, 2.094) (the 31×31 lattice's (26π/15, 2π/3)), direct transcription
/// (N = 200, `docs/compare-dt-l0.6-band.txt`) reaches T = 2.456667 with M1 `+ − s +`, off
/// its bounds on about [2.322, 2.432], and M2 `− + − +`. From a relay read off it (M1's
/// arc drawn as −M1⁰ and then +M1⁰, T as direct transcription's), the relay search bunches
/// M1's switchings there; the singular shooting's Newton stalls just above its aim
/// (1.5e-11 against 1e-11) and its root, shot at 1e-12, misses the end conditions by
/// 8.3e-9 re-simulated at the verification tolerance: accepted within the restoration's
/// slack and solved again at that tolerance, it is certified, below direct transcription
/// by less than its O(h²) error, re-simulated by the reference integrator, the same for
/// the mirrored target and under a tighter tolerance.
#[test]
fn near_the_mass_matrix_bound_a_singular_arc_of_m1_before_a_last_bang_arc_is_computed() {
    let arm = Arm::paper().with_l(0.6).unwrap();
    let target = [5.445427266222308, 2.0943951023931953];
    let e = Endpoints::from_origin(target);
    let start = |sign: i8| {
        let (m1, m2) = (vec![1.1764, 2.3987], vec![0.4748, 1.00725, 1.1668]);
        regionmap::control::Relay::new(arm.limits(), [sign, -sign], [m1, m2], 2.45667).unwrap()
    };
    let dt = DtArc {
        t: 2.456667,
        arc: [2.322, 2.432],
        signs: (-1, 1),
        counts: [2, 3],
    };
    checked_m1_arc_as_dt(&arm, &e, start, dt);
}

/// At l = 0.6, (3.770, −5.864) on the 61×61 lattice, all eight three-switch modes stall or
/// end on a constraint; the optimum is continued along the chain from the parent's.
/// Direct transcription (scripts/compare, CasADi + IPOPT, N = 200, from the section-2
/// guess): T = 2.584842, M1 `+ − + − s +` (switchings near 1.17, 1.24, 1.29, off its
/// bounds on [2.436, 2.553]), M2 `− +` (near 1.04).
#[test]
fn where_no_three_switch_control_exists_the_optimum_is_continued_along_the_chain() {
    let arm = Arm::paper().with_l(0.6).unwrap();
    let problem = Problem::builder().arm(arm).grid(61).build().unwrap();
    let optimum = |target: [f64; 2]| {
        let t = problem.solve_optimal(target).unwrap();
        assert!(t.answer.best().is_none(), "a three-switch solution");
        let a = t.analysis.expect("an analysis");
        assert!(a.pmp.is_none());
        a.optimum.unwrap()
    };
    // The lattice node, its coordinates as the lattice computes them.
    let target = [3.7699111843077517, -5.8643062867009474];
    let o = optimum(target);
    assert_m1_arc_as_dt(&o, 2.584842, [2.436, 2.553], 0.013);
    // Sign changes: the passage − s + through the arc counts as one.
    assert_eq!(o.switch_counts(), [4, 1]);
    // Near the mass matrix's bound 4000 samples per unit leave an interpolation error of
    // 1.2e-9 in the re-simulation.
    assert_dense_singular_meets(&arm, &o, target, 16000.0);
    let m = optimum([-target[0], -target[1]]);
    assert!((m.t_final - o.t_final).abs() < 1e-9);
}
