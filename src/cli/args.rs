//! Argument types shared by the subcommands, and the problem they describe.

use std::path::PathBuf;

use clap::Args;

use super::{CliError, library_error};
use crate::io;
use crate::pipeline::{Options, Problem};

/// The arm and the start, shared by every subcommand.
#[derive(Debug, Args, Clone)]
pub struct ModelArgs {
    /// l = O2C / L1 (dimensionless).
    #[arg(
        value_parser = number::<f64>,
        long,
        default_value_t = 0.2,
        conflicts_with = "params",
        allow_hyphen_values = true
    )]
    pub l: f64,
    /// I1, inertia of link 1 about O1 over m·L1².
    #[arg(value_parser = number::<f64>, long, default_value_t = 1.0 / 3.0, conflicts_with = "params", allow_hyphen_values = true)]
    pub i1: f64,
    /// I2, inertia of link 2 about O2 over m·L1².
    #[arg(value_parser = number::<f64>, long, default_value_t = 1.0 / 3.0, conflicts_with = "params", allow_hyphen_values = true)]
    pub i2: f64,
    /// M1⁰ / M2⁰, shoulder torque limit over elbow torque limit.
    #[arg(
        value_parser = number::<f64>,
        long = "m1-max",
        default_value_t = 2.0,
        conflicts_with = "params",
        allow_hyphen_values = true
    )]
    pub m1_max: f64,
    /// SI parameters from a TOML file (keys link1_length, com_distance, mass2, inertia1,
    /// inertia2, torque1_max, torque2_max). Every time is then also given in seconds
    /// (JSON "seconds", CSV columns ending in _s) and figures are drawn in s, m and N·m.
    #[arg(long, value_name = "FILE.toml")]
    pub params: Option<PathBuf>,
    /// Start configuration φ1⁰,φ2⁰ in radians (at rest); the box is centred on it.
    #[arg(long, value_name = "PHI1,PHI2", default_value = "0,0", value_parser = parse_pair, allow_hyphen_values = true)]
    pub from: [f64; 2],
    /// Integration tolerance (relative and absolute), 1e-14 to 1e-9.
    #[arg(value_parser = number::<f64>, long, default_value = "1e-12", allow_hyphen_values = true)]
    pub tol: f64,
}

/// The box and the grid. For `solve`, `trajectory` and `arm` they set the lattice along
/// which the target is continued from the start, so that the answer is the map's.
#[derive(Debug, Args, Clone)]
pub struct GridArgs {
    /// Points per axis of the grid over the box (2 to 2001).
    #[arg(value_parser = number::<usize>, long, default_value_t = 101)]
    pub grid: usize,
    /// Half-width E of the box start + [−E, E]² of target angles, rad (at most 4π).
    #[arg(value_parser = number::<f64>, long, default_value_t = 2.0 * std::f64::consts::PI, allow_hyphen_values = true)]
    pub extent: f64,
}

impl Default for GridArgs {
    fn default() -> Self {
        Self {
            grid: 101,
            extent: 2.0 * std::f64::consts::PI,
        }
    }
}

/// How the angle axes of a figure are ticked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TicksArg {
    /// Multiples of π/2 (π/4, π, … for other ranges), labelled −2π … 2π.
    Pi,
    /// Nice decimal steps.
    Decimal,
}

impl From<TicksArg> for crate::plot::Ticks {
    fn from(t: TicksArg) -> Self {
        match t {
            TicksArg::Pi => crate::plot::Ticks::Pi,
            TicksArg::Decimal => crate::plot::Ticks::Decimal,
        }
    }
}

/// The size of a figure.
#[derive(Debug, Args, Clone)]
pub struct FigureArgs {
    /// Width of the figure in pixels (points for a PDF), 100 to 10000; the height follows
    /// the figure's aspect unless --height is given too.
    #[arg(value_parser = number::<u32>, long, value_name = "PX")]
    pub width: Option<u32>,
    /// Height of the figure in pixels (points for a PDF), 100 to 10000.
    #[arg(value_parser = number::<u32>, long, value_name = "PX")]
    pub height: Option<u32>,
}

/// The size of a figure over target angles, and how its angle axes are ticked.
#[derive(Debug, Args, Clone)]
pub struct AngleFigureArgs {
    /// The size.
    #[command(flatten)]
    pub size: FigureArgs,
    /// Ticks of the angle axes.
    #[arg(long, value_enum, default_value_t = TicksArg::Pi)]
    pub ticks: TicksArg,
}

impl FigureArgs {
    /// The validated output size.
    pub fn size(&self) -> Result<crate::plot::Size, CliError> {
        let size = crate::plot::Size {
            width: self.width,
            height: self.height,
        };
        size.validate()
            .map_err(|o| CliError::usage(format!("--{} = {}: {}", o.param, o.value, o.rule)))?;
        Ok(size)
    }
}

/// Parses a number, ignoring spaces around it (as `--target` and `--from` do).
pub fn number<T: std::str::FromStr>(s: &str) -> Result<T, String>
where
    T::Err: std::fmt::Display,
{
    s.trim()
        .parse::<T>()
        .map_err(|e| format!("`{s}` is not a valid number: {e}"))
}

/// Parses `a,b` into two finite numbers.
pub fn parse_pair(s: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 2 {
        return Err(format!(
            "expected two angles in radians separated by a comma, e.g. 1,2; got `{s}`"
        ));
    }
    let mut out = [0.0; 2];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p
            .parse::<f64>()
            .map_err(|_| format!("`{p}` is not a number (in `{s}`)"))?;
        if !o.is_finite() {
            return Err(format!("`{p}` is not a finite number (in `{s}`)"));
        }
    }
    Ok(out)
}

/// `value` must be finite and positive.
pub fn positive(flag: &str, value: f64) -> Result<(), CliError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(CliError::usage(format!(
            "{flag} = {value:?}: must be finite and positive"
        )))
    }
}

/// The integrator steps one single-target command may take (`solve`, `trajectory`,
/// `arm`): about 15 s of work on the machine CI uses.
pub const COMMAND_BUDGET: u64 = 60_000_000;

/// The answer for `target` (analysed with `optimal`) within [`COMMAND_BUDGET`] (exit
/// status 1 when it runs out).
pub fn answer(
    p: &Problem,
    target: [f64; 2],
    optimal: bool,
) -> Result<crate::pipeline::TargetAnswer, CliError> {
    crate::integrate::set_process_budget(COMMAND_BUDGET);
    let t = if optimal {
        p.solve_optimal(target)
    } else {
        p.solve(target)
    }
    .map_err(library_error)?;
    if crate::integrate::process_budget_exhausted() {
        return Err(CliError::failed(format!(
            "budget_exhausted: target ({}, {}): the command's work budget ({COMMAND_BUDGET} \
             integrator steps) ran out before the chain of lattice nodes to the target was \
             solved; this arm is near the limits of the parameter ranges (README, \"Limits\")",
            target[0], target[1]
        )));
    }
    Ok(t)
}

/// The answer for `target` (analysed with `optimal`), which must have a solution (exit
/// status 1 otherwise).
pub fn solved(
    p: &Problem,
    target: [f64; 2],
    optimal: bool,
) -> Result<crate::pipeline::TargetAnswer, CliError> {
    let t = answer(p, target, optimal)?;
    if t.answer.best().is_none() {
        return Err(CliError::failed(format!(
            "no three-switch mode converged for target ({}, {}); `regionmap solve` lists the reasons",
            target[0], target[1]
        )));
    }
    Ok(t)
}

/// T of the time-optimal control of an analysed answer (exit status 1 when the search
/// failed).
pub fn optimal_t(t: &crate::pipeline::TargetAnswer) -> Result<f64, CliError> {
    match t.analysis.as_ref().map(|a| &a.optimum) {
        Some(Ok(o)) => Ok(o.t_final),
        Some(Err(e)) => Err(CliError::failed(format!(
            "no time-optimal control for target ({}, {}): {e}",
            t.endpoints.target[0], t.endpoints.target[1]
        ))),
        None => Err(CliError::failed(format!(
            "no time-optimal control for target ({}, {}): it is the start, or there is no three-switch answer to search from",
            t.endpoints.target[0], t.endpoints.target[1]
        ))),
    }
}

/// The validated problem of the model and grid options (the params file read once).
pub fn problem(m: &ModelArgs, g: &GridArgs, max_iter: usize) -> Result<Problem, CliError> {
    problem_with(m, g, max_iter, SearchArgs::default())
}

/// Which three-switch solutions the optimum search starts from (`--starts`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum StartsArg {
    /// Those faster than the best certified optimum so far (the default).
    #[default]
    Faster,
    /// All of them: about 5× the time; more starts at each node, but the chain that carries
    /// optima on differs, so its answer can be slower than the default's (README).
    All,
}

/// The optimum search's options, shared by `solve` and `sweep` (both need --optimal).
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct SearchArgs {
    /// With --optimal: which three-switch solutions the search starts from at each node,
    /// `faster` (than the best certified optimum so far; the default) or `all` (about 5×
    /// the time; more starts at each node, but its chain differs and can end slower).
    #[arg(long, value_enum, default_value_t = StartsArg::Faster)]
    pub starts: StartsArg,
    /// With --optimal: where the relay search would end short on a singular arc of order 2
    /// (`order2_singular_arc`), go on with needles up to N switchings in all (14 to 120;
    /// 0 stops at 12). Such relays approach the arc's chattering optimum from above and
    /// are certified where they meet the certificate's tolerance (their `bunch` and note
    /// say what they approximate); seconds per such target.
    #[arg(long, value_name = "N", value_parser = number::<usize>,
          default_value_t = crate::optimal::CHATTER_SWITCHES)]
    pub chatter_switchings: usize,
    /// With --optimal: passes of the lateral repair from the neighbours, 1 (the default) or
    /// 2 (what each neighbour hands on repaired from its own neighbours first: a faster
    /// optimum travels one grid step more; near the mass matrix's bound, e.g. l = 0.6, it
    /// finds faster optima where the chain runs on a slower one; solve costs about 30 %
    /// more).
    #[arg(long, value_name = "N", value_parser = number::<usize>, default_value_t = 1)]
    pub repair_passes: usize,
}

impl Default for SearchArgs {
    fn default() -> Self {
        Self {
            starts: StartsArg::Faster,
            chatter_switchings: crate::optimal::CHATTER_SWITCHES,
            repair_passes: 1,
        }
    }
}

impl SearchArgs {
    /// Each option set away from its default needs --optimal.
    pub fn check(&self, optimal: bool) -> Result<(), CliError> {
        if optimal {
            return Ok(());
        }
        if self.starts != StartsArg::Faster {
            return Err(CliError::usage(
                "--starts: needs --optimal (it chooses where the optimum search starts)",
            ));
        }
        if self.chatter_switchings != crate::optimal::CHATTER_SWITCHES {
            return Err(CliError::usage(
                "--chatter-switchings: needs --optimal (it extends the optimum search)",
            ));
        }
        if self.repair_passes != 1 {
            return Err(CliError::usage(
                "--repair-passes: needs --optimal (it repairs the optimum search's answers)",
            ));
        }
        Ok(())
    }
}

/// [`problem`] with the optimum search's options.
pub fn problem_with(
    m: &ModelArgs,
    g: &GridArgs,
    max_iter: usize,
    search: SearchArgs,
) -> Result<Problem, CliError> {
    let options = Options {
        tol: m.tol,
        max_iter,
        grid: g.grid,
        extent: g.extent,
        starts: match search.starts {
            StartsArg::Faster => crate::optimal::Starts::Faster,
            StartsArg::All => crate::optimal::Starts::All,
        },
        chatter_switches: search.chatter_switchings,
        repair_passes: search.repair_passes,
        ..Options::default()
    };
    let builder = Problem::builder().start(m.from).options(options);
    let builder = match &m.params {
        Some(path) => builder
            .si(io::read_params(path).map_err(|e| CliError::usage(format!("--params: {e}")))?),
        None => builder.arm(
            crate::model::Arm::new(m.i1, m.i2, m.l, m.m1_max)
                .map_err(|e| library_error(e.into()))?,
        ),
    };
    builder.build().map_err(|e| match (&m.params, e) {
        // SI rules name the params file's keys.
        (Some(path), crate::pipeline::ProblemError::Model(source)) => CliError::usage(format!(
            "--params: {}",
            io::ParamsError::Model {
                path: path.clone(),
                source,
            }
        )),
        (_, e) => library_error(e),
    })
}
