//! Human-readable output: answers, analyses and grid summaries.

use std::fmt::Write;

use crate::model::{Arm, Scale};
use crate::modes::OneSwitch;
use crate::optimal::Analysis;
use crate::pipeline::TargetAnswer;
use crate::status::PointStatus;
use crate::sweep::Sweep;

/// The answer for one target in words.
pub fn describe(t: &TargetAnswer, arm: &Arm, scale: Option<Scale>) -> String {
    let (answer, e) = (&t.answer, &t.endpoints);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "target ({}, {}) rad from ({}, {}) rad",
        e.target[0], e.target[1], e.start[0], e.start[1]
    );
    let _ = writeln!(
        s,
        "arm (dimensionless): I1 = {}, I2 = {}, l = {}, M1max/M2max = {}",
        arm.i1(),
        arm.i2(),
        arm.l(),
        arm.m1_max()
    );
    let kind = match answer.region.kind() {
        Some(OneSwitch::M1) => "mode (3.1)(1): M1 switches once, M2 twice",
        Some(OneSwitch::M2) => "mode (3.1)(2): M2 switches once, M1 twice",
        None => "nothing to do",
    };
    let _ = writeln!(s, "region {} (by the traced Φ0(l)): {kind}", answer.region);
    if answer.of_region_kind() == Some(false) {
        let _ = writeln!(
            s,
            "note: a mode of the other kind is faster here (all eight modes were tried)"
        );
    }
    let _ = writeln!(s, "candidates:");
    for (i, c) in answer.candidates.iter().enumerate() {
        let mark = if Some(i) == answer.best { "*" } else { " " };
        let _ = writeln!(s, " {mark} {c}");
    }
    if let Some(best) = answer.best() {
        let t = best.times;
        let _ = writeln!(
            s,
            "best: {}  t1 = {:.6}  t2 = {:.6}  t3 = {:.6}  T = {:.6}  (max |(3.2)| = {:.1e})",
            best.mode, t.t1, t.t2, t.t3, t.t_final, best.residual
        );
        if let Some(sc) = scale {
            let ts = t.scaled(sc.time);
            let _ = writeln!(
                s,
                "in seconds:  t1 = {:.6}  t2 = {:.6}  t3 = {:.6}  T = {:.6}  (time unit sqrt(m L1²/M2max) = {:.6} s)",
                ts.t1, ts.t2, ts.t3, ts.t_final, sc.time
            );
        }
    } else {
        let _ = writeln!(s, "no mode converged");
    }
    s
}

/// The certificate and the optimum in words; `t3` is the three-switch answer's T (`None`
/// where there is none).
pub fn describe_analysis(a: &Analysis, t3: Option<f64>, scale: Option<Scale>) -> String {
    let mut s = String::new();
    match &a.pmp {
        Some(c) => {
            let _ = writeln!(
                s,
                "maximum principle, three-switch answer: {} (max violation {:.2e}){}",
                c.status,
                c.max_violation,
                c.reason
                    .as_ref()
                    .map(|r| format!(": {r}"))
                    .unwrap_or_default()
            );
        }
        None => {
            let _ = writeln!(
                s,
                "no three-switch answer: the optimum is continued from the parent's alone"
            );
        }
    }
    match &a.optimum {
        Ok(o) => {
            let first = o.first_sign();
            let sign = |d: usize| if first[d] > 0 { '+' } else { '−' };
            let fmt = |xs: &[f64]| {
                xs.iter()
                    .map(|t| format!("{t:.6}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let _ = writeln!(
                s,
                "time-optimal: T = {:.6}{}{}",
                o.t_final,
                scale
                    .map(|sc| format!(" ({:.6} s)", o.t_final * sc.time))
                    .unwrap_or_default(),
                t3.map(|t3| format!(
                    "  (gap of the three-switch answer {:.4} %)",
                    100.0 * (t3 / o.t_final - 1.0)
                ))
                .unwrap_or_default()
            );
            for d in 0..2 {
                let arc = o
                    .singular
                    .as_ref()
                    .map(|sg| &sg.control.arc)
                    .filter(|a| a.drive == d + 1)
                    .map(|a| {
                        format!(
                            "; singular arc on [{:.6}, {:.6}], torque {:.4} … {:.4}, then {}M{}⁰",
                            a.t_entry,
                            a.t_exit,
                            a.torque_range[0],
                            a.torque_range[1],
                            if a.sign_after > 0 { '+' } else { '−' },
                            d + 1
                        )
                    })
                    .unwrap_or_default();
                let _ = writeln!(
                    s,
                    "  M{}: first {}M{}⁰, switches at [{}]{arc}",
                    d + 1,
                    sign(d),
                    d + 1,
                    fmt(o.switches(d))
                );
            }
            let _ = writeln!(
                s,
                "  max |(3.2)| = {:.1e}, certificate {}, {} needle(s) inserted",
                o.residual, o.certificate.status, o.needles
            );
            if let Some(note) = &o.note {
                let _ = writeln!(s, "  note: {note}");
            }
        }
        Err(err) => {
            let _ = writeln!(s, "time-optimal: not found ({err})");
        }
    }
    s
}

/// `N×N grid: k of total targets solved (…)`, with the counts of every failure.
pub fn summary(sweep: &Sweep) -> String {
    let counts = sweep.status_counts();
    let total = sweep.points.len();
    let ok = counts.get(&PointStatus::Ok).copied().unwrap_or(0);
    let mut s = format!(
        "{}×{} grid: {ok} of {total} targets solved ({:.2} %)",
        sweep.n(),
        sweep.n(),
        100.0 * ok as f64 / total as f64
    );
    for (k, v) in counts.iter().filter(|(k, _)| **k != PointStatus::Ok) {
        let _ = write!(s, ", {k}: {v}");
    }
    s
}

/// Shares of certificate outcomes, optima found, and the largest gap.
pub fn optimal_summary(sweep: &Sweep) -> String {
    let s = sweep.optimal_summary();
    let n = s.solved.max(1) as f64;
    let pct = |k: usize| 100.0 * k as f64 / n;
    let [e, ne, sg] = s.pmp;
    let mut lines = vec![
        format!("maximum principle on {} solved targets:", s.solved),
        format!("  three-switch control: {e} extremal, {ne} not extremal, {sg} singular"),
        format!(
            "  certified optimum found at {} ({:.1} %), {} of them with a singular arc",
            s.certified,
            pct(s.certified),
            s.with_arc
        ),
    ];
    let [n, to_t] = s.order_two_relays;
    if n > 0 {
        lines.push(format!(
            "  of them {n} relays approximating a singular arc of order 2 ({to_t} up to T)"
        ));
        lines.push(format!(
            "    whose chattering junctions are not computed; without them {} ({:.1} %)",
            s.certified - n,
            pct(s.certified - n)
        ));
    }
    if let (Some(_), Some(max)) = (s.short.first(), s.short.last()) {
        lines.push(format!(
            "  search ended short of an extremal at {} (violation max {max:.1e}, median {:.1e})",
            s.short.len(),
            s.short[s.short.len() / 2]
        ));
        let reasons: Vec<String> = s
            .short_reasons
            .iter()
            .map(|(r, n)| format!("{n} {r}"))
            .collect();
        lines.push(format!("    why: {}", reasons.join(", ")));
    }
    let verdicts: Vec<String> = s
        .second_order
        .iter()
        .map(|(v, &k)| format!("{k} {v} ({:.1} %)", pct(k)))
        .collect();
    lines.push(format!("  second order: {}", verdicts.join(", ")));
    let [u, found, certified] = s.unsolved;
    if u > 0 {
        lines.push(format!(
            "  without a three-switch solution: {u} targets; an optimum found at {found} ({certified} certified)"
        ));
    }
    lines.push(match s.worst_gap {
        Some((g, p)) => format!(
            "  largest gap T/T_opt − 1: {:.2} % at ({:.4}, {:.4})",
            100.0 * g,
            p[0],
            p[1]
        ),
        None => "  largest gap T/T_opt − 1: none".into(),
    });
    lines.join("\n")
}
