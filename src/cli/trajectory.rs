//! `regionmap trajectory`: Fig. 3 and the time histories as CSV.

use std::path::PathBuf;

use clap::Args;

use super::args::{
    FigureArgs, GridArgs, ModelArgs, number, optimal_t, parse_pair, positive, problem, solved,
};
use super::files::{Outputs, render_error};
use super::{CliError, library_error};
use crate::io;
use crate::plot::{self, models};

/// `regionmap trajectory`.
#[derive(Debug, Args)]
pub struct TrajectoryArgs {
    /// Target configuration φ1ᵀ,φ2ᵀ in radians (at rest), within 4π of the start.
    #[arg(long, value_name = "PHI1,PHI2", value_parser = parse_pair, allow_hyphen_values = true)]
    pub target: [f64; 2],
    /// The figure, .svg, .png or .pdf.
    #[arg(long, value_name = "FIG.svg|FIG.png|FIG.pdf")]
    pub out: PathBuf,
    /// The figure's size.
    #[command(flatten)]
    pub figure: FigureArgs,
    /// Samples t,phi1,dphi1,phi2,dphi2,M1,M2 (dimensionless) at the step --dt and at
    /// every switching instant and T; with --params also t_s, dphi1_per_s, dphi2_per_s,
    /// M1_Nm, M2_Nm.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Sample step of the CSV: dimensionless, or in seconds with --params.
    #[arg(value_parser = number::<f64>, long, default_value_t = 0.01, allow_hyphen_values = true)]
    pub dt: f64,
    /// Show the time-optimal control (searched as by `solve --optimal`): its switchings,
    /// singular arcs shaded, the three-switch T marked; the CSV then holds its samples,
    /// with rows also at each singular arc's entry and exit (on a singular arc M is the
    /// singular torque at that instant).
    #[arg(long)]
    pub optimal: bool,
    /// With --optimal: overlay the three-switch time histories faintly.
    #[arg(long, requires = "optimal")]
    pub compare: bool,
    /// The arm and the start.
    #[command(flatten)]
    pub model: ModelArgs,
    /// The lattice the target is continued along (that of the map with these options).
    #[command(flatten)]
    pub grid: GridArgs,
}

/// Runs `trajectory`.
pub fn run(a: &TrajectoryArgs) -> Result<u8, CliError> {
    let mut outputs = Outputs::new();
    let format = outputs.plan_figure("--out", &a.out, false)?;
    let size = a.figure.size()?;
    if let Some(csv) = &a.csv {
        outputs.plan("--csv", csv)?;
    }
    positive("--dt", a.dt)?;
    let p = problem(&a.model, &a.grid, 60)?;
    let t = solved(&p, a.target, a.optimal)?;
    let best = t.answer.best().expect("solved");
    let units = models::units(&p);
    let dt = a.dt / units.time;
    let t_end = if a.optimal {
        optimal_t(&t)?
    } else {
        best.times.t_final
    };
    if t_end / dt > 1e7 {
        return Err(CliError::usage(format!(
            "--dt = {}: more than 10⁷ samples",
            a.dt
        )));
    }
    // The three-switch histories, drawn 600 samples long (only when they are shown).
    let three = || {
        p.trajectory(&t, best.times.t_final / 600.0)
            .map_err(library_error)
    };
    let (bytes, rows) = if a.optimal {
        let dense = p
            .optimal_trajectory(&t, t_end / 600.0)
            .map_err(library_error)?;
        let compare = if a.compare { Some(three()?) } else { None };
        let fig = models::fig3_optimal(&p, &t, &dense, compare.as_ref());
        let bytes = plot::render_sized(&fig, format, size).map_err(render_error)?;
        let rows = match &a.csv {
            Some(_) => Some(p.optimal_trajectory(&t, dt).map_err(library_error)?.samples),
            None => None,
        };
        (bytes, rows)
    } else {
        let three = three()?;
        let fig = models::fig3(&p, &t, &three);
        let bytes = plot::render_sized(&fig, format, size).map_err(render_error)?;
        let rows = match &a.csv {
            Some(_) => Some(p.trajectory(&t, dt).map_err(library_error)?.samples),
            None => None,
        };
        (bytes, rows)
    };
    outputs.stage_bytes("--out", &bytes)?;
    if let Some(rows) = rows {
        outputs.stage_bytes("--csv", &io::trajectory_csv(&rows, p.scale()))?;
    }
    for path in outputs.commit()? {
        eprintln!("wrote {}", path.display());
    }
    Ok(0)
}
