//! The binary, run as a user runs it: JSON output, exit codes, messages.

use std::process::{Command, Output};

use regionmap::modes::Region;
use regionmap::status::PointStatus;
use serde_json::Value;

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_regionmap"))
        .args(args)
        .output()
        .expect("binary runs")
}

/// [`run`], asserted to exit 0 (the message names the arguments and quotes stderr).
fn run_ok(args: &[&str]) -> Output {
    let out = run(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{args:?}: {err}");
    out
}

fn json(out: &Output) -> Value {
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&out.stdout)))
}

/// A typed field of a JSON object (statuses and regions are never compared as strings).
fn field<T: serde::de::DeserializeOwned>(v: &Value) -> T {
    serde_json::from_value(v.clone()).unwrap_or_else(|e| panic!("{v}: {e}"))
}

fn data(name: &str) -> String {
    format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn solve_json_reproduces_4_4() {
    let out = run_ok(&["solve", "--target", "1,2", "--json"]);
    let v = json(&out);
    let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    assert_eq!(
        keys,
        [
            "region",
            "status",
            "one_switch_control",
            "alpha",
            "beta",
            "t1",
            "t2",
            "t3",
            "T",
            "residual",
            "of_region_kind",
            "candidates"
        ]
    );
    assert_eq!(v["of_region_kind"], true);
    assert_eq!(v["candidates"].as_array().unwrap().len(), 8);
    assert_eq!(field::<Region>(&v["region"]), Region::Phi1 { alpha: 0 });
    assert_eq!(field::<PointStatus>(&v["status"]), PointStatus::Ok);
    assert_eq!(v["one_switch_control"], 1);
    assert_eq!(
        (v["alpha"].as_u64(), v["beta"].as_u64()),
        (Some(0), Some(0))
    );
    // NOTES reference values of (4.4).
    for (k, r) in [
        ("t1", 1.073485),
        ("t2", 0.957242),
        ("t3", 1.941107),
        ("T", 2.146970),
    ] {
        let x = v[k].as_f64().unwrap();
        assert!((x - r).abs() < 5e-7, "{k} = {x}, NOTES {r}");
    }
    assert!(v["residual"].as_f64().unwrap() <= 1e-10);
    let cands = v["candidates"].as_array().unwrap();
    let alt = cands
        .iter()
        .find(|c| c["beta"] == 1 && c["one_switch_control"] == 1 && c["alpha"] == 0)
        .expect("beta = 1 candidate");
    assert_eq!(field::<PointStatus>(&alt["status"]), PointStatus::Ok);
    assert!(alt["T"].as_f64().unwrap() > v["T"].as_f64().unwrap());
    assert!(v.get("seconds").is_none());
}

#[test]
fn params_give_consistently_scaled_seconds() {
    let p = data("paper-4.1.toml");
    let out = run_ok(&["solve", "--target", "1,2", "--json", "--params", &p]);
    let v = json(&out);
    // NOTES, erratum 1: t[s] = t' · sqrt(m L1² / M2⁰) = t' · √10, so T = 6.789 s, not 4.802 s.
    let t = v["seconds"]["T"].as_f64().unwrap();
    assert!((t - 2.146970 * 10f64.sqrt()).abs() < 2e-6, "{t}");
    assert!((t - 6.789).abs() < 5e-4);
    let t1 = v["seconds"]["t1"].as_f64().unwrap();
    assert!((t1 - 1.073485 * 10f64.sqrt()).abs() < 2e-6);
    // The optimum's bunch of switchings (an order-2 arc of M2 at this target, approached
    // by a relay certified within tolerance, or ending short) in seconds too: the same √10.
    let out = run_ok(&[
        "solve",
        "--target=-5.918248,-3.497326",
        "--optimal",
        "--json",
        "--params",
        &p,
    ]);
    let o = &json(&out)["optimal"];
    assert_eq!(o["bunch"]["order"], 2, "{o}");
    for k in ["from", "to"] {
        let (t, ts) = (
            o["bunch"][k].as_f64().unwrap(),
            o["seconds"]["bunch"][k].as_f64().unwrap(),
        );
        assert!(
            (ts - t * 10f64.sqrt()).abs() <= 1e-12 * ts,
            "{k}: {ts} vs {t}"
        );
    }
}

/// `optimal.dT_dtarget` against central differences of `optimal.T` from `solve` at
/// neighbouring targets (step 1e-3: the difference's own error is some 1e-7), and its
/// seconds with a params file (√10 s per unit of time).
#[test]
fn solve_json_gives_the_gradient_of_the_minimum_time() {
    let opt = |target: [f64; 2], extra: &[&str]| {
        let t = format!("--target={},{}", target[0], target[1]);
        let mut args = vec!["solve", t.as_str(), "--optimal", "--json"];
        args.extend(extra);
        let out = run_ok(&args);
        json(&out)["optimal"].clone()
    };
    let x = [1.0, 2.0];
    let o = opt(x, &[]);
    let g: [f64; 2] = field(&o["dT_dtarget"]);
    let h = 1e-3;
    for (i, gi) in g.iter().enumerate() {
        let mut a = x;
        let mut b = x;
        a[i] += h;
        b[i] -= h;
        let (ta, tb) = (
            opt(a, &[])["T"].as_f64().unwrap(),
            opt(b, &[])["T"].as_f64().unwrap(),
        );
        let fd = (ta - tb) / (2.0 * h);
        assert!((gi - fd).abs() < 1e-5, "{i}: {gi} against {fd}");
    }
    let p = data("paper-4.1.toml");
    let s = opt(x, &["--params", &p]);
    let gs: [f64; 2] = field(&s["seconds"]["dT_dtarget"]);
    let g_p: [f64; 2] = field(&s["dT_dtarget"]);
    for i in 0..2 {
        assert!(
            (gs[i] - g_p[i] * 10f64.sqrt()).abs() <= 1e-12 * gs[i].abs(),
            "{i}"
        );
    }
}

#[test]
fn equal_torques_and_a_rotated_start_solve() {
    for args in [
        vec![
            "solve",
            "--target",
            "1,2",
            "--from",
            "0,0.5",
            "--json",
            "--params",
            &data("equal-torques.toml"),
        ],
        vec![
            "solve", "--target", "1,2", "--from", "0,0.5", "--json", "--m1-max", "1",
        ],
        vec![
            "solve", "--target", "0,2", "--json", "--m1-max", "1", "--l", "0",
        ],
    ] {
        let out = run_ok(&args);
        let v = json(&out);
        let r = v["residual"].as_f64().unwrap();
        assert!(r <= 1e-10, "{args:?}: residual {r}");
        for k in ["t1", "t2", "t3", "T"] {
            assert!(v[k].as_f64().unwrap().is_finite());
        }
    }
}

#[test]
fn bad_input_exits_2_naming_the_parameter() {
    let bad_toml = std::env::temp_dir().join(format!("regionmap-bad-{}.toml", std::process::id()));
    std::fs::write(&bad_toml, "link1_length = 1.0\nmass2 = 10\n").unwrap();
    let small_i2 = std::env::temp_dir().join(format!("regionmap-i2-{}.toml", std::process::id()));
    std::fs::write(
        &small_i2,
        std::fs::read_to_string(data("paper-4.1.toml"))
            .unwrap()
            .replace("inertia2 = 3.3333333333333335", "inertia2 = 0.3"),
    )
    .unwrap();
    let bad = bad_toml.to_str().unwrap();
    let small = small_i2.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--target", "nan,2"], "--target"),
        (vec!["--target", "1,inf"], "--target"),
        (vec!["--target", "1"], "--target"),
        (vec!["--target", "1;2"], "--target"),
        (vec!["--target", "x,2"], "--target"),
        (vec!["--target", "1,2", "--l", "NaN"], "--l"),
        (vec!["--target", "1,2", "--i2", "inf"], "--i2"),
        (vec!["--target", "1,2", "--i1", "-0.5"], "--i1"),
        (vec!["--target", "1,2", "--i2", "-1"], "--i2"),
        (vec!["--target", "1,2", "--m1-max", "0"], "--m1-max"),
        (vec!["--target", "1,2", "--from", "0,nan"], "--from"),
        (vec!["--target", "1,2", "--l", "2"], "(I1 + 1)·I2 > l²"),
        (vec!["--target", "1,2", "--tol", "0"], "--tol"),
        (
            vec!["--target", "1,2", "--params", "/nonexistent/arm.toml"],
            "--params",
        ),
        (vec!["--target", "1,2", "--params", bad], "com_distance"),
        (vec!["--target", "1,2", "--params", small], "inertia2"),
    ];
    for (args, name) in cases {
        let mut full = vec!["solve"];
        full.extend(&args);
        let out = run(&full);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(name),
            "{args:?}: message does not name {name}: {err}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    let _ = std::fs::remove_file(bad_toml);
    let _ = std::fs::remove_file(small_i2);
}

#[test]
fn a_zero_torque_in_params_exits_2() {
    let f = std::env::temp_dir().join(format!("regionmap-zero-{}.toml", std::process::id()));
    std::fs::write(
        &f,
        std::fs::read_to_string(data("paper-4.1.toml"))
            .unwrap()
            .replace("torque2_max = 1.0", "torque2_max = 0"),
    )
    .unwrap();
    let out = run(&["solve", "--target", "1,2", "--params", f.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(err.contains("torque2_max"), "{err}");
    let _ = std::fs::remove_file(f);
}

#[test]
fn text_output_names_the_region_and_the_times() {
    let out = run_ok(&["solve", "--target", "1,2"]);
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(s.contains("Phi1^(0)") && s.contains("T = 2.146970"), "{s}");
}

#[test]
fn no_solution_exits_1_with_status_and_candidates() {
    // With no iterations allowed nothing can converge at l > 0 (the closed-form guess is
    // exact only at l = 0).
    let out = run(&["solve", "--target", "1,2", "--json", "--max-iter", "0"]);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json(&out);
    let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    assert_eq!(keys, ["region", "status", "candidates"]);
    assert_eq!(
        field::<PointStatus>(&v["status"]),
        PointStatus::MaxIterations
    );
    let cands = v["candidates"].as_array().unwrap();
    assert_eq!(cands.len(), 8, "all eight modes");
    // Both β of kind 1 with α = 0, then all four of kind 2 (discovered in full when
    // nothing converged) fail by the iteration limit; kind 1 with α = 1 has no parent
    // solution to continue.
    for (i, c) in cands.iter().enumerate() {
        let want = if i < 6 {
            PointStatus::MaxIterations
        } else {
            PointStatus::NotPropagated
        };
        assert_eq!(field::<PointStatus>(&c["status"]), want, "{c}");
        assert!(c.get("T").is_none());
    }
}

/// Where no three-switch control exists but the chain brings an optimum (l = 0.6, 61×61
/// lattice: `tests/optimal.rs`, direct transcription 2.584842), `solve --optimal` reports
/// it and exits 0: JSON `pmp` null and `optimal` beside the failed candidates; the text
/// says so.
#[test]
fn an_optimum_without_a_three_switch_control_exits_0() {
    let args = [
        "solve",
        "--l",
        "0.6",
        "--grid",
        "61",
        "--target=3.7699111843077517,-5.8643062867009474",
        "--optimal",
    ];
    let out = run_ok(&[&args[..], &["--json"]].concat());
    let v = json(&out);
    let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    assert_eq!(keys, ["region", "status", "candidates", "pmp", "optimal"]);
    assert_eq!(field::<PointStatus>(&v["status"]), PointStatus::Stalled);
    assert!(v["pmp"].is_null());
    let t = v["optimal"]["T"].as_f64().unwrap();
    assert!(t <= 2.584842 && t > 2.584842 - 1e-4, "{t}");
    assert_eq!(v["optimal"]["pmp_status"], "extremal");
    let out = run_ok(&args);
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(
        s.contains("no mode converged") && s.contains("no three-switch answer"),
        "{s}"
    );
    assert!(
        s.contains("time-optimal: T = 2.5847") && !s.contains("gap"),
        "{s}"
    );
}

#[test]
fn starts_needs_optimal_and_a_known_value() {
    for args in [
        &["solve", "--target", "1,2", "--starts", "all"][..],
        &["solve", "--target", "1,2", "--optimal", "--starts", "some"][..],
    ] {
        let out = run(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("--starts"),
            "{args:?}"
        );
    }
}

#[test]
fn repair_passes_needs_optimal_and_one_or_two() {
    let out = run(&["solve", "--target", "1,2", "--repair-passes", "2"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(err.contains("--repair-passes: needs --optimal"), "{err}");
    let sweep = ["sweep", "--grid", "5", "--optimal", "--csv", "/dev/null"];
    for bad in [
        "--repair-passes=0",
        "--repair-passes=3",
        "--repair-passes=-1",
        "--repair-passes=x",
    ] {
        let out = run(&[&sweep[..], &[bad]].concat());
        assert_eq!(out.status.code(), Some(2), "{bad}");
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(err.contains("repair"), "{bad}: {err}");
    }
}
