//! `chatter_switches` (`--chatter-switchings`): where the relay search ends short on a
//! singular arc of order 2, it goes on with more switchings. Checked against the model
//! equations alone (RK4 of the state and of the state–costate flow, no regionmap
//! integrator): the longer relay meets its end conditions, its switching functions keep
//! their signs within the certificate's tolerance, and it is no slower than the default's.
//! Plus the rule of the option, and one answer through the library and the command line.

use std::process::Command;

use regionmap::control::Relay;
use regionmap::model::dynamics::switching_function;
use regionmap::model::{Arm, Endpoints};
use regionmap::optimal::{Optimum, PmpStatus};
use regionmap::pipeline::Problem;
use regionmap::status::ShortReason;

mod common;

use common::{Z, costate_advance as advance};

/// The paper's order-2 target at l = 0.5 (M2 chatters up to T; see tests/singular_order.rs).
const TARGET: [f64; 2] = [-2.5132741228718345, -5.654866776461628];

/// The end state of `u` from rest at the origin and the largest wrong-sign `σ_d` (with
/// the certificate's `λ(0)`), sampled every 1e-3 and at the middle of every arc.
fn independent(arm: &Arm, u: &Relay, lambda0: [f64; 4]) -> ([f64; 4], f64, f64) {
    let mut z: Z = [
        0.0, 0.0, 0.0, 0.0, lambda0[0], lambda0[1], lambda0[2], lambda0[3],
    ];
    let (mut wrong, mut largest) = (0.0f64, 0.0f64);
    let mut look = |z: &Z, m: [f64; 2]| {
        let (x, lam) = ([z[0], z[1], z[2], z[3]], [z[4], z[5], z[6], z[7]]);
        for (d, md) in m.iter().enumerate() {
            let s = switching_function(arm, &x, &lam, d);
            largest = largest.max(s.abs());
            wrong = wrong.max(-s * md.signum());
        }
    };
    for w in u.boundaries().windows(2) {
        let m = u.torque(0.5 * (w[0] + w[1]));
        let pieces = (((w[1] - w[0]) / 1e-3).ceil() as usize).max(2);
        let h = (w[1] - w[0]) / pieces as f64;
        look(&z, m);
        for _ in 0..pieces {
            z = advance(arm, &z, m, h);
            // Both ends of the arc too: σ of the drive that switches there is 0 (to
            // round-off), and the largest |σ| may lie at t = 0 or T.
            look(&z, m);
        }
    }
    ([z[0], z[1], z[2], z[3]], wrong, largest)
}

fn optimum(chatter: usize) -> Optimum {
    common::l05_grid61(chatter)
        .1
        .solve_optimal(TARGET)
        .unwrap()
        .analysis
        .unwrap()
        .optimum
        .unwrap()
}

#[test]
fn going_on_along_an_order_2_arc_meets_the_maximum_principle_within_its_tolerance() {
    let arm = Arm::paper().with_l(0.5).unwrap();
    let short = optimum(0);
    assert_eq!(
        short.short,
        Some(ShortReason::OrderTwoArc),
        "{:?}",
        short.note
    );
    let long = optimum(40);
    assert_eq!(
        long.certificate.status,
        PmpStatus::Extremal,
        "{:?}",
        long.note
    );
    assert_eq!(long.short, None);
    // More switchings of M2, no slower: relays approach the chattering optimum from above.
    assert!(long.switch_counts()[1] > short.switch_counts()[1]);
    assert!(
        long.t_final <= short.t_final,
        "{} > {}",
        long.t_final,
        short.t_final
    );
    // The reading says what the relay approximates.
    let b = long
        .bunch
        .as_ref()
        .expect("the bunch of a relay on an order-2 arc");
    assert_eq!((b.drive, b.order), (2, 2));
    assert!(
        long.note
            .as_deref()
            .unwrap()
            .contains("approximate a singular arc of order 2")
    );
    // Independent re-simulation: the end conditions to 1e-9, and σ's signs.
    let e = Endpoints::from_origin(TARGET);
    let (x, wrong, largest) = independent(&arm, &long.control, long.certificate.lambda0);
    let xf = e.x_target();
    let miss = (0..4).fold(0.0f64, |m, i| m.max((x[i] - xf[i]).abs()));
    println!(
        "T {} (default {}), M2 switchings {}, miss {miss:.1e}, wrong-sign σ {wrong:.2e} (regionmap {:.2e}), max |σ| {largest:.6}",
        long.t_final,
        short.t_final,
        long.switch_counts()[1],
        long.certificate.max_violation
    );
    assert!(miss <= 1e-9, "end state misses by {miss:e}");
    assert!(
        (largest - 1.0).abs() <= 1e-6,
        "σ is not normalised: {largest}"
    );
    assert!(wrong <= 1e-7, "σ has the wrong sign by {wrong:e}");
    // And the default relay, on the same test, does not meet that tolerance.
    let (_, wrong12, _) = independent(&arm, &short.control, short.certificate.lambda0);
    assert!(wrong12 > 1e-7, "{wrong12:e}");
}

#[test]
fn chatter_switches_is_0_or_14_to_120() {
    for ok in [0, 14, 40, 80, 120] {
        assert!(
            Problem::builder().chatter_switches(ok).build().is_ok(),
            "{ok}"
        );
    }
    for bad in [1, 12, 13, 121, 1000] {
        let err = Problem::builder()
            .chatter_switches(bad)
            .build()
            .unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains("chatter_switches") && text.contains("between 14 and 120"),
            "{text}"
        );
    }
}

fn cli(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_regionmap"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn the_command_line_rejects_a_bad_chatter_switchings_with_status_2() {
    let out = cli(&["solve", "--target", "1,2", "--chatter-switchings", "40"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--chatter-switchings: needs --optimal"));
    let args = ["sweep", "--grid", "5", "--optimal", "--csv", "/dev/null"];
    let out = cli(&[&args[..], &["--chatter-switchings", "12"]].concat());
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("chatter_switches") && err.contains("between 14 and 120"),
        "{err}"
    );
}

#[test]
fn solve_with_chatter_switchings_gives_the_librarys_answer() {
    let out = cli(&[
        "solve",
        "--l",
        "0.5",
        "--grid",
        "61",
        "--target",
        "-2.5132741228718345,-5.654866776461628",
        "--optimal",
        "--chatter-switchings",
        "40",
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let o = optimum(40);
    assert_eq!(v["optimal"]["T"].as_f64(), Some(o.t_final));
    assert_eq!(v["optimal"]["pmp_status"], "extremal");
    assert_eq!(v["optimal"]["bunch"]["order"], 2);
}

#[test]
fn solve_equals_the_sweep_with_chatter_switchings_where_a_bunch_was_read() {
    let problem = Problem::builder()
        .arm(Arm::paper().with_l(0.5).unwrap())
        .grid(21)
        .chatter_switches(40)
        .build()
        .unwrap();
    let ms = problem.sweep_optimal(&regionmap::pipeline::Silent).unwrap();
    let read: Vec<_> = ms
        .sweep
        .points
        .iter()
        .filter(|p| {
            p.optimal
                .as_ref()
                .and_then(|a| a.optimum.as_ref().ok())
                .is_some_and(|o| o.bunch.is_some())
        })
        .collect();
    let certified = read
        .iter()
        .filter(|p| {
            p.optimal
                .as_ref()
                .unwrap()
                .optimum
                .as_ref()
                .unwrap()
                .short
                .is_none()
        })
        .count();
    println!(
        "{} points with a bunch read, {certified} of them certified",
        read.len()
    );
    assert!(certified > 0, "no relay on an order-2 arc was certified");
    for p in read {
        let a = problem.solve_optimal(p.phi).unwrap().analysis.unwrap();
        let (oa, ob) = (
            a.optimum.as_ref().unwrap(),
            p.optimal.as_ref().unwrap().optimum.as_ref().unwrap(),
        );
        assert_eq!(oa.t_final, ob.t_final, "{:?}", p.phi);
        assert_eq!(oa.certificate.status, ob.certificate.status);
        assert_eq!(oa.short, ob.short);
        assert_eq!(oa.bunch, ob.bunch);
        assert_eq!(oa.note, ob.note);
        assert_eq!(oa.second_order.status, ob.second_order.status);
    }
}

/// The grid CSV's `T_opt_bunch` names, per point, what `solve --json`'s `optimal.bunch`
/// reads there (drive, order, `up_to_T`), and `up_to_T` means what it says on the
/// switching instants: the drive's pulses go on to T (its last arc shorter than 0.1 T) or
/// stop (an arc of at least 0.1 T after the bunch). The summary counts the certified
/// relays on order-2 arcs the CSV names.
#[test]
fn the_csv_names_each_bunch_as_solve_reads_it_and_the_summary_counts_them() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("grid.csv");
    let csv_arg = csv.to_str().unwrap();
    let base = ["--l", "0.5", "--grid", "21"];
    let out = cli(&[
        &["sweep"],
        &base[..],
        &["--optimal", "--no-progress", "--csv", csv_arg],
    ]
    .concat());
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = String::from_utf8_lossy(&out.stderr).into_owned();
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (c_bunch, c_pmp) = (col("T_opt_bunch"), col("T_opt_pmp_status"));
    let (mut relays, mut to_t, mut certified) = (0, 0, 0);
    let mut named = 0;
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let ok = f[c_pmp] == "extremal" || f[c_pmp] == "singular";
        certified += usize::from(ok);
        if f[c_bunch].is_empty() {
            continue;
        }
        named += 1;
        if ok && f[c_bunch].contains("order2") {
            relays += 1;
            to_t += usize::from(f[c_bunch].ends_with("_to_T"));
        }
        let target = format!("{},{}", f[0], f[1]);
        let out = cli(&[
            &["solve", "--optimal", "--json", "--target", &target],
            &base[..],
        ]
        .concat());
        assert_eq!(out.status.code(), Some(0));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let o = &v["optimal"];
        let b = &o["bunch"];
        let d = b["drive"].as_u64().unwrap();
        let up = b["up_to_T"].as_bool().unwrap();
        let key = format!("M{d}_order{}{}", b["order"], if up { "_to_T" } else { "" });
        assert_eq!(f[c_bunch], key, "at {target}");
        let t = o["T"].as_f64().unwrap();
        let sw: Vec<f64> = o[format!("M{d}_switches")]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s.as_f64().unwrap())
            .collect();
        let to = b["to"].as_f64().unwrap();
        if up {
            assert_eq!(to, t, "at {target}");
            assert!(t - sw.last().unwrap() < 0.1 * t, "at {target}");
        } else {
            let next = sw.iter().copied().find(|&s| s > to).unwrap_or(t);
            assert!(next - to >= 0.1 * t, "at {target}: {to} then {next}");
        }
    }
    println!("{named} bunches named, {relays} certified relays on order-2 arcs ({to_t} up to T)");
    assert!(
        relays > 0,
        "no certified relay on an order-2 arc on this grid"
    );
    let line =
        format!("of them {relays} relays approximating a singular arc of order 2 ({to_t} up to T)");
    assert!(summary.contains(&line), "{summary}");
    assert!(
        summary.contains(&format!("without them {} (", certified - relays)),
        "{summary}"
    );
}
