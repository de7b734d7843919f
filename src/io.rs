//! Files in and out: SI params files (TOML), JSON answers, atomic writes.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde_json::{Value, json};
use thiserror::Error;

use crate::boundary::Boundary;
use crate::map::Sweep;
use crate::model::{ModelError, Scale, SiArm};
use crate::modes::SwitchTimes;
use crate::solve::{Answer, Candidate};

/// The keys of a params file, with their meaning (all required, SI units).
pub const PARAM_KEYS: [(&str, &str); 7] = [
    (
        "link1_length",
        "L1, distance between the hinges O1 and O2, m",
    ),
    (
        "com_distance",
        "l, distance from O2 to the centre of mass of link 2 with load, m",
    ),
    ("mass2", "m, mass of link 2 with its load, kg"),
    ("inertia1", "I1, inertia of link 1 about O1, kg·m²"),
    (
        "inertia2",
        "I2, inertia of link 2 with load about O2, kg·m²",
    ),
    ("torque1_max", "M1⁰, shoulder torque limit, N·m"),
    ("torque2_max", "M2⁰, elbow torque limit, N·m"),
];

/// A params file that cannot be used.
#[derive(Debug, Error)]
pub enum ParamsError {
    /// The file cannot be read.
    #[error("--params: cannot read `{path}`: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Not TOML.
    #[error("--params: `{path}` is not valid TOML: {message}")]
    Syntax {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// A required key is missing.
    #[error("--params: `{path}` lacks the key `{key}` ({meaning})")]
    Missing {
        /// The file.
        path: PathBuf,
        /// The key.
        key: &'static str,
        /// What it means.
        meaning: &'static str,
    },
    /// A key is not a number.
    #[error("--params: `{path}`: key `{key}` must be a number, got {found}")]
    NotANumber {
        /// The file.
        path: PathBuf,
        /// The key.
        key: String,
        /// What was there.
        found: String,
    },
    /// A key that is not one of [`PARAM_KEYS`].
    #[error("--params: `{path}`: unknown key `{key}` (expected: {expected})")]
    Unknown {
        /// The file.
        path: PathBuf,
        /// The key.
        key: String,
        /// The keys allowed.
        expected: String,
    },
    /// The values break a rule of the model.
    #[error("--params: `{path}`: {source}")]
    Model {
        /// The file.
        path: PathBuf,
        /// The rule broken.
        source: ModelError,
    },
}

/// Parses the text of a params file (see [`PARAM_KEYS`]); `path` is for messages.
///
/// ```
/// let text = "link1_length = 1.0\ncom_distance = 0.2\nmass2 = 10\ninertia1 = 3.3333333333333335\n\
///             inertia2 = 3.3333333333333335\ntorque1_max = 2\ntorque2_max = 1\n";
/// let si = regionmap::io::parse_params(text, "arm.toml".as_ref()).unwrap();
/// assert_eq!(si.mass2, 10.0);
/// ```
pub fn parse_params(text: &str, path: &Path) -> Result<SiArm, ParamsError> {
    let table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| ParamsError::Syntax {
            path: path.to_owned(),
            message: e.message().to_owned(),
        })?;
    for key in table.keys() {
        if !PARAM_KEYS.iter().any(|(k, _)| k == key) {
            return Err(ParamsError::Unknown {
                path: path.to_owned(),
                key: key.clone(),
                expected: PARAM_KEYS.map(|(k, _)| k).join(", "),
            });
        }
    }
    let get = |key: &'static str, meaning: &'static str| -> Result<f64, ParamsError> {
        match table.get(key) {
            None => Err(ParamsError::Missing {
                path: path.to_owned(),
                key,
                meaning,
            }),
            Some(toml::Value::Float(v)) => Ok(*v),
            Some(toml::Value::Integer(v)) => Ok(*v as f64),
            Some(other) => Err(ParamsError::NotANumber {
                path: path.to_owned(),
                key: key.to_owned(),
                found: other.to_string(),
            }),
        }
    };
    let v: Vec<f64> = PARAM_KEYS
        .iter()
        .map(|(k, m)| get(k, m))
        .collect::<Result<_, _>>()?;
    let si = SiArm {
        link1_length: v[0],
        com_distance: v[1],
        mass2: v[2],
        inertia1: v[3],
        inertia2: v[4],
        torque1_max: v[5],
        torque2_max: v[6],
    };
    si.to_dimensionless().map_err(|source| ParamsError::Model {
        path: path.to_owned(),
        source,
    })?;
    Ok(si)
}

/// Reads and parses a params file.
pub fn read_params(path: &Path) -> Result<SiArm, ParamsError> {
    let text = fs::read_to_string(path).map_err(|source| ParamsError::Read {
        path: path.to_owned(),
        source,
    })?;
    parse_params(&text, path)
}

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
            obj.insert("status".into(), json!("ok"));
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
pub fn certificate_json(c: &crate::optimal::Certificate) -> Value {
    json!({
        "status": c.status.name(),
        "max_violation": c.max_violation,
        "violation_at": c.violation_at.map(|(d, t)| json!({"drive": d, "t": t})),
        "reason": c.reason,
        "singular_drive": match c.status {
            crate::optimal::PmpStatus::Singular { drive } => json!(drive),
            _ => Value::Null,
        },
        "null_residual": c.null_residual,
        "conditioning": c.conditioning,
        "null_dimension": c.null_dimension,
        "hamiltonian": c.hamiltonian,
        "hamiltonian_drift": c.hamiltonian_drift,
    })
}

/// The `optimal` object: the time-optimal control found.
pub fn optimum_json(o: &crate::optimal::Optimum, scale: Option<Scale>) -> Value {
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
        "pmp_status": o.certificate.status.name(),
        "max_violation": o.certificate.max_violation,
        "singular_arcs": arcs,
        "needles": o.needles,
        "note": o.note,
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
            json!({"T": o.t_final * sc.time, "M1_switches": f(o.switches(0)), "M2_switches": f(o.switches(1)), "singular_arcs": sec_arcs}),
        );
    }
    v
}

/// Adds `pmp` and `optimal` (or `optimal_failure`) to a `solve --json` object.
pub fn add_analysis(v: &mut Value, a: &crate::optimal::Analysis, scale: Option<Scale>) {
    let obj = v.as_object_mut().expect("object");
    obj.insert("pmp".into(), certificate_json(&a.pmp));
    match &a.optimum {
        Ok(o) => {
            obj.insert("optimal".into(), optimum_json(o, scale));
        }
        Err(e) => {
            obj.insert("optimal".into(), Value::Null);
            obj.insert("optimal_failure".into(), json!(e.to_string()));
        }
    }
}

/// The JSON object of `regionmap solve --json`: `region`, `one_switch_control`, `alpha`,
/// `beta`, `t1`, `t2`, `t3`, `T`, `residual`, `candidates`, and `seconds` when a scale
/// is given. Without a solution: `status` and `candidates` only.
pub fn answer_json(answer: &Answer, scale: Option<Scale>) -> Value {
    let candidates: Vec<Value> = answer.candidates.iter().map(candidate_json).collect();
    let Some(best) = answer.best() else {
        return json!({"status": "no_solution", "candidates": candidates});
    };
    let t = best.times;
    let mut v = json!({
        "region": answer.region.to_string(),
        "one_switch_control": best.mode.kind.number(),
        "alpha": best.mode.alpha,
        "beta": best.mode.beta,
        "t1": t.t1,
        "t2": t.t2,
        "t3": t.t3,
        "T": t.t_final,
        "residual": best.residual,
        "candidates": candidates,
    });
    if let Some(scale) = scale {
        v.as_object_mut()
            .expect("object")
            .insert("seconds".into(), times_json(&t.scaled(scale.time)));
    }
    v
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, flushed, then
/// renamed over `path`. An interrupted run leaves no partial file under `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// [`write_atomic`] for content produced by `fill` into a buffered writer.
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::io::BufWriter::new(fs::File::create(&tmp)?);
        fill(&mut f)?;
        let f = f.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()?;
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// A number for CSV: shortest round-trip form (exponent where it is shorter).
pub fn num(x: f64) -> String {
    format!("{x:?}")
}

fn opt(x: Option<f64>) -> String {
    x.map(num).unwrap_or_default()
}

/// Header of the grid CSV.
pub const GRID_HEADER: [&str; 13] = [
    "phi1_T",
    "phi2_T",
    "region",
    "one_switch_control",
    "alpha",
    "beta",
    "t1",
    "t2",
    "t3",
    "T",
    "residual",
    "status",
    "T_other_beta",
];

/// Header of the boundary CSV.
pub const BOUNDARY_HEADER: [&str; 7] = [
    "alpha", "beta", "t_fixed", "t_solved", "T", "phi1_T", "phi2_T",
];

/// The grid CSV: one row per grid point (row-major in φ2ᵀ, then φ1ᵀ), empty fields
/// where there is no value.
pub fn grid_csv(sweep: &Sweep) -> Vec<u8> {
    let mut out = Vec::new();
    write_grid_csv(sweep, &mut out).expect("in memory");
    out
}

/// Columns appended by `sweep --optimal`: the three-switch answer's certificate
/// (`pmp_status`), the optimum found (`T_opt`, its sign changes per drive, `gap`), and
/// the optimum's own certificate and number of singular arcs.
pub const OPTIMAL_HEADER: [&str; 7] = [
    "pmp_status",
    "T_opt",
    "M1_switch_count",
    "M2_switch_count",
    "gap",
    "T_opt_pmp_status",
    "T_opt_singular_arcs",
];

/// [`grid_csv`] streamed to a writer; with the [`OPTIMAL_HEADER`] columns when the sweep
/// was analysed (`gap = T/T_opt − 1`).
pub fn write_grid_csv<W: Write>(sweep: &Sweep, out: W) -> std::io::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    let optimal = sweep.points.iter().any(|p| p.optimal.is_some());
    let mut header: Vec<&str> = GRID_HEADER.to_vec();
    if optimal {
        header.extend(OPTIMAL_HEADER);
    }
    w.write_record(&header)?;
    for p in &sweep.points {
        let best = p.answer.as_ref().and_then(|a| a.best());
        let region = p.region.map(|r| r.to_string()).unwrap_or_default();
        let is_start = p.region == Some(crate::modes::Region::Start);
        let (kind, alpha, beta) = match best {
            Some(s) if !is_start => (
                s.mode.kind.number().to_string(),
                s.mode.alpha.to_string(),
                s.mode.beta.to_string(),
            ),
            _ => Default::default(),
        };
        let t = best.map(|s| s.times);
        let mut row = vec![
            num(p.phi[0]),
            num(p.phi[1]),
            region,
            kind,
            alpha,
            beta,
            opt(t.map(|t| t.t1)),
            opt(t.map(|t| t.t2)),
            opt(t.map(|t| t.t3)),
            opt(t.map(|t| t.t_final)),
            opt(best.map(|s| s.residual)),
            p.status().to_string(),
            opt(p.t_other_beta()),
        ];
        if optimal {
            let a = p.optimal.as_ref();
            let o = a.and_then(|a| a.optimum.as_ref().ok());
            row.push(
                a.map(|a| a.pmp.status.name().to_string())
                    .unwrap_or_default(),
            );
            row.push(opt(o.map(|o| o.t_final)));
            row.push(
                o.map(|o| o.switch_counts()[0].to_string())
                    .unwrap_or_default(),
            );
            row.push(
                o.map(|o| o.switch_counts()[1].to_string())
                    .unwrap_or_default(),
            );
            row.push(opt(a.zip(t).and_then(|(a, t)| a.gap(t.t_final))));
            row.push(
                o.map(|o| o.certificate.status.name().to_string())
                    .unwrap_or_default(),
            );
            row.push(
                o.map(|o| usize::from(o.singular.is_some()).to_string())
                    .unwrap_or_default(),
            );
        }
        w.write_record(&row)?;
    }
    w.flush()
}

/// The boundary CSV: one row per traced point, in order along each branch.
pub fn boundary_csv(boundary: &Boundary) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(BOUNDARY_HEADER).expect("in memory");
    for br in &boundary.branches {
        for p in &br.points {
            w.write_record([
                br.mode.alpha.to_string(),
                br.mode.beta.to_string(),
                num(p.t_fixed),
                num(p.t_solved),
                num(p.t_final),
                num(p.phi[0]),
                num(p.phi[1]),
            ])
            .expect("in memory");
        }
    }
    w.into_inner().expect("in memory")
}

/// Header of the trajectory CSV.
pub const TRAJECTORY_HEADER: [&str; 7] = ["t", "phi1", "dphi1", "phi2", "dphi2", "M1", "M2"];

/// The trajectory CSV: one row per sample; time and velocities divided/multiplied by
/// `time_unit` (seconds per unit), torques by `torque_unit` (N·m per unit).
pub fn trajectory_csv(
    samples: &[crate::integrate::Sample],
    time_unit: f64,
    torque_unit: f64,
) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(TRAJECTORY_HEADER).expect("in memory");
    for s in samples {
        w.write_record([
            num(s.t * time_unit),
            num(s.x[0]),
            num(s.x[1] / time_unit),
            num(s.x[2]),
            num(s.x[3] / time_unit),
            num(s.m[0] * torque_unit),
            num(s.m[1] * torque_unit),
        ])
        .expect("in memory");
    }
    w.into_inner().expect("in memory")
}
