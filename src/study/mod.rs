//! Parameter studies: one map per arm over many arms, run in shards on any number of
//! machines (by hand with `K/N`, or as a Slurm array), merged into a summary and an atlas.
//!
//! A study folder holds `study.json` (the study, expanded to its jobs), one folder
//! `jobs/<id>` per job with its grid CSV, boundary CSV, figure(s) and `manifest.json`
//! (written last: parameters, status counts, checksums, wall time), and after
//! [`merge`] `summary.csv`, the atlas and `manifest.json` (every entry, in job order).
//! Every file but the manifests' run information is the same, byte for byte, however
//! the jobs were split.
//!
//! ```
//! use regionmap::study::{self, Shard, Study};
//! let text = "[study]\ngrid = 5\nextent = 1.0\n[arms]\nl = [0.0, 0.2]\n";
//! let s = Study::parse(text, "s.toml".as_ref(), "".as_ref()).unwrap();
//! let dir = std::env::temp_dir().join(format!("regionmap-doc-study-{}", std::process::id()));
//! let report = study::run(&s, &dir, Shard::ALL, &regionmap::pipeline::Silent, &mut |_, _| {}).unwrap();
//! assert_eq!(report.outcomes.len(), 2);
//! let merged = study::merge(&dir).unwrap();
//! assert_eq!(merged.done, 2);
//! assert!(dir.join("summary.csv").is_file());
//! std::fs::remove_dir_all(&dir).unwrap();
//! ```

mod manifest;
mod shard;
mod spec;
mod summary;

use std::path::{Path, PathBuf};
use std::time::Instant;

use thiserror::Error;

pub use manifest::{Entry, FileRecord, JobStatus, RunInfo, Stale, sha256, verified};
pub use shard::Shard;
pub use spec::{Job, MAX_JOBS, ParamsArm, Settings, Study};
pub use summary::{SUMMARY_THREE_SWITCH_GAP, summary_csv};

use crate::io;
use crate::pipeline::{Problem, ProblemError, Progress};
use crate::plot::{self, AtlasPanel, Fig2, Heatmap, Ticks};
use crate::status::PointStatus;

/// Why a study cannot be read, run or merged.
#[derive(Debug, Error)]
pub enum StudyError {
    /// The study file cannot be read.
    #[error("study file `{path}`: cannot read it: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Not a study file: TOML syntax, an unknown key, a wrong type (with line and column).
    #[error("study file `{path}`: {message}")]
    Syntax {
        /// The file.
        path: PathBuf,
        /// The parser's message, with line and column.
        message: String,
    },
    /// A value breaks a rule.
    #[error("study file `{path}`: `{key}`: {rule}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The key, e.g. `arms.l` or `study.settings.grid`.
        key: String,
        /// The rule broken.
        rule: String,
    },
    /// A job's problem is invalid.
    #[error("{message}")]
    Problem {
        /// The key of the study file it comes from.
        param: String,
        /// The library's message.
        message: String,
    },
    /// `--shard` or the Slurm array variables are malformed.
    #[error("{what} = {value:?}: {rule}")]
    Shard {
        /// `--shard` or the variable's name.
        what: String,
        /// The value given.
        value: String,
        /// The rule.
        rule: String,
    },
    /// The folder already holds another study.
    #[error(
        "{dir}: holds another study (its study.json differs from this one); use a new --out-dir"
    )]
    OtherStudy {
        /// The folder.
        dir: PathBuf,
    },
    /// `merge` of a folder without `study.json`.
    #[error("{dir}: not a study folder (no readable study.json): {reason}")]
    NotAStudy {
        /// The folder.
        dir: PathBuf,
        /// Why.
        reason: String,
    },
    /// `merge` found jobs without outputs that verify.
    #[error("{} of {total} jobs are not complete: {}; run `regionmap study run` again for them", missing.len(), missing.join("; "))]
    Incomplete {
        /// Each missing job: number, name and why.
        missing: Vec<String>,
        /// Jobs in the study.
        total: usize,
    },
    /// A file could not be written or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A figure could not be drawn.
    #[error("{what}: {source}")]
    Plot {
        /// Which figure.
        what: String,
        /// Why.
        source: plot::PlotError,
    },
    /// A job's output does not read back (a CSV the merge cannot parse).
    #[error("{path}: {reason}")]
    Output {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
}

impl StudyError {
    /// A [`ProblemError`] in the study file's terms.
    pub(crate) fn problem(e: ProblemError) -> Self {
        let param = match &e {
            ProblemError::Model(crate::model::ModelError::Invalid { param, .. }) => {
                format!("arms.{param}")
            }
            ProblemError::Option(o) => format!(
                "study.{}",
                match o.param {
                    "start" => "from",
                    p => p,
                }
            ),
            ProblemError::NonFinite { .. } => "study.from".into(),
            _ => "arms".into(),
        };
        StudyError::Problem {
            param,
            message: e.to_string(),
        }
    }

    fn io(path: &Path, source: std::io::Error) -> Self {
        StudyError::Io {
            path: path.to_owned(),
            source,
        }
    }
}

/// What happened to one job in a run.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Its outputs exist and verify: not run again.
    Skipped,
    /// Computed and written.
    Done {
        /// Wall time, s.
        wall_s: f64,
    },
    /// Failed, for the reason given (recorded in its entry).
    Failed {
        /// Why.
        reason: String,
    },
}

/// What a run did: each job of the shard with its outcome, in job order.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    /// The shard that ran.
    pub shard: Shard,
    /// `(job, outcome)` for every job of the shard.
    pub outcomes: Vec<(usize, Outcome)>,
}

impl RunReport {
    /// How many jobs ended each way: skipped, done, failed.
    pub fn counts(&self) -> (usize, usize, usize) {
        let n = |f: fn(&Outcome) -> bool| self.outcomes.iter().filter(|(_, o)| f(o)).count();
        (
            n(|o| matches!(o, Outcome::Skipped)),
            n(|o| matches!(o, Outcome::Done { .. })),
            n(|o| matches!(o, Outcome::Failed { .. })),
        )
    }
}

/// The folder of a job's outputs.
pub fn job_dir(dir: &Path, job: &Job) -> PathBuf {
    dir.join("jobs").join(&job.id)
}

/// Writes `study.json` into `dir`, or checks that the one there is this study's.
fn claim(study: &Study, dir: &Path) -> Result<(), StudyError> {
    let path = dir.join("study.json");
    let mut bytes = serde_json::to_vec_pretty(study).expect("a study serialises");
    bytes.push(b'\n');
    match std::fs::read(&path) {
        Ok(old) if old == bytes => Ok(()),
        Ok(_) => Err(StudyError::OtherStudy {
            dir: dir.to_owned(),
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            io::write_atomic(&path, &bytes).map_err(|e| StudyError::io(&path, e))
        }
        Err(e) => Err(StudyError::io(&path, e)),
    }
}

/// The files and status counts of one job, computed.
struct Computed {
    files: Vec<(String, Vec<u8>)>,
    counts: Vec<(String, usize)>,
}

/// Computes one job's map: the same region map, grid and CSV bytes as `regionmap --out`
/// (and, with `optimal`, `regionmap sweep --optimal`) for that arm. A failure of the
/// computation is `Ok(Err(reason))`; a failure to draw is an error.
fn compute(
    study: &Study,
    p: &Problem,
    progress: &dyn Progress,
) -> Result<Result<Computed, String>, StudyError> {
    progress.phase(crate::pipeline::Phase::Boundary, None);
    let maps = p.region_maps();
    progress.done();
    let (map, linear) = match maps {
        Ok(m) => m,
        Err(e) => return Ok(Err(e.to_string())),
    };
    let mut ms = p.sweep_map(map, progress);
    if study.settings.optimal {
        p.analyse(&mut ms, progress);
    }
    let format = study.format();
    let ext = &study.settings.figure;
    let draw = |what: &str, r: Result<Vec<u8>, plot::PlotError>| {
        r.map_err(|source| StudyError::Plot {
            what: what.into(),
            source,
        })
    };
    let fig2 = Fig2 {
        map: &ms.map,
        linear: linear.as_ref(),
        sweep: Some(&ms.sweep),
        ticks: Ticks::Pi,
    };
    let mut files = vec![
        ("grid.csv".to_owned(), io::grid_csv(&ms.sweep, p.scale())),
        (
            "boundary.csv".to_owned(),
            io::boundary_csv(&ms.map.boundary, p.scale()),
        ),
        (
            format!("map.{ext}"),
            draw("map", plot::render(&fig2, format))?,
        ),
    ];
    if study.settings.optimal {
        let gap = Heatmap::gap(&ms);
        files.push((
            format!("gap.{ext}"),
            draw("gap", plot::render(&gap, format))?,
        ));
    }
    Ok(Ok(Computed {
        files,
        counts: counts(&ms.sweep, study.settings.optimal),
    }))
}

/// Grid points by status (every status, in order), and with `optimal` the certified ones.
fn counts(sweep: &crate::sweep::Sweep, optimal: bool) -> Vec<(String, usize)> {
    let mut out: Vec<(String, usize)> = PointStatus::ALL
        .iter()
        .map(|s| {
            let n = sweep.points.iter().filter(|p| p.status() == *s).count();
            (s.name().to_owned(), n)
        })
        .collect();
    if optimal {
        let certified = sweep
            .points
            .iter()
            .filter_map(|p| p.optimal.as_deref())
            .filter_map(|a| a.optimum.as_ref().ok())
            .filter(|o| o.certificate.status.is_certified())
            .count();
        out.push(("certified".into(), certified));
    }
    out
}

/// The host name (for the manifest's run information).
fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_owned())
        .or_else(|_| std::env::var("HOSTNAME"))
        .unwrap_or_else(|_| "unknown".into())
}

/// Runs one job and writes its files (to temporary names, renamed only after all were
/// written), then its entry.
fn run_job(
    study: &Study,
    job: &Job,
    dir: &Path,
    shard: Shard,
    progress: &dyn Progress,
) -> Result<Outcome, StudyError> {
    let clock = Instant::now();
    let jdir = job_dir(dir, job);
    std::fs::create_dir_all(&jdir).map_err(|e| StudyError::io(&jdir, e))?;
    io::remove_temporaries(&jdir).map_err(|e| StudyError::io(&jdir, e))?;
    let entry_path = jdir.join("manifest.json");
    match std::fs::remove_file(&entry_path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(StudyError::io(&entry_path, e));
        }
        _ => {}
    }
    let p = study.problem(job)?;
    let (status, reason, computed) = match compute(study, &p, progress)? {
        Ok(c) => (JobStatus::Done, None, c),
        Err(reason) => (
            JobStatus::Failed,
            Some(reason),
            Computed {
                files: Vec::new(),
                counts: Vec::new(),
            },
        ),
    };
    let paths: Vec<(PathBuf, &[u8])> = computed
        .files
        .iter()
        .map(|(name, bytes)| (jdir.join(name), bytes.as_slice()))
        .collect();
    io::write_set(&paths).map_err(|e| StudyError::io(&jdir, e))?;
    let wall_s = clock.elapsed().as_secs_f64();
    let entry = Entry {
        job: job.clone(),
        settings: study.settings.clone(),
        status,
        reason: reason.clone(),
        counts: computed.counts,
        files: computed
            .files
            .iter()
            .map(|(name, bytes)| FileRecord {
                name: name.clone(),
                bytes: bytes.len() as u64,
                sha256: sha256(bytes),
            })
            .collect(),
        run: RunInfo {
            wall_s,
            host: host(),
            shard: shard.to_string(),
            version: env!("CARGO_PKG_VERSION").into(),
        },
    };
    let mut bytes = serde_json::to_vec_pretty(&entry).expect("an entry serialises");
    bytes.push(b'\n');
    io::write_atomic(&entry_path, &bytes).map_err(|e| StudyError::io(&entry_path, e))?;
    Ok(match reason {
        Some(reason) => Outcome::Failed { reason },
        None => Outcome::Done { wall_s },
    })
}

/// Runs the jobs of `shard` (every job `j` with `j mod N = K − 1`) into `dir`, skipping
/// those whose outputs exist and verify by checksum. `on_job` hears of each job as it
/// ends. A job whose map cannot be computed is recorded as failed (it is not retried by
/// a rerun: the same inputs fail the same way).
pub fn run(
    study: &Study,
    dir: &Path,
    shard: Shard,
    progress: &dyn Progress,
    on_job: &mut dyn FnMut(&Job, &Outcome),
) -> Result<RunReport, StudyError> {
    std::fs::create_dir_all(dir.join("jobs")).map_err(|e| StudyError::io(dir, e))?;
    claim(study, dir)?;
    let settings = study.settings.clone();
    let mut outcomes = Vec::new();
    for job in study.jobs.iter().filter(|j| shard.takes(j.job)) {
        let outcome = match verified(&job_dir(dir, job), job, &settings) {
            Ok(_) => Outcome::Skipped,
            Err(_) => run_job(study, job, dir, shard, progress)?,
        };
        on_job(job, &outcome);
        outcomes.push((job.job, outcome));
    }
    Ok(RunReport { shard, outcomes })
}

/// What `merge` found.
#[derive(Debug, Clone, PartialEq)]
pub struct MergeReport {
    /// Jobs in the study.
    pub jobs: usize,
    /// Jobs done.
    pub done: usize,
    /// Jobs failed: number, name and reason.
    pub failed: Vec<(usize, String, String)>,
    /// The files written.
    pub written: Vec<PathBuf>,
}

/// Reads the study of a study folder.
pub fn read_study(dir: &Path) -> Result<Study, StudyError> {
    let path = dir.join("study.json");
    let bytes = std::fs::read(&path).map_err(|e| StudyError::NotAStudy {
        dir: dir.to_owned(),
        reason: e.to_string(),
    })?;
    serde_json::from_slice(&bytes).map_err(|e| StudyError::NotAStudy {
        dir: dir.to_owned(),
        reason: e.to_string(),
    })
}

/// Checks that every job of the study in `dir` is complete (outputs verify by checksum),
/// then writes `summary.csv` (one row per arm), the atlas (one panel per arm: Φ0(l) and
/// the regions) and `manifest.json` (every entry in job order), all or none.
pub fn merge(dir: &Path) -> Result<MergeReport, StudyError> {
    let study = read_study(dir)?;
    let settings = study.settings.clone();
    let mut entries = Vec::new();
    let mut missing = Vec::new();
    for job in &study.jobs {
        match verified(&job_dir(dir, job), job, &settings) {
            Ok(e) => entries.push(e),
            Err(why) => missing.push(format!("job {} ({}): {why}", job.job, job.id)),
        }
    }
    if !missing.is_empty() {
        return Err(StudyError::Incomplete {
            missing,
            total: study.jobs.len(),
        });
    }
    let grids = entries
        .iter()
        .map(|e| read_grid(dir, e))
        .collect::<Result<Vec<_>, _>>()?;
    let summary = summary_csv(&study, &entries, &grids);
    let panels = entries
        .iter()
        .zip(&grids)
        .map(|(e, g)| panel(&study, e, g, dir))
        .collect::<Result<Vec<_>, _>>()?;
    let atlas = plot::Atlas {
        title: format!(
            "Regions of the three-switch modes over {} arms ({}×{} grid each)",
            study.jobs.len(),
            study.settings.grid,
            study.settings.grid
        ),
        panels,
    };
    let atlas_bytes = plot::render(&atlas, study.format()).map_err(|source| StudyError::Plot {
        what: "atlas".into(),
        source,
    })?;
    let mut manifest = serde_json::to_vec_pretty(&entries).expect("entries serialise");
    manifest.push(b'\n');
    let written = vec![
        dir.join("summary.csv"),
        dir.join(format!("atlas.{}", study.settings.figure)),
        dir.join("manifest.json"),
    ];
    let set: Vec<(PathBuf, &[u8])> = written
        .iter()
        .cloned()
        .zip([summary.as_slice(), &atlas_bytes, &manifest])
        .collect();
    io::write_set(&set).map_err(|e| StudyError::io(dir, e))?;
    let failed: Vec<(usize, String, String)> = entries
        .iter()
        .filter(|e| e.status == JobStatus::Failed)
        .map(|e| {
            (
                e.job.job,
                e.job.id.clone(),
                e.reason.clone().unwrap_or_default(),
            )
        })
        .collect();
    Ok(MergeReport {
        jobs: study.jobs.len(),
        done: entries.len() - failed.len(),
        failed,
        written,
    })
}

/// The rows of a done job's grid CSV (none for a failed job).
fn read_grid(dir: &Path, e: &Entry) -> Result<summary::Grid, StudyError> {
    if e.status == JobStatus::Failed {
        return Ok(summary::Grid::default());
    }
    let path = job_dir(dir, &e.job).join("grid.csv");
    let bytes = std::fs::read(&path).map_err(|err| StudyError::io(&path, err))?;
    summary::Grid::parse(&bytes).map_err(|reason| StudyError::Output { path, reason })
}

/// A short number for a panel's label: at most 4 decimals.
fn short(v: f64) -> String {
    let r = (v * 1e4).round() / 1e4;
    format!("{r}")
}

/// The label of a job's panel.
pub fn label(job: &Job) -> String {
    let arm = format!(
        "l = {}, I1 = {}, I2 = {}, M1⁰/M2⁰ = {}",
        short(job.l),
        short(job.i1),
        short(job.i2),
        short(job.m1_max)
    );
    match &job.params {
        Some(p) => format!("{}: {arm}", p.file),
        None => arm,
    }
}

/// A job's atlas panel: its region map traced again here, checked against the boundary
/// CSV the job wrote (same bytes), and its failed grid points.
fn panel(
    study: &Study,
    e: &Entry,
    grid: &summary::Grid,
    dir: &Path,
) -> Result<AtlasPanel, StudyError> {
    let label = label(&e.job);
    if e.status == JobStatus::Failed {
        return Ok(AtlasPanel {
            label,
            map: None,
            failed: Vec::new(),
            note: e.reason.clone(),
        });
    }
    let p = study.problem(&e.job)?;
    let map = p.region_map().map_err(StudyError::problem)?;
    let expect = e.files.iter().find(|f| f.name == "boundary.csv");
    let traced = sha256(&io::boundary_csv(&map.boundary, p.scale()));
    if expect.is_none_or(|f| f.sha256 != traced) {
        return Err(StudyError::Output {
            path: job_dir(dir, &e.job).join("boundary.csv"),
            reason: "differs from Φ0(l) traced again by this merge (another regionmap build?)"
                .into(),
        });
    }
    Ok(AtlasPanel {
        label,
        map: Some(map),
        failed: grid.failed_points(),
        note: None,
    })
}
