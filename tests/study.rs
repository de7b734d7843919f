//! Parameter studies: the same bytes however the jobs are split, reruns that do only what
//! is missing, the same answer as the map command, and bad studies refused by name.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_regionmap"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("binary runs")
}

fn ok(o: &Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{err}");
    err
}

/// `regionmap study run` of the example study into `dir`, with `extra` arguments.
fn run_example(dir: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["study", "run"];
    let study = example();
    args.push(&study);
    args.extend(["--out-dir", s(dir)]);
    args.extend(extra);
    run(&args)
}

fn example() -> String {
    format!(
        "{}/tests/data/study-example.toml",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Every file under `dir` but the manifests, by relative path.
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().unwrap() != "manifest.json" {
                let rel = p.strip_prefix(dir).unwrap().to_owned();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

const L035: &str = "l=0.35_i1=0.3333333333333333_i2=0.3333333333333333_m1_max=2.0";

#[test]
fn the_example_study_gives_the_same_bytes_unsharded_and_in_three_shards() {
    let d = tempfile::tempdir().unwrap();
    let (one, three) = (d.path().join("one"), d.path().join("three"));
    ok(&run_example(&one, &[]));
    for k in 1..=3 {
        let shard = format!("{k}/3");
        let err = ok(&run_example(&three, &["--shard", &shard]));
        assert!(err.contains(&format!("shard {k}/3")), "{err}");
    }
    ok(&run(&["study", "merge", s(&one)]));
    ok(&run(&["study", "merge", s(&three)]));
    let (a, b) = (files(&one), files(&three));
    // 4 jobs × (grid, boundary, map) + study.json, summary.csv, atlas.svg.
    assert_eq!(a.len(), 4 * 3 + 3, "{:?}", a.keys().collect::<Vec<_>>());
    assert_eq!(a, b);
    let summary = String::from_utf8(a[Path::new("summary.csv")].clone()).unwrap();
    let rows: Vec<&str> = summary.lines().collect();
    assert_eq!(rows.len(), 5);
    assert!(rows[0].starts_with("job,id,l,i1,i2,m1_max,params,job_status,reason,points,ok,"));
    for (k, l) in ["0.0", "0.2", "0.35", "0.5"].iter().enumerate() {
        let f: Vec<&str> = rows[k + 1].split(',').collect();
        assert_eq!(
            (f[0], f[2], f[7], f[9], f[10]),
            (&*k.to_string(), *l, "done", "441", "441")
        );
    }
    // The manifest of each job vouches for its files.
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(one.join("manifest.json")).unwrap()).unwrap();
    for e in m.as_array().unwrap() {
        let id = e["job"]["id"].as_str().unwrap();
        for f in e["files"].as_array().unwrap() {
            let bytes =
                std::fs::read(one.join("jobs").join(id).join(f["name"].as_str().unwrap())).unwrap();
            assert_eq!(f["bytes"].as_u64().unwrap(), bytes.len() as u64);
            assert_eq!(f["sha256"], regionmap::study::sha256(&bytes));
        }
        assert!(e["run"]["wall_s"].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn a_job_gives_the_map_command_s_files_for_its_arm() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("study");
    ok(&run_example(&dir, &["--shard", "3/4"]));
    let fig = d.path().join("fig.svg");
    ok(&run(&[
        "--l",
        "0.35",
        "--grid",
        "21",
        "--out",
        s(&fig),
        "--no-progress",
    ]));
    let job = dir.join("jobs").join(L035);
    for (ours, theirs) in [
        ("grid.csv", "fig.csv"),
        ("boundary.csv", "fig-boundary.csv"),
        ("map.svg", "fig.svg"),
    ] {
        assert!(
            std::fs::read(job.join(ours)).unwrap() == std::fs::read(d.path().join(theirs)).unwrap(),
            "{ours} differs from the map command's {theirs}"
        );
    }
}

#[test]
fn a_rerun_does_only_the_jobs_that_are_missing_or_do_not_verify() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("study");
    ok(&run_example(&dir, &[]));
    let before = files(&dir);
    let jobs: Vec<PathBuf> = {
        let mut v: Vec<PathBuf> = std::fs::read_dir(dir.join("jobs"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        v.sort();
        v
    };
    // l = 0.0, 0.2, 0.35, 0.5 sort in job order.
    std::fs::remove_file(jobs[1].join("manifest.json")).unwrap();
    let mut grid = std::fs::read(jobs[2].join("grid.csv")).unwrap();
    grid[10] ^= 1;
    std::fs::write(jobs[2].join("grid.csv"), grid).unwrap();
    std::fs::write(
        jobs[3].join(".regionmap-999999-0.tmp"),
        b"left by a killed run",
    )
    .unwrap();
    let err = ok(&run_example(&dir, &[]));
    let line = |k: usize| {
        err.lines()
            .find(|l| l.starts_with(&format!("job {k} of 4")))
            .unwrap()
    };
    assert!(line(1).contains("skipped"), "{err}");
    assert!(line(2).contains("done in"), "{err}");
    assert!(line(3).contains("done in"), "{err}");
    assert!(line(4).contains("skipped"), "{err}");
    assert!(err.contains("2 run, 2 skipped, 0 failed"), "{err}");
    assert_eq!(files(&dir), {
        let mut b = before;
        b.insert(
            jobs[3]
                .strip_prefix(&dir)
                .unwrap()
                .join(".regionmap-999999-0.tmp"),
            b"left by a killed run".to_vec(),
        );
        b
    });
    ok(&run(&["study", "merge", s(&dir)]));
}

#[test]
fn merge_names_the_jobs_that_are_not_complete() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("study");
    ok(&run_example(&dir, &["--shard", "1/3"]));
    let o = run(&["study", "merge", s(&dir)]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("2 of 4 jobs are not complete"), "{err}");
    assert!(
        err.contains("job 1 (l=0.2_") && err.contains("job 2 (l=0.35_"),
        "{err}"
    );
    assert!(!dir.join("summary.csv").exists());
}

#[test]
fn the_shard_of_a_slurm_array_task_comes_from_its_variables() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("study");
    let o = bin()
        .args(["study", "run", &example(), "--out-dir", s(&dir)])
        .env("SLURM_ARRAY_TASK_ID", "2")
        .env("SLURM_ARRAY_TASK_MIN", "1")
        .env("SLURM_ARRAY_TASK_MAX", "3")
        .env("SLURM_ARRAY_TASK_COUNT", "3")
        .output()
        .unwrap();
    let err = ok(&o);
    assert!(err.contains("shard 2/3: 1 job: 1 run"), "{err}");
    assert!(err.contains("job 2 of 4 (l=0.2_"), "{err}");
    // --shard wins over the variables.
    let o = bin()
        .args([
            "study",
            "run",
            &example(),
            "--out-dir",
            s(&dir),
            "--shard",
            "3/3",
        ])
        .env("SLURM_ARRAY_TASK_ID", "2")
        .env("SLURM_ARRAY_TASK_COUNT", "3")
        .output()
        .unwrap();
    assert!(ok(&o).contains("shard 3/3"));
}

fn study_file(d: &Path, text: &str) -> PathBuf {
    let p = d.join("s.toml");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn bad_studies_and_shards_exit_2_naming_the_key_or_the_rule() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    let cases: [(&str, &[&str]); 8] = [
        ("[arms]\nlx = [0.2]\n", &["unknown field `lx`", "line 2"]),
        ("[arms]\nl = [-0.5]\n", &["arms.l", "job 0"]),
        ("[arms]\nl = []\n", &["arms.l", "at least one value"]),
        ("[study]\ngrid = 1\n[arms]\nl = [0.2]\n", &["study.grid"]),
        (
            "[study]\nfigure = \"gif\"\n[arms]\nl = [0.2]\n",
            &["study.figure"],
        ),
        ("[arms]\nl = [0.2, 0.2]\n", &["same name"]),
        (
            "[arms]\nl = [0.2]\nparams = [\"a.toml\"]\n",
            &["arms.params", "not both"],
        ),
        ("[study]\ngrid = 21\n", &["missing field `arms`"]),
    ];
    for (text, needles) in cases {
        let p = study_file(d.path(), text);
        let o = run(&["study", "run", s(&p), "--out-dir", s(&out)]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{text}: {err}");
        for n in needles {
            assert!(err.contains(n), "{text}: `{n}` not in {err}");
        }
    }
    for shard in ["0/3", "4/3", "a/b", "3"] {
        let o = run_example(&out, &["--shard", shard]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{shard}: {err}");
        assert!(
            err.contains("--shard") && err.contains("1 ≤ K ≤ N"),
            "{err}"
        );
    }
    let o = run(&["study", "merge", s(d.path())]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a study folder"));
}

#[test]
fn a_folder_holds_one_study() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    ok(&run_example(&out, &["--shard", "1/4"]));
    let p = study_file(d.path(), "[study]\ngrid = 11\n[arms]\nl = [0.2]\n");
    let o = run(&["study", "run", s(&p), "--out-dir", s(&out)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("holds another study"));
}

#[test]
fn a_study_of_params_files_reports_seconds_too() {
    let d = tempfile::tempdir().unwrap();
    let data = format!("{}/tests/data", env!("CARGO_MANIFEST_DIR"));
    std::fs::copy(
        format!("{data}/paper-4.1.toml"),
        d.path().join("paper.toml"),
    )
    .unwrap();
    let p = study_file(
        d.path(),
        "[study]\ngrid = 11\nextent = 2.0\n[arms]\nparams = [\"paper.toml\"]\n",
    );
    let out = d.path().join("out");
    ok(&run(&["study", "run", s(&p), "--out-dir", s(&out)]));
    ok(&run(&["study", "merge", s(&out)]));
    let grid = std::fs::read(out.join("jobs/params=paper/grid.csv")).unwrap();
    let csv = d.path().join("sweep.csv");
    ok(&run(&[
        "sweep",
        "--params",
        &format!("{data}/paper-4.1.toml"),
        "--grid",
        "11",
        "--extent",
        "2",
        "--csv",
        s(&csv),
        "--no-progress",
    ]));
    assert!(
        grid == std::fs::read(&csv).unwrap(),
        "the job's grid differs from `sweep`'s"
    );
    let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let mut lines = summary.lines();
    let h: Vec<&str> = lines.next().unwrap().split(',').collect();
    let r: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| -> f64 {
        r[h.iter().position(|c| *c == name).unwrap()]
            .parse()
            .unwrap()
    };
    assert_eq!(r[6], "paper.toml");
    for t in ["T_min", "T_median", "T_max"] {
        // Data (4.1): the time unit is sqrt(m L1²/M2⁰) = sqrt(10) s.
        let ratio = col(&format!("{t}_s")) / col(t);
        assert!((ratio - 10f64.sqrt()).abs() < 1e-12, "{t}: {ratio}");
    }
}

#[test]
fn an_optimal_study_reports_the_gap_and_matches_the_optimal_sweep() {
    let d = tempfile::tempdir().unwrap();
    let p = study_file(
        d.path(),
        "[study]\ngrid = 7\noptimal = true\n[arms]\nl = [0.5]\n",
    );
    let out = d.path().join("out");
    ok(&run(&["study", "run", s(&p), "--out-dir", s(&out)]));
    ok(&run(&["study", "merge", s(&out)]));
    let job = out.join("jobs/l=0.5_i1=0.3333333333333333_i2=0.3333333333333333_m1_max=2.0");
    assert!(job.join("gap.svg").is_file());
    let csv = d.path().join("sweep.csv");
    ok(&run(&[
        "sweep",
        "--optimal",
        "--l",
        "0.5",
        "--grid",
        "7",
        "--csv",
        s(&csv),
        "--no-progress",
    ]));
    let grid = std::fs::read_to_string(job.join("grid.csv")).unwrap();
    assert!(grid == std::fs::read_to_string(&csv).unwrap());
    let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let mut lines = summary.lines();
    let h: Vec<&str> = lines.next().unwrap().split(',').collect();
    let r: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| r[h.iter().position(|c| *c == name).unwrap()];
    // Recompute the gap statistics from the grid CSV itself.
    let mut rd = csv_rows(&grid);
    let gi = rd.0.iter().position(|c| c == "gap").unwrap();
    let mut gaps: Vec<f64> = rd.1.iter_mut().filter_map(|r| r[gi].parse().ok()).collect();
    gaps.sort_by(f64::total_cmp);
    assert_eq!(
        col("gap_max").parse::<f64>().unwrap(),
        *gaps.last().unwrap()
    );
    let share: f64 = col("three_switch_optimal_share").parse().unwrap();
    assert!((0.0..=1.0).contains(&share));
    assert!(col("certified").parse::<usize>().unwrap() <= 48);
    // Certified relays on order-2 arcs, counted from the grid CSV's named bunches.
    let (pi, bi) = (
        rd.0.iter().position(|c| c == "T_opt_pmp_status").unwrap(),
        rd.0.iter().position(|c| c == "T_opt_bunch").unwrap(),
    );
    let relays =
        rd.1.iter()
            .filter(|r| r[pi] == "extremal" && r[bi].starts_with("M") && r[bi].contains("_order2"))
            .count();
    assert_eq!(col("order2_relays").parse::<usize>().unwrap(), relays);
}

fn csv_rows(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = text.lines();
    let h = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (h, rows)
}
