//! `regionmap sweep`: the solved grid, its CSV and a T-map or gap map.

use std::path::PathBuf;

use clap::Args;

use super::args::{AngleFigureArgs, GridArgs, ModelArgs, SearchArgs, problem_with};
use super::files::{Outputs, render_error};
use super::progress::Bars;
use super::text::{optimal_summary, summary};
use super::{CliError, library_error};
use crate::io;
use crate::plot::{self, Heatmap};

/// What a sweep's map shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ColorBy {
    /// T of the best three-switch control.
    #[value(name = "T")]
    T,
    /// The gap T/T_opt − 1, in %.
    Gap,
    /// T of the time-optimal control found.
    TOpt,
    /// The switching structure of the time-optimal control.
    Structure,
}

/// `regionmap sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// Grid CSV to write: phi1_T, phi2_T, region, one_switch_control, alpha, beta, t1,
    /// t2, t3, T, residual, status, T_other_beta, of_region_kind (README, "CSV
    /// columns"); with --params
    /// also t1_s, t2_s, t3_s, T_s, T_other_beta_s (and T_opt_s).
    #[arg(long, value_name = "FILE")]
    pub csv: PathBuf,
    /// Also draw a map over the grid (.svg, .png or .pdf), coloured as --color-by says.
    #[arg(long, value_name = "MAP.svg|MAP.png|MAP.pdf")]
    pub out: Option<PathBuf>,
    /// What the map's colours show: `T` (the three-switch control's T; the default
    /// without --optimal), `gap` (T/T_opt − 1 in %; the default with --optimal),
    /// `t-opt` (T of the optimum found) or `structure` (the optimum's switching
    /// structure); the last three need --optimal.
    #[arg(long, value_enum)]
    pub color_by: Option<ColorBy>,
    /// The figure's size and axes.
    #[command(flatten)]
    pub figure: AngleFigureArgs,
    /// Certify every point's answer with the maximum principle and search the true
    /// optimum (adds the CSV columns pmp_status, T_opt, M1_switch_count, M2_switch_count,
    /// gap, T_opt_pmp_status, T_opt_singular_arcs, T_opt_structure, T_opt_second_order,
    /// T_opt_short_reason, T_opt_bunch).
    #[arg(long)]
    pub optimal: bool,
    /// The optimum search.
    #[command(flatten)]
    pub search: SearchArgs,
    /// The grid.
    #[command(flatten)]
    pub grid: GridArgs,
    /// No progress bar (it is also hidden when stderr is not a terminal).
    #[arg(long)]
    pub no_progress: bool,
    /// The arm and the start.
    #[command(flatten)]
    pub model: ModelArgs,
}

/// Runs `sweep`.
pub fn run(a: &SweepArgs) -> Result<u8, CliError> {
    let clock = std::time::Instant::now();
    let p = problem_with(&a.model, &a.grid, 60, a.search)?;
    let mut outputs = Outputs::new();
    outputs.plan("--csv", &a.csv)?;
    let format = match &a.out {
        Some(out) => Some(outputs.plan_figure("--out", out, false)?),
        None => None,
    };
    let size = a.figure.size.size()?;
    let color_by = a
        .color_by
        .unwrap_or(if a.optimal { ColorBy::Gap } else { ColorBy::T });
    if a.color_by.is_some() && a.out.is_none() {
        return Err(CliError::usage(
            "--color-by: there is no map to colour without --out",
        ));
    }
    a.search.check(a.optimal)?;
    if color_by != ColorBy::T && !a.optimal {
        return Err(CliError::usage(format!(
            "--color-by {}: needs --optimal (only T is known without it)",
            match color_by {
                ColorBy::Gap => "gap",
                ColorBy::TOpt => "t-opt",
                _ => "structure",
            }
        )));
    }
    let bars = Bars::new(a.no_progress);
    let ms = if a.optimal {
        p.sweep_optimal(&bars)
    } else {
        p.sweep(&bars)
    }
    .map_err(library_error)?;
    if let Some(format) = format {
        let mut fig = match color_by {
            ColorBy::T => Heatmap::tmap(&ms, p.scale()),
            ColorBy::Gap => Heatmap::gap(&ms),
            ColorBy::TOpt => Heatmap::t_opt(&ms, p.scale()),
            ColorBy::Structure => Heatmap::structures(&ms),
        };
        fig.ticks = a.figure.ticks.into();
        let bytes = plot::render_sized(&fig, format, size).map_err(render_error)?;
        outputs.stage_bytes("--out", &bytes)?;
    }
    outputs.stage("--csv", |w| io::write_grid_csv(&ms.sweep, p.scale(), w))?;
    let written = outputs.commit()?;
    eprintln!("{}", summary(&ms.sweep));
    if a.optimal {
        eprintln!("{}", optimal_summary(&ms.sweep));
    }
    let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
    eprintln!(
        "wrote {} (wall time {:.2} s)",
        names.join(", "),
        clock.elapsed().as_secs_f64()
    );
    Ok(0)
}
