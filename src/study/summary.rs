//! `summary.csv`: one row per arm, from the grid CSV each job wrote.

use std::str::FromStr;

use super::manifest::{Entry, JobStatus};
use super::spec::Study;
use crate::io::num;
use crate::status::{BunchKey, PmpStatus, PointStatus};

/// A gap at or below this counts as "the three-switch control is optimal".
pub const SUMMARY_THREE_SWITCH_GAP: f64 = 1e-9;

/// The columns of a grid CSV that the summary reads, row by row.
#[derive(Debug, Clone, Default)]
pub struct Grid {
    rows: Vec<Row>,
}

#[derive(Debug, Clone)]
struct Row {
    phi: [f64; 2],
    start: bool,
    status: PointStatus,
    t: Option<f64>,
    t_s: Option<f64>,
    gap: Option<f64>,
    certified: bool,
    /// Certified, a relay on a singular arc of order 2 (`T_opt_bunch`).
    order2_relay: bool,
}

impl Grid {
    /// Parses the bytes of a grid CSV.
    pub fn parse(bytes: &[u8]) -> Result<Self, String> {
        let mut r = csv::Reader::from_reader(bytes);
        let header = r.headers().map_err(|e| e.to_string())?.clone();
        let col = |name: &str| header.iter().position(|h| h == name);
        let need = |name: &str| col(name).ok_or(format!("no column `{name}`"));
        let (c1, c2, cr, cs, ct) = (
            need("phi1_T")?,
            need("phi2_T")?,
            need("region")?,
            need("status")?,
            need("T")?,
        );
        let (cts, cg, cp) = (col("T_s"), col("gap"), col("T_opt_pmp_status"));
        let cb = col("T_opt_bunch");
        let mut rows = Vec::new();
        for (k, rec) in r.records().enumerate() {
            let rec = rec.map_err(|e| e.to_string())?;
            let field = |c: usize| rec.get(c).unwrap_or("");
            let row = k + 2;
            let value = |c: Option<usize>| parsed::<f64>(c.map(field), row, "a number");
            let bunch = parsed::<BunchKey>(
                cb.map(field),
                row,
                "a bunch (`M1_order1`, `M2_order2_to_T`, …)",
            )?;
            let status = PointStatus::from_str(field(cs)).map_err(|e| e.to_string())?;
            let certified = cp
                .map(field)
                .and_then(|v| PmpStatus::from_str(v).ok())
                .is_some_and(PmpStatus::is_certified);
            rows.push(Row {
                phi: [
                    value(Some(c1))?.ok_or("empty phi1_T")?,
                    value(Some(c2))?.ok_or("empty phi2_T")?,
                ],
                start: field(cr) == "start",
                status,
                t: value(Some(ct))?,
                t_s: value(cts)?,
                gap: value(cg)?,
                certified,
                order2_relay: certified && bunch.is_some_and(|b| b.order == 2),
            });
        }
        Ok(Grid { rows })
    }

    /// The grid points without a solution.
    pub fn failed_points(&self) -> Vec<[f64; 2]> {
        self.rows
            .iter()
            .filter(|r| r.status != PointStatus::Ok)
            .map(|r| r.phi)
            .collect()
    }
}

/// A CSV field parsed, `None` where the column (`None`) or the field is empty; an error
/// naming the row and what the field should be where it does not parse.
fn parsed<T: FromStr>(field: Option<&str>, row: usize, what: &str) -> Result<Option<T>, String> {
    match field {
        None | Some("") => Ok(None),
        Some(v) => v
            .parse()
            .map(Some)
            .map_err(|_| format!("row {row}: `{v}` is not {what}")),
    }
}

/// Minimum, median (mean of the middle two for an even count) and maximum.
fn stats(mut v: Vec<f64>) -> [Option<f64>; 3] {
    if v.is_empty() {
        return [None; 3];
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let median = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    [Some(v[0]), Some(median), Some(v[n - 1])]
}

fn opt(x: Option<f64>) -> String {
    x.map(num).unwrap_or_default()
}

/// The header of the summary of `study`.
fn header(study: &Study, si: bool) -> Vec<String> {
    let mut h: Vec<String> = [
        "job",
        "id",
        "l",
        "i1",
        "i2",
        "m1_max",
        "params",
        "job_status",
        "reason",
        "points",
    ]
    .map(String::from)
    .to_vec();
    h.extend(PointStatus::ALL.iter().map(|s| s.name().to_owned()));
    h.extend(["T_min", "T_median", "T_max"].map(String::from));
    if si {
        h.extend(["T_min_s", "T_median_s", "T_max_s"].map(String::from));
    }
    if study.settings.optimal {
        h.extend(
            [
                "certified",
                "order2_relays",
                "gap_median",
                "gap_max",
                "three_switch_optimal_share",
            ]
            .map(String::from),
        );
    }
    h
}

/// `summary.csv`: one row per job in order: its parameters, its status, its grid points
/// by status, T over the solved targets (the start excluded) and, with `optimal`, the
/// points whose optimum is certified (and of them, the relays approximating a singular
/// arc of order 2), the gap's median and maximum and the share of
/// targets with a gap whose three-switch control is optimal (certified optimum, gap ≤
/// [`SUMMARY_THREE_SWITCH_GAP`]).
pub fn summary_csv(study: &Study, entries: &[Entry], grids: &[Grid]) -> Vec<u8> {
    let si = study.jobs.iter().any(|j| j.params.is_some());
    let mut w = csv::Writer::from_writer(Vec::new());
    let h = header(study, si);
    w.write_record(&h).expect("in memory");
    for (e, g) in entries.iter().zip(grids) {
        let j = &e.job;
        let done = e.status == JobStatus::Done;
        let mut row = vec![
            j.job.to_string(),
            j.id.clone(),
            num(j.l),
            num(j.i1),
            num(j.i2),
            num(j.m1_max),
            j.params
                .as_ref()
                .map(|p| p.file.clone())
                .unwrap_or_default(),
            if done { "done" } else { "failed" }.to_owned(),
            e.reason.clone().unwrap_or_default(),
        ];
        let blank = |row: &mut Vec<String>| row.resize(h.len(), String::new());
        if !done {
            blank(&mut row);
            w.write_record(&row).expect("in memory");
            continue;
        }
        row.push(g.rows.len().to_string());
        for s in PointStatus::ALL {
            row.push(g.rows.iter().filter(|r| r.status == *s).count().to_string());
        }
        let solved = || {
            g.rows
                .iter()
                .filter(|r| r.status == PointStatus::Ok && !r.start)
        };
        row.extend(stats(solved().filter_map(|r| r.t).collect()).map(opt));
        if si {
            row.extend(stats(solved().filter_map(|r| r.t_s).collect()).map(opt));
        }
        if study.settings.optimal {
            let gaps: Vec<&Row> = g.rows.iter().filter(|r| r.gap.is_some()).collect();
            row.push(g.rows.iter().filter(|r| r.certified).count().to_string());
            row.push(g.rows.iter().filter(|r| r.order2_relay).count().to_string());
            let [_, median, max] = stats(gaps.iter().filter_map(|r| r.gap).collect());
            row.extend([opt(median), opt(max)]);
            let optimal = gaps
                .iter()
                .filter(|r| r.certified && r.gap.is_some_and(|v| v <= SUMMARY_THREE_SWITCH_GAP))
                .count();
            row.push(if gaps.is_empty() {
                String::new()
            } else {
                num(optimal as f64 / gaps.len() as f64)
            });
        }
        w.write_record(&row).expect("in memory");
    }
    w.into_inner().expect("in memory")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_of_odd_even_and_empty_lists() {
        assert_eq!(
            stats(vec![3.0, 1.0, 2.0]),
            [Some(1.0), Some(2.0), Some(3.0)]
        );
        assert_eq!(
            stats(vec![4.0, 1.0, 2.0, 3.0]),
            [Some(1.0), Some(2.5), Some(4.0)]
        );
        assert_eq!(stats(vec![]), [None; 3]);
    }

    #[test]
    fn a_grid_reads_its_bunches_by_their_names_and_rejects_others() {
        let head = "phi1_T,phi2_T,region,status,T,T_opt_pmp_status,T_opt_bunch\n";
        let csv = format!(
            "{head}1,2,Phi1^(1),ok,2.0,extremal,M2_order2_to_T\n\
             1,3,Phi1^(1),ok,2.1,extremal,M1_order1\n\
             1,4,Phi1^(1),ok,2.2,not_extremal,M2_order2\n\
             1,5,Phi1^(1),ok,2.3,extremal,\n"
        );
        let g = Grid::parse(csv.as_bytes()).unwrap();
        let relays: Vec<bool> = g.rows.iter().map(|r| r.order2_relay).collect();
        // Certified and of order 2 only.
        assert_eq!(relays, [true, false, false, false]);
        for status in ["extremal", "not_extremal"] {
            let bad = format!("{head}1,2,Phi1^(1),ok,2.0,{status},M2_order3\n");
            let err = Grid::parse(bad.as_bytes()).unwrap_err();
            assert!(
                err.contains("row 2") && err.contains("`M2_order3` is not a bunch"),
                "{err}"
            );
        }
    }
}
