//! The figure models of the pipeline's answers: what each figure shows, with its labels
//! and units, built from a [`Problem`] and its answers (the command line only picks the
//! file format).

use super::axes::minus;
use super::trajectory::{Band, Comparison};
use super::{ArmFigure, Fig3, Geometry, Units};
use crate::control::{ArcKind, Control};
use crate::modes::OneSwitch;
use crate::pipeline::{OptimalTrajectory, Problem, TargetAnswer, Trajectory};
use crate::three_switch::ModeSolution;

/// The named switching instants of a three-switch solution: `t1 (M1)`, `t2 (M2)`, …
/// (the drive each belongs to depends on which one switches once).
pub fn instants(best: &ModeSolution) -> Vec<(String, f64)> {
    let t = best.times;
    let (once, twice) = match best.mode.kind {
        OneSwitch::M1 => ("M1", "M2"),
        OneSwitch::M2 => ("M2", "M1"),
    };
    vec![
        (format!("t1 ({once})"), t.t1),
        (format!("t2 ({twice})"), t.t2),
        (format!("t3 ({twice})"), t.t3),
    ]
}

/// `(1, −2)`: a target as written in titles, with real minus signs.
fn pair(p: [f64; 2]) -> String {
    minus(format!("({}, {})", p[0], p[1]))
}

/// The axis units of a problem: SI with a params file, else dimensionless.
pub fn units(problem: &Problem) -> Units {
    match problem.scale() {
        Some(s) => Units {
            time: s.time,
            torque: s.torque,
            si: true,
        },
        None => Units::DIMENSIONLESS,
    }
}

/// Fig. 3 of an answer: its time histories (`traj`) and switching instants.
///
/// # Panics
/// When `t` has no solution (then there is no trajectory either).
pub fn fig3<'a>(problem: &Problem, t: &TargetAnswer, traj: &'a Trajectory) -> Fig3<'a> {
    let best = t.answer.best().expect("a trajectory has a solution");
    let u = units(problem);
    let arm = problem.arm();
    let target = t.endpoints.target;
    Fig3 {
        samples: &traj.samples,
        control: Control::from_relay(&traj.control),
        instants: instants(best),
        marks: Vec::new(),
        bands: Vec::new(),
        compare: None,
        title: format!(
            "Target {}: mode {}, T = {:.6}{}  (l = {}, M1⁰/M2⁰ = {})",
            pair(target),
            best.mode,
            best.times.t_final * u.time,
            if u.si { " s" } else { "" },
            arm.l(),
            arm.m1_max()
        ),
        units: u,
    }
}

/// The geometry drawn for a problem: lengths in m with a params file, else in units of
/// L1; `l2` is the drawn length of link 2 over L1.
pub fn geometry(problem: &Problem, l2: f64) -> Geometry {
    let (len, unit) = match problem.si() {
        Some(si) => (si.link1_length, "m"),
        None => (1.0, "L1"),
    };
    Geometry {
        link1: len,
        link2: l2 * len,
        com: problem.arm().l() * len,
        unit,
    }
}

/// The moving arm of an answer at `instants` evenly spaced times.
///
/// # Panics
/// When `t` has no solution.
pub fn arm_figure<'a>(
    problem: &Problem,
    t: &TargetAnswer,
    traj: &'a Trajectory,
    l2: f64,
    instants: usize,
) -> ArmFigure<'a> {
    let best = t.answer.best().expect("a trajectory has a solution");
    let target = t.endpoints.target;
    let u = units(problem);
    ArmFigure {
        samples: &traj.samples,
        geometry: geometry(problem, l2),
        instants,
        title: format!(
            "Target {}: mode {}, T = {:.4}{}  (l = {}, L2/L1 = {})",
            pair(target),
            best.mode,
            best.times.t_final * u.time,
            if u.si { " s" } else { "" },
            problem.arm().l(),
            l2
        ),
        frame: None,
        units: u,
    }
}

/// The named instants of a general control: every switch of a drive between bang arcs,
/// `M1`, `M2` (singular arcs are shaded instead, see [`singular_bands`]).
pub fn control_instants(c: &Control) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    for d in 0..2 {
        let arcs: Vec<_> = c.drive_arcs(d).collect();
        for w in arcs.windows(2) {
            let bang = |a: &crate::control::DriveArc| matches!(a.kind, ArcKind::Bang { .. });
            if bang(w[0]) && bang(w[1]) {
                out.push((format!("M{}", d + 1), w[1].from));
            }
        }
    }
    out.sort_by(|a, b| a.1.total_cmp(&b.1));
    out
}

/// The singular arcs of a control as shaded bands, `M1 singular`.
pub fn singular_bands(c: &Control) -> Vec<Band> {
    c.singular_arcs()
        .map(|a| Band {
            from: a.from,
            to: a.to,
            label: format!("M{} singular", a.drive),
        })
        .collect()
}

/// `T = 1.717119 s` or `T = 1.717119`.
fn duration(t: f64, u: Units, digits: usize) -> String {
    if u.si {
        format!("{:.*} s", digits, t * u.time)
    } else {
        format!("{t:.digits$}")
    }
}

/// The title of a figure of the optimum: T, the three-switch T and the gap.
fn optimal_title(problem: &Problem, t: &TargetAnswer, opt: &OptimalTrajectory) -> String {
    let u = units(problem);
    let t_opt = opt.control.t_final();
    let three = t.answer.best().map(|b| b.times.t_final);
    let versus = match three {
        Some(t3) => format!(
            " (three-switch {}, {:+.2} %)",
            duration(t3, u, 6),
            100.0 * (t3 / t_opt - 1.0)
        ),
        None => String::new(),
    };
    format!(
        "Time-optimal control, target {}: T = {}{versus}  (l = {}, M1⁰/M2⁰ = {})",
        pair(t.endpoints.target),
        duration(t_opt, u, 6),
        problem.arm().l(),
        problem.arm().m1_max()
    )
}

/// Fig. 3 of the time-optimal control of an analysed answer: its switchings, singular
/// arcs shaded, the three-switch control's T marked; with `compare`, the three-switch
/// time histories overlaid faintly.
///
/// # Panics
/// When `t` has no three-switch solution while `compare` is given.
pub fn fig3_optimal<'a>(
    problem: &Problem,
    t: &TargetAnswer,
    opt: &'a OptimalTrajectory,
    compare: Option<&'a Trajectory>,
) -> Fig3<'a> {
    let marks = t
        .answer
        .best()
        .map(|b| vec![("three-switch T".to_string(), b.times.t_final)])
        .unwrap_or_default();
    Fig3 {
        samples: &opt.samples,
        control: opt.control.clone(),
        instants: control_instants(&opt.control),
        marks,
        bands: singular_bands(&opt.control),
        compare: compare.map(|c| Comparison {
            samples: &c.samples,
            control: Control::from_relay(&c.control),
            name: "three-switch control".into(),
        }),
        title: optimal_title(problem, t, opt),
        units: units(problem),
    }
}

/// The moving arm under the time-optimal control of an analysed answer.
pub fn arm_figure_optimal<'a>(
    problem: &Problem,
    t: &TargetAnswer,
    opt: &'a OptimalTrajectory,
    l2: f64,
    instants: usize,
) -> ArmFigure<'a> {
    let u = units(problem);
    ArmFigure {
        samples: &opt.samples,
        geometry: geometry(problem, l2),
        instants,
        title: format!(
            "Time-optimal control, target {}: T = {}  (l = {}, L2/L1 = {})",
            pair(t.endpoints.target),
            duration(opt.control.t_final(), u, 4),
            problem.arm().l(),
            l2
        ),
        frame: None,
        units: u,
    }
}
