//! `regionmap arm`: the moving arm, a still or an animated GIF.

use std::path::PathBuf;

use clap::Args;

use super::args::{
    FigureArgs, GridArgs, ModelArgs, number, optimal_t, parse_pair, problem, solved,
};
use super::files::{Outputs, render_error};
use super::{CliError, library_error};
use crate::plot::{self, ArmFigure, Format, models};

/// `regionmap arm`.
#[derive(Debug, Args)]
pub struct ArmArgs {
    /// Target configuration φ1ᵀ,φ2ᵀ in radians (at rest), within 4π of the start.
    #[arg(long, value_name = "PHI1,PHI2", value_parser = parse_pair, allow_hyphen_values = true)]
    pub target: [f64; 2],
    /// The figure: .svg, .png or .pdf (a still with the instants), .gif (an animation).
    #[arg(long, value_name = "ARM.svg|ARM.png|ARM.pdf|ARM.gif")]
    pub out: PathBuf,
    /// The figure's size.
    #[command(flatten)]
    pub figure: FigureArgs,
    /// Number of evenly spaced instants drawn (start and target included), 2 to 100.
    #[arg(value_parser = number::<usize>, long, default_value_t = 14)]
    pub instants: usize,
    /// Length of link 2 (O2 to the gripper) over L1; for drawing only.
    #[arg(value_parser = number::<f64>, long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub l2: f64,
    /// Draw the time-optimal control (searched as by `solve --optimal`) instead of the
    /// best three-switch one.
    #[arg(long)]
    pub optimal: bool,
    /// The arm and the start.
    #[command(flatten)]
    pub model: ModelArgs,
    /// The lattice the target is continued along (that of the map with these options).
    #[command(flatten)]
    pub grid: GridArgs,
}

/// Frames of the animation.
const FRAMES: usize = 60;
/// The largest side of an animation, px.
const GIF_MAX: u32 = 1200;

/// Runs `arm`.
pub fn run(a: &ArmArgs) -> Result<u8, CliError> {
    let mut outputs = Outputs::new();
    let format = outputs.plan_figure("--out", &a.out, true)?;
    let size = a.figure.size()?;
    if format == Format::Gif
        && [size.width, size.height]
            .iter()
            .any(|v| v.is_some_and(|v| v > GIF_MAX))
    {
        return Err(CliError::usage(format!(
            "--width/--height: a .gif has {FRAMES} frames and at most {GIF_MAX} px a side (about 10 s to encode)"
        )));
    }
    if !(2..=100).contains(&a.instants) {
        return Err(CliError::usage(format!(
            "--instants = {}: must be between 2 and 100",
            a.instants
        )));
    }
    if !(1e-3..=100.0).contains(&a.l2) {
        return Err(CliError::usage(format!(
            "--l2 = {:?}: must be between 1e-3 and 100 (the drawn link 2 over L1)",
            a.l2
        )));
    }
    let p = problem(&a.model, &a.grid, 60)?;
    let t = solved(&p, a.target, a.optimal)?;
    let three;
    let optimum;
    let fig = if a.optimal {
        let t_opt = optimal_t(&t)?;
        optimum = p
            .optimal_trajectory(&t, t_opt / (FRAMES - 1) as f64)
            .map_err(library_error)?;
        models::arm_figure_optimal(&p, &t, &optimum, a.l2, a.instants)
    } else {
        let best = t.answer.best().expect("solved");
        three = p
            .trajectory(&t, best.times.t_final / (FRAMES - 1) as f64)
            .map_err(library_error)?;
        models::arm_figure(&p, &t, &three, a.l2, a.instants)
    };
    let bytes = match format {
        Format::Gif => {
            let frames: Vec<ArmFigure> = (0..fig.samples.len())
                .map(|k| ArmFigure {
                    frame: Some(k),
                    ..fig.clone()
                })
                .collect();
            plot::animate_sized(&frames, 80, size).map_err(render_error)?
        }
        _ => plot::render_sized(&fig, format, size).map_err(render_error)?,
    };
    outputs.stage_bytes("--out", &bytes)?;
    outputs.commit()?;
    eprintln!("wrote {}", a.out.display());
    Ok(0)
}
