//! `regionmap study run|merge`: parameter studies, sharded by hand or as a Slurm array.

use std::path::PathBuf;

use clap::{Args, Subcommand};

use super::CliError;
use super::progress::Bars;
use crate::study::{self, Outcome, Shard, Study, StudyError};

/// `regionmap study`.
#[derive(Debug, Args)]
pub struct StudyArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: StudyCommand,
}

/// `study run` or `study merge`.
#[derive(Debug, Subcommand)]
pub enum StudyCommand {
    /// Run the jobs of a study (all, or one shard of them) into a study folder.
    ///
    /// One job per arm: the Cartesian product of the lists under [arms] (l, i1, i2,
    /// m1_max), or one per params file (params = ["a.toml", …]). Each job writes
    /// jobs/<id>/grid.csv, boundary.csv, map.svg (with optimal = true also gap.svg) and
    /// manifest.json (parameters, status counts, checksums, wall time). A job whose files
    /// exist and verify by checksum is skipped. Under a Slurm job array, without --shard,
    /// the shard is the array task (SLURM_ARRAY_TASK_ID of SLURM_ARRAY_TASK_COUNT).
    Run(RunArgs),
    /// Check that every job of a study folder is complete and write summary.csv, the
    /// atlas (one panel of Φ0(l) and the regions per arm) and manifest.json.
    Merge(MergeArgs),
}

/// `regionmap study run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The study file (TOML): [study] grid, extent, optimal, from, tol, figure; [arms]
    /// l, i1, i2, m1_max (lists) or params (a list of SI params files).
    #[arg(value_name = "STUDY.toml")]
    pub study: PathBuf,
    /// The study folder (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out_dir: PathBuf,
    /// Run only shard K of N (1-based): the jobs j with j mod N = K − 1.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// No progress bar (it is also hidden when stderr is not a terminal).
    #[arg(long)]
    pub no_progress: bool,
}

/// `regionmap study merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The study folder.
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
}

/// A study error as exit status and message: bad input 2, incomplete or failed work 1.
fn cli_error(e: StudyError) -> CliError {
    match e {
        StudyError::Read { .. }
        | StudyError::Syntax { .. }
        | StudyError::Invalid { .. }
        | StudyError::Problem { .. }
        | StudyError::Shard { .. }
        | StudyError::OtherStudy { .. }
        | StudyError::NotAStudy { .. } => CliError::usage(e.to_string()),
        other => CliError::failed(other.to_string()),
    }
}

/// Runs `study`.
pub fn run(a: &StudyArgs) -> Result<u8, CliError> {
    match &a.command {
        StudyCommand::Run(r) => run_jobs(r),
        StudyCommand::Merge(m) => merge(m),
    }
}

fn run_jobs(a: &RunArgs) -> Result<u8, CliError> {
    let study = Study::read(&a.study).map_err(cli_error)?;
    let shard = match &a.shard {
        Some(s) => Shard::parse(s),
        None => Shard::from_slurm(|v| std::env::var(v).ok()).map(|s| s.unwrap_or(Shard::ALL)),
    }
    .map_err(cli_error)?;
    if a.out_dir.exists() && !a.out_dir.is_dir() {
        return Err(CliError::usage(format!(
            "--out-dir {}: is not a folder",
            a.out_dir.display()
        )));
    }
    let n = study.jobs.len();
    let bars = Bars::new(a.no_progress);
    let report = study::run(&study, &a.out_dir, shard, &bars, &mut |job, outcome| {
        let what = match outcome {
            Outcome::Skipped => "skipped (its files verify)".to_string(),
            Outcome::Done { wall_s } => format!("done in {wall_s:.2} s"),
            Outcome::Failed { reason } => format!("failed: {reason}"),
        };
        eprintln!("job {} of {n} ({}): {what}", job.job + 1, job.id);
    })
    .map_err(cli_error)?;
    let (skipped, done, failed) = report.counts();
    eprintln!(
        "shard {shard}: {}: {done} run, {skipped} skipped, {failed} failed; merge with `regionmap study merge {}`",
        jobs(report.outcomes.len()),
        a.out_dir.display()
    );
    Ok(if failed > 0 { 1 } else { 0 })
}

/// `1 job`, `3 jobs`.
fn jobs(n: usize) -> String {
    if n == 1 {
        "1 job".into()
    } else {
        format!("{n} jobs")
    }
}

fn merge(a: &MergeArgs) -> Result<u8, CliError> {
    if !a.dir.is_dir() {
        return Err(CliError::usage(format!(
            "{}: is not a folder",
            a.dir.display()
        )));
    }
    let r = study::merge(&a.dir).map_err(cli_error)?;
    for (job, id, reason) in &r.failed {
        eprintln!("job {} ({id}) failed: {reason}", job + 1);
    }
    let names: Vec<String> = r.written.iter().map(|p| p.display().to_string()).collect();
    eprintln!(
        "{}: {} done, {} failed; wrote {}",
        jobs(r.jobs),
        r.done,
        r.failed.len(),
        names.join(", ")
    );
    Ok(0)
}
