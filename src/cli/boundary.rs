//! `regionmap boundary`: Φ0(l) only.

use std::path::PathBuf;

use clap::Args;

use super::CliError;
use super::args::{GridArgs, ModelArgs, number, problem};
use super::files::Outputs;
use super::progress::Bars;
use crate::boundary::BranchEnd;
use crate::io;
use crate::pipeline::{Phase, Progress};

/// `regionmap boundary`.
#[derive(Debug, Args)]
pub struct BoundaryArgs {
    /// Boundary CSV to write: alpha, beta, t_fixed, t_solved, T, phi1_T, phi2_T (README,
    /// "CSV columns"); with --params also t_fixed_s, t_solved_s, T_s.
    #[arg(long, value_name = "FILE")]
    pub csv: PathBuf,
    /// Half-width E of the box start + [−E, E]², rad (at most 4π).
    #[arg(value_parser = number::<f64>, long, default_value_t = 2.0 * std::f64::consts::PI, allow_hyphen_values = true)]
    pub extent: f64,
    /// No progress spinner (it is also hidden when stderr is not a terminal).
    #[arg(long)]
    pub no_progress: bool,
    /// The arm and the start.
    #[command(flatten)]
    pub model: ModelArgs,
}

/// Runs `boundary`.
pub fn run(a: &BoundaryArgs) -> Result<u8, CliError> {
    let grid = GridArgs {
        extent: a.extent,
        ..GridArgs::default()
    };
    let p = problem(&a.model, &grid, 60)?;
    let mut outputs = Outputs::new();
    outputs.plan("--csv", &a.csv)?;
    let bars = Bars::new(a.no_progress);
    bars.phase(Phase::Boundary, None);
    let b = p.boundary();
    bars.done();
    outputs.stage_bytes("--csv", &io::boundary_csv(&b, p.scale()))?;
    outputs.commit()?;
    for br in &b.branches {
        let end = match &br.end {
            BranchEnd::Edge => "reaches the edge".to_string(),
            BranchEnd::Failed { reason, .. } => format!("stops early: {reason}"),
        };
        eprintln!(
            "Phi0^({},{}): {} points, {end}",
            br.mode.alpha,
            br.mode.beta,
            br.points.len()
        );
    }
    eprintln!("wrote {}", a.csv.display());
    Ok(0)
}
