//! `regionmap --out FIG` (no subcommand): the paper's Fig. 2 for any arm, with its CSV.

use std::path::PathBuf;

use clap::Args;

use super::args::{AngleFigureArgs, GridArgs, ModelArgs, problem};
use super::files::{Outputs, beside, render_error};
use super::progress::Bars;
use super::text::summary;
use super::{CliError, library_error};
use crate::boundary::BranchEnd;
use crate::io;
use crate::pipeline::{Phase, Progress};
use crate::plot;

/// `regionmap --out FIG` (no subcommand): the paper's Fig. 2 for any arm.
#[derive(Debug, Args, Clone)]
pub struct MapArgs {
    /// The figure, .svg, .png or .pdf.
    #[arg(long, value_name = "FIG.svg|FIG.png|FIG.pdf", required = true)]
    pub out: Option<PathBuf>,
    /// Grid CSV (default: beside the figure, FIG.csv).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Boundary CSV (default: beside the figure, FIG-boundary.csv).
    #[arg(long, value_name = "FILE")]
    pub boundary_csv: Option<PathBuf>,
    /// The grid.
    #[command(flatten)]
    pub grid: GridArgs,
    /// The figure's size and axes.
    #[command(flatten)]
    pub figure: AngleFigureArgs,
    /// No progress bar (it is also hidden when stderr is not a terminal).
    #[arg(long)]
    pub no_progress: bool,
    /// The arm and the start.
    #[command(flatten)]
    pub model: ModelArgs,
}

/// Runs the map.
pub fn run(a: &MapArgs) -> Result<u8, CliError> {
    let clock = std::time::Instant::now();
    let out = a.out.clone().expect("required by clap");
    let mut outputs = Outputs::new();
    let format = outputs.plan_figure("--out", &out, false)?;
    let size = a.figure.size.size()?;
    let p = problem(&a.model, &a.grid, 60)?;
    let csv_path = a.csv.clone().unwrap_or_else(|| beside(&out, ".csv"));
    let bcsv_path = a
        .boundary_csv
        .clone()
        .unwrap_or_else(|| beside(&out, "-boundary.csv"));
    outputs.plan("--csv", &csv_path)?;
    outputs.plan("--boundary-csv", &bcsv_path)?;
    let bars = Bars::new(a.no_progress);
    bars.phase(Phase::Boundary, None);
    let (map, linear) = p.region_maps().map_err(library_error)?;
    bars.done();
    let ms = p.sweep_map(map, &bars);
    let fig = plot::Fig2 {
        map: &ms.map,
        linear: linear.as_ref(),
        sweep: Some(&ms.sweep),
        ticks: a.figure.ticks.into(),
    };
    let bytes = plot::render_sized(&fig, format, size).map_err(render_error)?;
    outputs.stage_bytes("--out", &bytes)?;
    outputs.stage("--csv", |w| io::write_grid_csv(&ms.sweep, p.scale(), w))?;
    outputs.stage_bytes(
        "--boundary-csv",
        &io::boundary_csv(&ms.map.boundary, p.scale()),
    )?;
    outputs.commit()?;
    eprintln!("{}", summary(&ms.sweep));
    for br in &ms.map.boundary.branches {
        if let BranchEnd::Failed { reason, .. } = &br.end {
            eprintln!(
                "note: Phi0^({},{}) stops before the edge ({reason}); the region map continues it straight",
                br.mode.alpha, br.mode.beta
            );
        }
    }
    eprintln!(
        "wrote {}, {}, {} in {:.2} s",
        out.display(),
        csv_path.display(),
        bcsv_path.display(),
        clock.elapsed().as_secs_f64()
    );
    Ok(0)
}
