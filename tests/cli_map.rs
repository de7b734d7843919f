//! The region-map commands as a user runs them.

use std::path::Path;
use std::process::{Command, Output};
use std::time::Duration;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_regionmap"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("binary runs")
}

fn dir() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

#[test]
fn main_command_writes_figure_and_both_csv_files() {
    let d = dir();
    let out = d.path().join("fig2.png");
    let o = run(&["--l", "0.2", "--out", out.to_str().unwrap(), "--grid", "11"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let png = std::fs::read(&out).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let grid = std::fs::read_to_string(d.path().join("fig2.csv")).unwrap();
    let bnd = std::fs::read_to_string(d.path().join("fig2-boundary.csv")).unwrap();
    assert_eq!(
        grid.lines().next().unwrap(),
        "phi1_T,phi2_T,region,one_switch_control,alpha,beta,t1,t2,t3,T,residual,status,T_other_beta,of_region_kind"
    );
    assert_eq!(grid.lines().count(), 1 + 121);
    assert_eq!(
        bnd.lines().next().unwrap(),
        "alpha,beta,t_fixed,t_solved,T,phi1_T,phi2_T"
    );
    assert!(!grid.contains("NaN") && !bnd.contains("NaN"));
    assert!(err.contains("121 of 121"), "{err}");
    // No progress bar when stderr is not a terminal.
    assert!(!err.contains("targets ("), "{err}");
    // SVG by extension, with the CSV files where asked.
    let svg = d.path().join("map.svg");
    let csv = d.path().join("g.csv");
    let bcsv = d.path().join("b.csv");
    let o = run(&[
        "--out",
        svg.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
        "--boundary-csv",
        bcsv.to_str().unwrap(),
        "--grid",
        "5",
        "--l",
        "0.3",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));
    assert!(csv.exists() && bcsv.exists());
}

#[test]
fn boundary_and_sweep_subcommands_write_the_same_formats() {
    let d = dir();
    let b = d.path().join("b.csv");
    let o = run(&[
        "boundary",
        "--l",
        "0.2",
        "--csv",
        b.to_str().unwrap(),
        "--extent",
        "2",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&b).unwrap();
    assert!(text.starts_with("alpha,beta,t_fixed,t_solved,T,phi1_T,phi2_T\n"));
    // Four branches, each from the start (a row with T = 0).
    assert_eq!(
        text.lines()
            .filter(|l| l.split(',').nth(4) == Some("0.0"))
            .count(),
        4
    );
    let g = d.path().join("g.csv");
    let o = run(&[
        "sweep",
        "--grid",
        "7",
        "--csv",
        g.to_str().unwrap(),
        "--no-progress",
        "--m1-max",
        "0.8",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&g).unwrap();
    assert_eq!(text.lines().count(), 50);
}

#[test]
fn bad_map_input_exits_2_before_any_work() {
    let d = dir();
    let ok = d.path().join("f.svg");
    let okp = ok.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--out", okp, "--grid", "1"], "--grid"),
        (vec!["--out", okp, "--grid", "2002"], "--grid"),
        (vec!["--out", okp, "--extent", "nan"], "--extent"),
        (vec!["--out", okp, "--extent", "-1"], "--extent"),
        (vec!["--out", okp, "--extent", "0"], "--extent"),
        (vec!["--out", okp, "--extent", "inf"], "--extent"),
        (vec!["--out", "/nonexistent/dir/f.svg"], "/nonexistent/dir"),
        (
            vec!["--out", okp, "--csv", "/nonexistent/dir/f.csv"],
            "--csv",
        ),
        (vec!["--out", "fig2.jpg"], "fig2.jpg"),
        (vec!["--out", "fig2"], "fig2"),
        (vec!["--out", okp, "--l", "-0.2"], "--l"),
        (vec!["--out", okp, "--from", "nan,0"], "--from"),
        (vec![], "--out"),
        (vec!["sweep", "--grid", "0", "--csv", "x.csv"], "--grid"),
        (vec!["boundary", "--csv", "/nonexistent/b.csv"], "--csv"),
        (
            vec!["boundary", "--csv", "b.csv", "--extent", "-3"],
            "--extent",
        ),
    ];
    for (args, name) in cases {
        let o = run(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(name), "{args:?} does not name {name}: {err}");
        assert!(!err.contains("panicked"));
        assert!(!err.contains("wrote"), "{args:?} wrote something: {err}");
    }
    assert!(!ok.exists());
}

fn assert_absent(paths: &[&Path]) {
    for p in paths {
        assert!(!p.exists(), "{} left behind", p.display());
    }
}

#[test]
fn an_interrupted_sweep_leaves_no_files_under_the_final_names() {
    let d = dir();
    let out = d.path().join("big.png");
    let csv = d.path().join("big.csv");
    let bcsv = d.path().join("big-boundary.csv");
    // SIGINT and SIGTERM (issue 14, row O3) also remove the temporaries and exit with
    // 128 + the signal; SIGKILL cannot be caught, but still leaves no final name.
    for signal in ["-INT", "-TERM", "-KILL"] {
        let mut child = bin()
            .args([
                "--out",
                out.to_str().unwrap(),
                "--grid",
                "401",
                "--l",
                "0.4",
                "--no-progress",
            ])
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(1500));
        let status = Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
        let st = child.wait().unwrap();
        assert!(!st.success(), "the run finished before the signal");
        assert_absent(&[&out, &csv, &bcsv]);
        if signal != "-KILL" {
            assert_eq!(st.code(), Some(if signal == "-INT" { 130 } else { 143 }));
            for e in std::fs::read_dir(d.path()).unwrap() {
                let n = e.unwrap().file_name().to_string_lossy().into_owned();
                assert!(
                    !n.starts_with(".regionmap-"),
                    "{signal}: temporary {n} left"
                );
            }
        }
        // SIGKILL leaves its temporaries; the next signal's run must not see them.
        for e in std::fs::read_dir(d.path()).unwrap() {
            std::fs::remove_file(e.unwrap().path()).unwrap();
        }
    }
}
