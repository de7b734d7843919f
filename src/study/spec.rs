//! The study file (TOML): settings, arms, and the jobs they expand to.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::StudyError;
use crate::io::{self, num};
use crate::model::{Arm, SiArm};
use crate::pipeline::{Options, Problem};
use crate::plot::Format;

/// The most jobs one study may have.
pub const MAX_JOBS: usize = 10_000;

/// `[study]` of a study file; every key optional.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct StudySection {
    grid: Option<usize>,
    extent: Option<f64>,
    optimal: Option<bool>,
    from: Option<[f64; 2]>,
    tol: Option<f64>,
    figure: Option<String>,
}

/// `[arms]` of a study file: lists of dimensionless values, or of params files.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ArmsSection {
    l: Option<Vec<f64>>,
    i1: Option<Vec<f64>>,
    i2: Option<Vec<f64>>,
    m1_max: Option<Vec<f64>>,
    params: Option<Vec<String>>,
}

/// A study file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyFile {
    #[serde(default)]
    study: StudySection,
    arms: ArmsSection,
}

/// An arm of a job given by a params file: the file as the study names it and its values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParamsArm {
    /// The file, as written in the study (relative to the study file).
    pub file: String,
    /// Its values.
    #[serde(flatten)]
    pub si: SiArm,
}

/// One job of a study: one arm, one map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Job {
    /// Its place in the study's order (0-based).
    pub job: usize,
    /// Its name, derived from its parameters: the folder `jobs/<id>` of its outputs.
    pub id: String,
    /// l = O2C / L1.
    pub l: f64,
    /// I1 over m·L1².
    pub i1: f64,
    /// I2 over m·L1².
    pub i2: f64,
    /// M1⁰ / M2⁰.
    pub m1_max: f64,
    /// The params file the arm came from, with its SI values (`None`: given dimensionless).
    pub params: Option<ParamsArm>,
}

/// The map settings shared by every job of a study (and recorded in each job's entry,
/// which a rerun must match).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// Points per axis of each map's grid.
    pub grid: usize,
    /// Half-width of the box of target angles, rad.
    pub extent: f64,
    /// Whether each job runs the optimal sweep (certificate and optimum per point).
    pub optimal: bool,
    /// The start, rad.
    pub from: [f64; 2],
    /// Integration tolerance.
    pub tol: f64,
    /// Format of the figures: `svg`, `png` or `pdf`.
    pub figure: String,
}

/// A study: its settings and its jobs.
///
/// The jobs are the Cartesian product of the `[arms]` lists in the order `l`, `i1`, `i2`,
/// `m1_max` (the last varying fastest), or one per params file in the order given.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Study {
    /// The settings.
    #[serde(flatten)]
    pub settings: Settings,
    /// The jobs, in order.
    pub jobs: Vec<Job>,
}

/// `l=0.2_i1=0.3333333333333333_i2=0.3333333333333333_m1_max=2`: injective, since every
/// value is written in shortest round-trip form.
fn dimensionless_id(l: f64, i1: f64, i2: f64, m1_max: f64) -> String {
    format!(
        "l={}_i1={}_i2={}_m1_max={}",
        num(l),
        num(i1),
        num(i2),
        num(m1_max)
    )
}

impl Study {
    /// Reads a study file; params files are found relative to its folder.
    pub fn read(path: &Path) -> Result<Self, StudyError> {
        let text = io::read_small_text(path).map_err(|source| StudyError::Read {
            path: path.to_owned(),
            source,
        })?;
        let base = path.parent().unwrap_or(Path::new(""));
        Self::parse(&text, path, base)
    }

    /// Parses the text of a study file (`path` for messages, `base` the folder that
    /// relative params files are read from).
    ///
    /// ```
    /// use regionmap::study::Study;
    /// let text = "[study]\ngrid = 21\n[arms]\nl = [0.0, 0.2]\nm1_max = [1.0, 2.0]\n";
    /// let s = Study::parse(text, "s.toml".as_ref(), "".as_ref()).unwrap();
    /// assert_eq!(s.jobs.len(), 4);
    /// assert_eq!(s.jobs[1].id, "l=0.0_i1=0.3333333333333333_i2=0.3333333333333333_m1_max=2.0");
    /// ```
    pub fn parse(text: &str, path: &Path, base: &Path) -> Result<Self, StudyError> {
        let file: StudyFile = toml::from_str(text).map_err(|e| StudyError::Syntax {
            path: path.to_owned(),
            message: e.to_string(),
        })?;
        let s = &file.study;
        let paper = Options::default();
        let figure = s.figure.clone().unwrap_or_else(|| "svg".into());
        let study = Study {
            settings: Settings {
                grid: s.grid.unwrap_or(paper.grid),
                extent: s.extent.unwrap_or(paper.extent),
                optimal: s.optimal.unwrap_or(false),
                from: s.from.unwrap_or([0.0, 0.0]),
                tol: s.tol.unwrap_or(paper.tol),
                figure,
            },
            jobs: jobs(&file.arms, path, base)?,
        };
        study.validate(path)?;
        Ok(study)
    }

    /// Checks the settings and every job's arm by the rules of [`Problem`].
    fn validate(&self, path: &Path) -> Result<(), StudyError> {
        if !matches!(self.settings.figure.as_str(), "svg" | "png" | "pdf") {
            return Err(StudyError::Invalid {
                path: path.to_owned(),
                key: "study.figure".into(),
                rule: format!(
                    "must be \"svg\", \"png\" or \"pdf\", not {:?}",
                    self.settings.figure
                ),
            });
        }
        // The settings first, with the paper's arm: their errors name no job.
        let paper = Arm::paper();
        let probe = Job {
            job: 0,
            id: String::new(),
            l: paper.l(),
            i1: paper.i1(),
            i2: paper.i2(),
            m1_max: paper.m1_max(),
            params: None,
        };
        if let Err(StudyError::Problem { param, message }) = self.problem(&probe) {
            return Err(StudyError::Invalid {
                path: path.to_owned(),
                key: param,
                rule: message,
            });
        }
        for job in &self.jobs {
            self.problem(job).map_err(|e| StudyError::Invalid {
                path: path.to_owned(),
                key: match &e {
                    StudyError::Problem { param, .. } => param.clone(),
                    _ => "arms".into(),
                },
                rule: format!("job {} ({}): {e}", job.job, job.id),
            })?;
        }
        Ok(())
    }

    /// The figure format.
    pub fn format(&self) -> Format {
        match self.settings.figure.as_str() {
            "png" => Format::Png,
            "pdf" => Format::Pdf,
            _ => Format::Svg,
        }
    }

    /// The problem of one job.
    pub fn problem(&self, job: &Job) -> Result<Problem, StudyError> {
        let options = Options {
            tol: self.settings.tol,
            grid: self.settings.grid,
            extent: self.settings.extent,
            ..Options::default()
        };
        let b = Problem::builder()
            .start(self.settings.from)
            .options(options);
        let b = match &job.params {
            Some(p) => b.si(p.si),
            None => b.arm(
                Arm::new(job.i1, job.i2, job.l, job.m1_max)
                    .map_err(|e| StudyError::problem(e.into()))?,
            ),
        };
        b.build().map_err(StudyError::problem)
    }
}

/// The jobs of `[arms]`.
fn jobs(arms: &ArmsSection, path: &Path, base: &Path) -> Result<Vec<Job>, StudyError> {
    let invalid = |key: &str, rule: String| StudyError::Invalid {
        path: path.to_owned(),
        key: key.into(),
        rule,
    };
    let dimensionless = [&arms.l, &arms.i1, &arms.i2, &arms.m1_max];
    let mut out = Vec::new();
    if let Some(files) = &arms.params {
        if dimensionless.iter().any(|v| v.is_some()) {
            return Err(invalid(
                "arms.params",
                "give either params files or the lists l, i1, i2, m1_max, not both".into(),
            ));
        }
        for (k, file) in files.iter().enumerate() {
            let full: PathBuf = base.join(file);
            let si = io::read_params(&full).map_err(|e| invalid("arms.params", e.to_string()))?;
            let (arm, _) = si
                .to_dimensionless()
                .map_err(|e| invalid("arms.params", e.to_string()))?;
            let stem = Path::new(file)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            out.push(Job {
                job: k,
                id: format!("params={stem}"),
                l: arm.l(),
                i1: arm.i1(),
                i2: arm.i2(),
                m1_max: arm.m1_max(),
                params: Some(ParamsArm {
                    file: file.clone(),
                    si,
                }),
            });
        }
    } else {
        let paper = Arm::paper();
        let list =
            |v: &Option<Vec<f64>>, key: &str, default: f64| -> Result<Vec<f64>, StudyError> {
                match v {
                    None => Ok(vec![default]),
                    Some(v) if v.is_empty() => Err(invalid(
                        &format!("arms.{key}"),
                        "must list at least one value".into(),
                    )),
                    Some(v) => Ok(v.clone()),
                }
            };
        let ls = list(&arms.l, "l", paper.l())?;
        let i1s = list(&arms.i1, "i1", paper.i1())?;
        let i2s = list(&arms.i2, "i2", paper.i2())?;
        let ms = list(&arms.m1_max, "m1_max", paper.m1_max())?;
        let n = ls.len() * i1s.len() * i2s.len() * ms.len();
        if n > MAX_JOBS {
            return Err(invalid(
                "arms",
                format!("{n} jobs: a study has at most {MAX_JOBS}"),
            ));
        }
        for &l in &ls {
            for &i1 in &i1s {
                for &i2 in &i2s {
                    for &m1_max in &ms {
                        out.push(Job {
                            job: out.len(),
                            id: dimensionless_id(l, i1, i2, m1_max),
                            l,
                            i1,
                            i2,
                            m1_max,
                            params: None,
                        });
                    }
                }
            }
        }
    }
    if out.is_empty() {
        return Err(invalid("arms", "lists no arm".into()));
    }
    let mut ids: Vec<&str> = out.iter().map(|j| j.id.as_str()).collect();
    ids.sort_unstable();
    if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
        return Err(invalid(
            "arms",
            format!(
                "two jobs would have the same name `{}` (a value listed twice?)",
                w[0]
            ),
        ));
    }
    Ok(out)
}
