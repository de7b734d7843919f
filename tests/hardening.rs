//! The rows of the hardening table (issue 14): each input that once panicked, hung,
//! half-wrote or replaced a file, with what it does now. Every test here fails on the
//! code before the fix.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_regionmap"))
}

/// Runs with a deadline (a hang fails the test instead of blocking the suite).
fn run(args: &[&str]) -> Output {
    let mut child = bin()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("binary runs");
    let t0 = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if t0.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("{args:?} did not end within 60 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Exit status 2, no panic, and a message that contains every one of `needles`.
fn refused(args: &[&str], needles: &[&str]) {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
    }
}

fn params_file(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_owned()
}

const PAPER: &str = "link1_length = 1.0\ncom_distance = 0.2\nmass2 = 10\ninertia1 = 3.3333333333333335\ninertia2 = 3.3333333333333335\ntorque1_max = 2\ntorque2_max = 1\n";

/// No file of `dir` is a temporary or one of `names`.
fn nothing_left(dir: &Path, names: &[&str]) {
    for e in std::fs::read_dir(dir).unwrap() {
        let n = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!n.starts_with(".regionmap-"), "temporary {n} left");
        assert!(!names.contains(&n.as_str()), "{n} written");
    }
}

#[test]
fn p1_p2_huge_and_tiny_parameters_are_refused_by_range_not_a_panic() {
    refused(
        &["solve", "--target", "1,2", "--i2", "1e308"],
        &["--i2 = 1e308", "at most 1e4"],
    );
    refused(
        &["solve", "--target", "1,2", "--m1-max", "1e-308"],
        &["--m1-max", "at least 1e-3"],
    );
    refused(
        &[
            "boundary",
            "--i1",
            "1e155",
            "--i2",
            "1e155",
            "--csv",
            "/dev/null",
        ],
        &["--i1"],
    );
    let d = tempfile::tempdir().unwrap();
    let p = params_file(
        d.path(),
        "m.toml",
        &PAPER.replace("mass2 = 10", "mass2 = 1e-300"),
    );
    refused(
        &["boundary", "--params", &p, "--csv", "/dev/null"],
        &["inertia1/(mass2·link1_length²)"],
    );
    let p = params_file(
        d.path(),
        "t.toml",
        &PAPER.replace("torque1_max = 2", "torque1_max = 1e-300"),
    );
    refused(
        &["solve", "--target", "1,2", "--params", &p],
        &["torque1_max/torque2_max"],
    );
}

#[test]
fn h1_h2_boxes_and_targets_are_bounded() {
    let d = tempfile::tempdir().unwrap();
    let fig = d.path().join("f.svg");
    let csv = d.path().join("f.csv");
    let (fig, csv) = (fig.to_str().unwrap(), csv.to_str().unwrap());
    for args in [
        vec!["--extent", "1000", "--out", fig],
        vec!["boundary", "--extent", "1000", "--csv", csv],
        vec!["sweep", "--extent", "1000", "--csv", csv],
    ] {
        refused(&args, &["--extent = 1000.0", "at most 4π"]);
    }
    refused(
        &["solve", "--target", "100,100"],
        &["--target = 100.0", "within 4π"],
    );
    refused(&["solve", "--target", "1e308,0"], &["--target = 1e308"]);
    refused(
        &["trajectory", "--target", "1e308,0", "--out", fig],
        &["--target"],
    );
    refused(
        &["solve", "--target", "1,2", "--from", "1e5,0"],
        &["--from", "1e4"],
    );
    nothing_left(d.path(), &["f.svg", "f.csv"]);
}

#[test]
fn h3_a_hopeless_arm_ends_with_a_named_status() {
    // Inside the ranges but hopeless: every mode runs out of the target's budget.
    let o = run(&["solve", "--target", "1,2", "--m1-max", "1e-3", "--json"]);
    assert_eq!(o.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["status"], "budget_exhausted");
    refused(
        &["solve", "--target", "1,2", "--i2", "1e5"],
        &["--i2", "at most 1e4"],
    );
}

#[test]
fn h4_h5_params_must_be_a_small_regular_file() {
    let d = tempfile::tempdir().unwrap();
    let fifo = d.path().join("fifo.toml");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    refused(
        &[
            "solve",
            "--target",
            "1,2",
            "--params",
            fifo.to_str().unwrap(),
        ],
        &["not a regular file"],
    );
    refused(
        &["solve", "--target", "1,2", "--params", "/dev/zero"],
        &["not a regular file"],
    );
    let big = params_file(
        d.path(),
        "big.toml",
        &format!("{PAPER}# {}\n", "x".repeat(1 << 20)),
    );
    refused(
        &["solve", "--target", "1,2", "--params", &big],
        &["larger than 1048576 bytes"],
    );
}

#[test]
fn h6_the_drawn_link_is_bounded() {
    let d = tempfile::tempdir().unwrap();
    let fig = d.path().join("a.svg");
    let args = [
        "arm",
        "--target",
        "1,2",
        "--l2",
        "1e308",
        "--out",
        fig.to_str().unwrap(),
    ];
    refused(&args, &["--l2 = 1e308", "between 1e-3 and 100"]);
}

#[test]
fn o1_a_failing_second_output_leaves_the_first_untouched() {
    // /dev/full fails every write with ENOSPC: the full-disk case, without a full disk.
    let d = tempfile::tempdir().unwrap();
    let fig = d.path().join("t.svg");
    std::fs::write(&fig, b"old").unwrap();
    let o = run(&[
        "trajectory",
        "--target",
        "1,2",
        "--out",
        fig.to_str().unwrap(),
        "--csv",
        "/dev/full",
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(
        std::fs::read(&fig).unwrap(),
        b"old",
        "the figure was replaced"
    );
    nothing_left(d.path(), &[]);
}

// O3 (SIGINT/SIGTERM remove the temporaries, exit 130/143): the interrupted-run test of
// `tests/cli_map.rs`.

#[test]
fn o4_long_legal_names_work_and_too_long_derived_names_are_refused_before_work() {
    let d = tempfile::tempdir().unwrap();
    let long = d.path().join(format!("{}.csv", "y".repeat(250)));
    let o = run(&["boundary", "--csv", long.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(long.is_file());
    let fig = d.path().join(format!("{}.svg", "x".repeat(245)));
    refused(
        &["--out", fig.to_str().unwrap(), "--grid", "5"],
        &["--boundary-csv", "longer than 255 bytes"],
    );
}

#[test]
fn o5_special_files_and_links_are_written_through_never_replaced() {
    use std::os::unix::fs::FileTypeExt;
    let o = run(&["boundary", "--csv", "/dev/null"]);
    assert!(o.status.success());
    assert!(
        std::fs::metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device()
    );
    let d = tempfile::tempdir().unwrap();
    let real = d.path().join("real.csv");
    let link = d.path().join("link.csv");
    std::fs::write(&real, b"old").unwrap();
    std::os::unix::fs::symlink("real.csv", &link).unwrap();
    let o = run(&["boundary", "--csv", link.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(
        std::fs::read_to_string(&real)
            .unwrap()
            .starts_with("alpha,beta")
    );
    // A pipe with a reader gets the CSV; a pipe without one is an error, not a hang.
    let o = bin()
        .args(["sweep", "--grid", "3", "--csv", "/dev/stdout"])
        .stdout(Stdio::piped())
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("phi1_T,phi2_T,region"));
    let fifo = d.path().join("fifo.csv");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    refused(
        &["boundary", "--csv", fifo.to_str().unwrap()],
        &["no process reads"],
    );
    let dangling = d.path().join("dangling.csv");
    std::os::unix::fs::symlink("nowhere.csv", &dangling).unwrap();
    refused(
        &["boundary", "--csv", dangling.to_str().unwrap()],
        &["symbolic link to nothing"],
    );
}

#[test]
fn o6_two_outputs_naming_one_file_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let a = d.path().join("a.svg");
    let b = d.path().join("b.csv");
    let (a, b) = (a.to_str().unwrap(), b.to_str().unwrap());
    refused(
        &["--out", a, "--csv", a, "--grid", "5"],
        &["--csv", "--out", "name the same file"],
    );
    refused(
        &["--out", a, "--csv", b, "--boundary-csv", b, "--grid", "5"],
        &["name the same file"],
    );
    refused(
        &["trajectory", "--target", "1,2", "--out", a, "--csv", a],
        &["name the same file"],
    );
    nothing_left(d.path(), &["a.svg", "b.csv"]);
}

#[test]
fn v1_the_tolerance_range_is_where_the_paper_s_example_solves() {
    refused(
        &["solve", "--target", "1,2", "--tol", "1e-7"],
        &["--tol = 1e-7", "between 1e-14 and 1e-9"],
    );
    // At the loosest tolerance allowed the paper's example and a 21×21 map solve.
    let o = run(&["solve", "--target", "1,2", "--tol", "1e-9", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["status"], "ok");
    assert!((v["T"].as_f64().unwrap() - 2.146970).abs() < 1e-6);
    let d = tempfile::tempdir().unwrap();
    let fig = d.path().join("m.svg");
    let o = run(&[
        "--tol",
        "1e-9",
        "--grid",
        "21",
        "--out",
        fig.to_str().unwrap(),
        "--no-progress",
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("441 of 441 targets solved"));
}

#[test]
fn v2_params_errors_name_the_key_and_the_line() {
    let d = tempfile::tempdir().unwrap();
    let dup = params_file(d.path(), "dup.toml", &format!("{PAPER}mass2 = 11\n"));
    refused(
        &["solve", "--target", "1,2", "--params", &dup],
        &["line 8", "mass2 = 11", "duplicate key"],
    );
    let syn = params_file(
        d.path(),
        "syn.toml",
        "link1_length = 1.0\ncom_distance = \n",
    );
    refused(
        &["solve", "--target", "1,2", "--params", &syn],
        &["line 2", "com_distance"],
    );
}

#[test]
fn v3_numbers_are_trimmed_everywhere() {
    let a = run(&["solve", "--target", " 1 , 2 ", "--l", " 0.5", "--json"]);
    let b = run(&["solve", "--target", "1,2", "--l", "0.5", "--json"]);
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    assert_eq!(a.stdout, b.stdout);
    let d = tempfile::tempdir().unwrap();
    let fig = d.path().join("m.svg");
    let o = run(&[
        "--grid",
        " 5 ",
        "--out",
        fig.to_str().unwrap(),
        "--no-progress",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
