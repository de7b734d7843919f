//! The JSON of `regionmap solve --json`.

use serde_json::{Value, json};

use crate::control::{ArcKind, Control};
use crate::model::Scale;
use crate::modes::SwitchTimes;
use crate::optimal::{Analysis, Certificate, Optimum};
use crate::pipeline::{Problem, TargetAnswer};
use crate::status::PointStatus;
use crate::three_switch::Candidate;

fn times_json(t: &SwitchTimes) -> Value {
    json!({"t1": t.t1, "t2": t.t2, "t3": t.t3, "T": t.t_final})
}

fn candidate_json(c: &Candidate) -> Value {
    let mut v = json!({
        "one_switch_control": c.mode.kind.number(),
        "alpha": c.mode.alpha,
        "beta": c.mode.beta,
    });
    let obj = v.as_object_mut().expect("object");
    match &c.outcome {
        Ok(s) => {
            obj.insert("status".into(), json!(PointStatus::Ok));
            obj.insert("t1".into(), json!(s.times.t1));
            obj.insert("t2".into(), json!(s.times.t2));
            obj.insert("t3".into(), json!(s.times.t3));
            obj.insert("T".into(), json!(s.times.t_final));
            obj.insert("residual".into(), json!(s.residual));
        }
        Err(e) => {
            obj.insert("status".into(), json!(e.status()));
            obj.insert("reason".into(), json!(e.to_string()));
        }
    }
    v
}

/// The `pmp` object: the certificate of a control.
pub fn certificate_json(c: &Certificate) -> Value {
    json!({
        "status": c.status,
        "max_violation": c.max_violation,
        "violation_at": c.violation_at.map(|(d, t)| json!({"drive": d, "t": t})),
        "reason": c.reason,
        "singular_drive": c.singular_drive,
        "null_residual": c.null_residual,
        "conditioning": c.conditioning,
        "null_dimension": c.null_dimension,
        "hamiltonian": c.hamiltonian,
        "hamiltonian_drift": c.hamiltonian_drift,
    })
}

/// The `control` array of the `optimal` object: the arcs in order (by start, then drive),
/// each `drive`, `from`, `to`, `kind` (`bang` with `torque`, or `singular` with `samples`,
/// `[t, torque]` pairs).
pub fn control_json(c: &Control) -> Value {
    let arcs: Vec<Value> = c
        .arcs()
        .iter()
        .map(|a| match &a.kind {
            ArcKind::Bang { torque } => json!({
                "drive": a.drive, "from": a.from, "to": a.to, "kind": "bang", "torque": torque,
            }),
            ArcKind::Singular { samples } => json!({
                "drive": a.drive, "from": a.from, "to": a.to, "kind": "singular", "samples": samples,
            }),
        })
        .collect();
    Value::Array(arcs)
}

/// The `optimal` object: the time-optimal control found.
pub fn optimum_json(o: &Optimum, scale: Option<Scale>) -> Value {
    let first = o.first_sign();
    let sign = |d: usize| i64::from(first[d]);
    let arcs: Vec<Value> = o
        .singular
        .iter()
        .map(|s| {
            let a = &s.control.arc;
            json!({
                "drive": a.drive,
                "from": a.t_entry,
                "to": a.t_exit,
                "sign_before": a.sign_before,
                "sign_after": a.sign_after,
                "torque_min": a.torque_range[0],
                "torque_max": a.torque_range[1],
                "kelley_min": a.kelley_min,
            })
        })
        .collect();
    let mut v = json!({
        "T": o.t_final,
        "M1_switches": o.switches(0),
        "M2_switches": o.switches(1),
        "M1_first_sign": sign(0),
        "M2_first_sign": sign(1),
        "residual": o.residual,
        "pmp_status": o.certificate.status,
        "max_violation": o.certificate.max_violation,
        "singular_arcs": arcs,
        "needles": o.needles,
        "dT_dtarget": o.time_gradient(),
        "note": o.note,
        "short_reason": o.short,
        "bunch": o.bunch.as_ref().map(|b| json!({
            "drive": b.drive,
            "from": b.from,
            "to": b.to,
            "up_to_T": b.up_to_t,
            "samples": b.samples,
            "order": b.order,
            "order_one_max": b.order_one_max,
            "order_one_torque_min": b.order_one_torque_range[0],
            "order_one_torque_max": b.order_one_torque_range[1],
            "order_two_coefficient_min": b.order_two_range[0],
            "order_two_coefficient_max": b.order_two_range[1],
            "order_two_torque_min": b.torque_range[0],
            "order_two_torque_max": b.torque_range[1],
        })),
        "second_order": {
            "status": o.second_order.status,
            "min_eigenvalue": o.second_order.min_eigenvalue,
            "min_eigenvalue_error": o.second_order.min_eigenvalue_error,
            "null_dimension": o.second_order.null_dimension,
            "reason": o.second_order.reason,
            "double_switch": o.second_order.double_switch.map(|d| json!({
                "t": d.t,
                "min_eigenvalues": d.min_eigenvalues,
            })),
        },
    });
    if let Some(sc) = scale {
        let f = |xs: &[f64]| xs.iter().map(|t| t * sc.time).collect::<Vec<f64>>();
        let sec_arcs: Vec<Value> = o
            .singular
            .iter()
            .map(|s| {
                let a = &s.control.arc;
                json!({"drive": a.drive, "from": a.t_entry * sc.time, "to": a.t_exit * sc.time})
            })
            .collect();
        v.as_object_mut().expect("object").insert(
            "seconds".into(),
            json!({
                "T": o.t_final * sc.time,
                "M1_switches": f(o.switches(0)),
                "M2_switches": f(o.switches(1)),
                "singular_arcs": sec_arcs,
                "bunch": o.bunch.as_ref().map(|b| json!({"from": b.from * sc.time, "to": b.to * sc.time})),
                "dT_dtarget": o.time_gradient().map(|g| g.map(|v| v * sc.time)),
            }),
        );
    }
    v
}

/// Adds `pmp` and `optimal` (or `optimal_failure`) to a `solve --json` object;
/// `control` is the optimum's control as data (or why it could not be tabulated).
pub fn add_analysis(
    v: &mut Value,
    a: &Analysis,
    control: Result<Control, String>,
    scale: Option<Scale>,
) {
    let obj = v.as_object_mut().expect("object");
    obj.insert(
        "pmp".into(),
        a.pmp.as_ref().map_or(Value::Null, certificate_json),
    );
    match &a.optimum {
        Ok(o) => {
            let mut ov = optimum_json(o, scale);
            let oo = ov.as_object_mut().expect("object");
            oo.insert("extremals_found".into(), json!(a.extremals_found));
            match control {
                Ok(c) => oo.insert("control".into(), control_json(&c)),
                Err(e) => {
                    oo.insert("control".into(), Value::Null);
                    oo.insert("control_failure".into(), json!(e))
                }
            };
            obj.insert("optimal".into(), ov);
        }
        Err(e) => {
            obj.insert("optimal".into(), Value::Null);
            obj.insert(
                "optimal_failure".into(),
                json!({"status": e.kind(), "reason": e.to_string()}),
            );
        }
    }
}

/// The JSON object of `regionmap solve --json`: `region`, `status`,
/// `one_switch_control`, `alpha`, `beta`, `t1`, `t2`, `t3`, `T`, `residual`,
/// `of_region_kind`, `candidates`, and `seconds` when the arm is in SI units; with an analysis also `pmp`
/// and `optimal` (with its `control`). Without a solution: `region`, `status` and
/// `candidates`, and with an analysis (an optimum continued from the parent's) `pmp`
/// (null) and `optimal`.
///
/// ```
/// use regionmap::{io, pipeline::Problem};
/// let problem = Problem::builder().build().unwrap();
/// let t = problem.solve_optimal([1.0, 2.0]).unwrap();
/// let v = io::answer_json(&problem, &t);
/// assert_eq!(v["status"], "ok");
/// assert_eq!(v["optimal"]["control"][0]["kind"], "bang");
/// ```
pub fn answer_json(problem: &Problem, t: &TargetAnswer) -> Value {
    let scale = problem.scale();
    let answer = &t.answer;
    let candidates: Vec<Value> = answer.candidates.iter().map(candidate_json).collect();
    let Some(best) = answer.best() else {
        let mut v = json!({
            "region": answer.region.to_string(),
            "status": answer.status(),
            "candidates": candidates,
        });
        if let Some(a) = &t.analysis {
            let control = problem.optimal_control(t).map_err(|e| e.to_string());
            add_analysis(&mut v, a, control, scale);
        }
        return v;
    };
    let times = best.times;
    let mut v = json!({
        "region": answer.region.to_string(),
        "status": answer.status(),
        "one_switch_control": best.mode.kind.number(),
        "alpha": best.mode.alpha,
        "beta": best.mode.beta,
        "t1": times.t1,
        "t2": times.t2,
        "t3": times.t3,
        "T": times.t_final,
        "residual": best.residual,
        "of_region_kind": answer.of_region_kind(),
        "candidates": candidates,
    });
    if let Some(scale) = scale {
        v.as_object_mut()
            .expect("object")
            .insert("seconds".into(), times_json(&times.scaled(scale.time)));
    }
    if let Some(a) = &t.analysis {
        let control = problem.optimal_control(t).map_err(|e| e.to_string());
        add_analysis(&mut v, a, control, scale);
    }
    v
}
