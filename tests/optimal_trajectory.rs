//! The time-optimal control you can export: `trajectory --optimal --csv` and the JSON's
//! `optimal.control`, re-simulated by an independent integrator (the
//! `differential-equations` crate), meet the target. Bang arcs are integrated at their
//! constant torque, singular arcs at the linear interpolant of the exported torque.

mod common;

use std::process::{Command, Output};

use regionmap::model::Arm;
use serde_json::Value;

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_regionmap"))
        .args(args)
        .output()
        .expect("binary runs")
}

/// One arc of the JSON's `optimal.control`.
struct JsonArc {
    drive: usize,
    from: f64,
    to: f64,
    singular: Option<Vec<[f64; 2]>>,
    torque: f64,
}

fn arcs(v: &Value) -> Vec<JsonArc> {
    v["optimal"]["control"]
        .as_array()
        .expect("optimal.control")
        .iter()
        .map(|a| JsonArc {
            drive: a["drive"].as_u64().unwrap() as usize,
            from: a["from"].as_f64().unwrap(),
            to: a["to"].as_f64().unwrap(),
            singular: (a["kind"] == "singular").then(|| {
                a["samples"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
                    .collect()
            }),
            torque: a["torque"].as_f64().unwrap_or(f64::NAN),
        })
        .collect()
}

/// Linear interpolation in `[t, v]` points; where a time repeats (a jump), the later
/// value, or with `left` the earlier.
fn lerp(p: &[[f64; 2]], t: f64, left: bool) -> f64 {
    if left {
        let k = p.partition_point(|q| q[0] < t);
        if k < p.len() && p[k][0] == t {
            return p[k][1];
        }
    }
    let k = p.partition_point(|q| q[0] <= t).clamp(1, p.len() - 1);
    let ([t0, v0], [t1, v1]) = (p[k - 1], p[k]);
    if t1 > t0 {
        v0 + (v1 - v0) * (t - t0) / (t1 - t0)
    } else {
        v1
    }
}

struct Case {
    l: f64,
    target: [f64; 2],
    singular: bool,
}

const CASES: [Case; 3] = [
    Case {
        l: 0.5,
        target: [1.0, -3.0],
        singular: true,
    },
    Case {
        l: 0.5,
        target: [1.0, 2.0],
        singular: false,
    },
    Case {
        l: 0.2,
        target: [3.0, -2.0],
        singular: false,
    },
];

fn solve_json(c: &Case) -> Value {
    let (l, tg) = (c.l.to_string(), format!("{},{}", c.target[0], c.target[1]));
    let o = run(&["solve", "--optimal", "--json", "--l", &l, "--target", &tg]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn end_error(x: [f64; 4], target: [f64; 2]) -> f64 {
    let xf = [target[0], 0.0, target[1], 0.0];
    (0..4).map(|i| (x[i] - xf[i]).abs()).fold(0.0, f64::max)
}

/// A piece `[a, b]` with each torque linear between its values at both ends.
type Piece = (f64, f64, [[f64; 2]; 2]);

/// Re-simulates the pieces in order from rest at the start and checks the end state.
fn assert_meets_target(c: &Case, arm: &Arm, pieces: &[Piece], what: &str) {
    let mut x = [0.0; 4];
    for &(a, b, ends) in pieces {
        let torque = |t: f64| -> [f64; 2] {
            let w = (t - a) / (b - a);
            std::array::from_fn(|d| ends[d][0] + w * (ends[d][1] - ends[d][0]))
        };
        x = common::reference_piece(arm, x, a, b, &torque);
    }
    let err = end_error(x, c.target);
    eprintln!(
        "l = {}, target {:?}: {what} re-simulated, end error {err:.2e}",
        c.l, c.target
    );
    assert!(
        err <= 1e-6,
        "l = {}, {:?}: end error {err:e}",
        c.l,
        c.target
    );
}

#[test]
fn the_optimal_trajectory_csv_re_simulates_to_the_target() {
    let d = tempfile::tempdir().unwrap();
    for c in &CASES {
        let v = solve_json(c);
        let t_opt = v["optimal"]["T"].as_f64().unwrap();
        let arc_list = arcs(&v);
        assert_eq!(arc_list.iter().any(|a| a.singular.is_some()), c.singular);
        let csv = d.path().join("opt.csv");
        let (l, tg) = (c.l.to_string(), format!("{},{}", c.target[0], c.target[1]));
        let o = run(&[
            "trajectory",
            "--optimal",
            "--l",
            &l,
            "--target",
            &tg,
            "--dt",
            "0.001",
            "--out",
            d.path().join("opt.svg").to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(&csv).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next().unwrap(), "t,phi1,dphi1,phi2,dphi2,M1,M2");
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
        let last = rows.last().unwrap();
        assert!(
            (last[0] - t_opt).abs() <= 1e-9,
            "last row at {} vs T = {t_opt}",
            last[0]
        );
        // A row at every arc boundary: switchings, singular entry and exit, T.
        for a in &arc_list {
            for t in [a.from, a.to] {
                assert!(
                    rows.iter().any(|r| (r[0] - t).abs() <= 1e-12),
                    "no row at {t}"
                );
            }
        }
        // Re-simulate from the rows alone (and the arc kinds): bang torques constant from
        // the row that opens each interval, singular torques linear between rows (over the
        // last interval before the exit, extrapolated from the two rows before it).
        let arm = Arm::paper().with_l(c.l).unwrap();
        let on_singular = |d: usize, t: f64| {
            arc_list
                .iter()
                .any(|a| a.drive == d + 1 && a.singular.is_some() && t >= a.from && t < a.to)
        };
        let mut pieces = Vec::new();
        for k in 0..rows.len() - 1 {
            let (a, b) = (rows[k][0], rows[k + 1][0]);
            if b <= a {
                continue;
            }
            let mid = 0.5 * (a + b);
            let ends: [[f64; 2]; 2] = std::array::from_fn(|d| {
                let col = 5 + d;
                if !on_singular(d, mid) {
                    return [rows[k][col]; 2];
                }
                if on_singular(d, b) {
                    [rows[k][col], rows[k + 1][col]]
                } else {
                    // The row at the exit holds the bang torque after it.
                    let (t0, m0) = (rows[k - 1][0], rows[k - 1][col]);
                    let slope = (rows[k][col] - m0) / (a - t0);
                    [rows[k][col], rows[k][col] + slope * (b - a)]
                }
            });
            pieces.push((a, b, ends));
        }
        assert_meets_target(c, &arm, &pieces, "CSV");
    }
}

#[test]
fn the_json_control_re_simulates_to_the_target() {
    for c in &CASES {
        let v = solve_json(c);
        let arc_list = arcs(&v);
        let arm = Arm::paper().with_l(c.l).unwrap();
        let mut cuts: Vec<f64> = arc_list.iter().flat_map(|a| [a.from, a.to]).collect();
        for a in &arc_list {
            if let Some(s) = &a.singular {
                assert!(s.len() >= 2);
                assert_eq!(s.first().unwrap()[0], a.from);
                assert_eq!(s.last().unwrap()[0], a.to);
                cuts.extend(s.iter().map(|p| p[0]));
            }
        }
        cuts.sort_by(f64::total_cmp);
        cuts.dedup();
        let mut pieces = Vec::new();
        for w in cuts.windows(2) {
            let (a, b) = (w[0], w[1]);
            // On each piece the torque is linear: its values at both ends.
            let mid = 0.5 * (a + b);
            let ends: [[f64; 2]; 2] = std::array::from_fn(|d| {
                let arc = arc_list
                    .iter()
                    .find(|r| r.drive == d + 1 && r.from <= mid && mid < r.to)
                    .expect("every instant has an arc");
                match &arc.singular {
                    Some(s) => [lerp(s, a, false), lerp(s, b, true)],
                    None => [arc.torque; 2],
                }
            });
            pieces.push((a, b, ends));
        }
        assert_meets_target(c, &arm, &pieces, "JSON control");
    }
}

#[test]
fn the_structure_is_read_alike_from_the_optimum_and_from_its_tabulated_control() {
    use regionmap::pipeline::Problem;
    for c in &CASES {
        let arm = Arm::paper().with_l(c.l).unwrap();
        let problem = Problem::builder().arm(arm).build().unwrap();
        let t = problem.solve_optimal(c.target).unwrap();
        let o = t.analysis.as_ref().unwrap().optimum.as_ref().unwrap();
        let control = problem.optimal_control(&t).unwrap();
        assert_eq!(o.structure(), control.structure(), "{:?}", c.target);
        assert_eq!(o.structure().has_singular_arc(), c.singular);
        let counts = o.switch_counts();
        assert_eq!(
            [o.structure().sign_changes(0), o.structure().sign_changes(1)],
            counts
        );
    }
}
