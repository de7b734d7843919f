//! The CSV files: grid, boundary, trajectory. Numbers in shortest round-trip form, empty
//! fields where there is no value, never NaN. Times are dimensionless (unit
//! `sqrt(m L1²/M2⁰)`); given a [`Scale`] (an arm in SI units), each time is also given in
//! seconds in a column named with the suffix `_s`, appended after the others.

use std::io::Write;

use crate::boundary::Boundary;
use crate::integrate::Sample;
use crate::model::Scale;
use crate::modes::Region;
use crate::sweep::Sweep;

/// A number for CSV: shortest round-trip form (exponent where it is shorter).
pub fn num(x: f64) -> String {
    format!("{x:?}")
}

fn opt(x: Option<f64>) -> String {
    x.map(num).unwrap_or_default()
}

/// Header of the grid CSV.
pub const GRID_HEADER: [&str; 14] = [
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
    "of_region_kind",
];

/// Columns appended to the grid CSV with a [`Scale`]: the times in seconds.
pub const GRID_SECONDS_HEADER: [&str; 5] = ["t1_s", "t2_s", "t3_s", "T_s", "T_other_beta_s"];

/// Column appended after [`GRID_SECONDS_HEADER`] when the sweep was analysed.
pub const OPTIMAL_SECONDS_HEADER: [&str; 1] = ["T_opt_s"];

/// Header of the boundary CSV.
pub const BOUNDARY_HEADER: [&str; 7] = [
    "alpha", "beta", "t_fixed", "t_solved", "T", "phi1_T", "phi2_T",
];

/// Columns appended to the boundary CSV with a [`Scale`].
pub const BOUNDARY_SECONDS_HEADER: [&str; 3] = ["t_fixed_s", "t_solved_s", "T_s"];

/// A time column: dimensionless, and in seconds with a scale.
fn seconds(x: Option<f64>, scale: Scale) -> String {
    opt(x.map(|t| scale.seconds(t)))
}

/// The grid CSV: one row per grid point (row-major in φ2ᵀ, then φ1ᵀ), empty fields
/// where there is no value; with `scale`, the times also in seconds.
///
/// ```
/// use regionmap::pipeline::{Problem, Silent};
/// let problem = Problem::builder().grid(5).build().unwrap();
/// let ms = problem.sweep(&Silent).unwrap();
/// let text = String::from_utf8(regionmap::io::grid_csv(&ms.sweep, problem.scale())).unwrap();
/// assert!(text.starts_with("phi1_T,phi2_T,region,"));
/// assert_eq!(text.lines().count(), 1 + 25);
/// ```
pub fn grid_csv(sweep: &Sweep, scale: Option<Scale>) -> Vec<u8> {
    let mut out = Vec::new();
    write_grid_csv(sweep, scale, &mut out).expect("in memory");
    out
}

/// Columns appended by `sweep --optimal`: the three-switch answer's certificate
/// (`pmp_status`), the optimum found (`T_opt`, its sign changes per drive, `gap`), the
/// optimum's own certificate, its number of singular arcs and its switching structure
/// (`+-;+-+`: the pieces of M1, then of M2; `s` a singular arc), its second-order
/// verdict, why the search ended short of a certified extremal (empty where it did not),
/// and where one drive's switchings bunch, what they approach ([`crate::optimal::Bunch::key`]:
/// with a certified optimum, a relay approximating a singular arc of order 2).
pub const OPTIMAL_HEADER: [&str; 11] = [
    "pmp_status",
    "T_opt",
    "M1_switch_count",
    "M2_switch_count",
    "gap",
    "T_opt_pmp_status",
    "T_opt_singular_arcs",
    "T_opt_structure",
    "T_opt_second_order",
    "T_opt_short_reason",
    "T_opt_bunch",
];

/// [`grid_csv`] streamed to a writer; with the [`OPTIMAL_HEADER`] columns when the sweep
/// was analysed (`gap = T/T_opt − 1`), then with `scale` the [`GRID_SECONDS_HEADER`]
/// (and [`OPTIMAL_SECONDS_HEADER`]) columns.
pub fn write_grid_csv<W: Write>(
    sweep: &Sweep,
    scale: Option<Scale>,
    out: W,
) -> std::io::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    let optimal = sweep.points.iter().any(|p| p.optimal.is_some());
    let mut header: Vec<&str> = GRID_HEADER.to_vec();
    if optimal {
        header.extend(OPTIMAL_HEADER);
    }
    if scale.is_some() {
        header.extend(GRID_SECONDS_HEADER);
        if optimal {
            header.extend(OPTIMAL_SECONDS_HEADER);
        }
    }
    w.write_record(&header)?;
    for p in &sweep.points {
        let best = p.answer.as_ref().and_then(|a| a.best());
        let region = p.region.map(|r| r.to_string()).unwrap_or_default();
        let is_start = p.region == Some(Region::Start);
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
            p.answer
                .as_ref()
                .and_then(|a| a.of_region_kind())
                .map(|b| b.to_string())
                .unwrap_or_default(),
        ];
        let a = p.optimal.as_ref();
        let o = a.and_then(|a| a.optimum.as_ref().ok());
        if optimal {
            row.push(
                a.and_then(|a| a.pmp.as_ref())
                    .map(|c| c.status.to_string())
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
                o.map(|o| o.certificate.status.to_string())
                    .unwrap_or_default(),
            );
            row.push(
                o.map(|o| usize::from(o.singular.is_some()).to_string())
                    .unwrap_or_default(),
            );
            row.push(o.map(|o| o.structure().key()).unwrap_or_default());
            row.push(
                o.map(|o| o.second_order.status.to_string())
                    .unwrap_or_default(),
            );
            row.push(
                o.and_then(|o| o.short)
                    .map(|r| r.to_string())
                    .unwrap_or_default(),
            );
            row.push(
                o.and_then(|o| o.bunch.as_ref())
                    .map(|b| b.key().to_string())
                    .unwrap_or_default(),
            );
        }
        if let Some(sc) = scale {
            row.push(seconds(t.map(|t| t.t1), sc));
            row.push(seconds(t.map(|t| t.t2), sc));
            row.push(seconds(t.map(|t| t.t3), sc));
            row.push(seconds(t.map(|t| t.t_final), sc));
            row.push(seconds(p.t_other_beta(), sc));
            if optimal {
                row.push(seconds(o.map(|o| o.t_final), sc));
            }
        }
        w.write_record(&row)?;
    }
    w.flush()
}

/// The boundary CSV: one row per traced point, in order along each branch; with
/// `scale`, the times also in seconds.
pub fn boundary_csv(boundary: &Boundary, scale: Option<Scale>) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = BOUNDARY_HEADER.to_vec();
    if scale.is_some() {
        header.extend(BOUNDARY_SECONDS_HEADER);
    }
    w.write_record(&header).expect("in memory");
    for br in &boundary.branches {
        for p in &br.points {
            let mut row = vec![
                br.mode.alpha.to_string(),
                br.mode.beta.to_string(),
                num(p.t_fixed),
                num(p.t_solved),
                num(p.t_final),
                num(p.phi[0]),
                num(p.phi[1]),
            ];
            if let Some(sc) = scale {
                for t in [p.t_fixed, p.t_solved, p.t_final] {
                    row.push(seconds(Some(t), sc));
                }
            }
            w.write_record(&row).expect("in memory");
        }
    }
    w.into_inner().expect("in memory")
}

/// Header of the trajectory CSV (dimensionless).
pub const TRAJECTORY_HEADER: [&str; 7] = ["t", "phi1", "dphi1", "phi2", "dphi2", "M1", "M2"];

/// Columns appended to the trajectory CSV with a [`Scale`]: time in s, velocities in
/// rad/s, torques in N·m.
pub const TRAJECTORY_SI_HEADER: [&str; 5] = ["t_s", "dphi1_per_s", "dphi2_per_s", "M1_Nm", "M2_Nm"];

/// The trajectory CSV: one row per sample, dimensionless; with `scale`, also the time in
/// s, the velocities in rad/s and the torques in N·m.
pub fn trajectory_csv(samples: &[Sample], scale: Option<Scale>) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = TRAJECTORY_HEADER.to_vec();
    if scale.is_some() {
        header.extend(TRAJECTORY_SI_HEADER);
    }
    w.write_record(&header).expect("in memory");
    for s in samples {
        let mut row = vec![
            num(s.t),
            num(s.x[0]),
            num(s.x[1]),
            num(s.x[2]),
            num(s.x[3]),
            num(s.m[0]),
            num(s.m[1]),
        ];
        if let Some(sc) = scale {
            row.extend([
                num(sc.seconds(s.t)),
                num(s.x[1] / sc.time),
                num(s.x[3] / sc.time),
                num(s.m[0] * sc.torque),
                num(s.m[1] * sc.torque),
            ]);
        }
        w.write_record(&row).expect("in memory");
    }
    w.into_inner().expect("in memory")
}
