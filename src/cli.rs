//! Command-line parsing and dispatch. Exit status: 0 done, 1 no solution, 2 bad input.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

use crate::integrate::Tolerance;
use crate::io;
use crate::model::{Arm, Endpoints, ModelError, Scale};
use crate::modes::OneSwitch;
use crate::solve::{self, Answer, SolverOptions};

/// Exit status for bad input.
pub const EXIT_USAGE: u8 = 2;
/// Exit status when no mode converged.
pub const EXIT_NO_SOLUTION: u8 = 1;

/// Minimum-time relay controls of a planar two-link manipulator.
#[derive(Debug, Parser)]
#[command(name = "regionmap", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Solve one target: switching times t1, t2, t3 and T of the best three-switch mode.
    Solve(SolveArgs),
}

/// The arm and the start, shared by every subcommand.
#[derive(Debug, Args, Clone)]
pub struct ModelArgs {
    /// l = O2C / L1 (dimensionless).
    #[arg(
        long,
        default_value_t = 0.2,
        conflicts_with = "params",
        allow_hyphen_values = true
    )]
    pub l: f64,
    /// I1, inertia of link 1 about O1 over m·L1².
    #[arg(long, default_value_t = 1.0 / 3.0, conflicts_with = "params", allow_hyphen_values = true)]
    pub i1: f64,
    /// I2, inertia of link 2 about O2 over m·L1².
    #[arg(long, default_value_t = 1.0 / 3.0, conflicts_with = "params", allow_hyphen_values = true)]
    pub i2: f64,
    /// M1⁰ / M2⁰, shoulder torque limit over elbow torque limit.
    #[arg(
        long = "m1-max",
        default_value_t = 2.0,
        conflicts_with = "params",
        allow_hyphen_values = true
    )]
    pub m1_max: f64,
    /// SI parameters from a TOML file (keys link1_length, com_distance, mass2, inertia1,
    /// inertia2, torque1_max, torque2_max); times are then also given in seconds.
    #[arg(long, value_name = "FILE.toml")]
    pub params: Option<PathBuf>,
    /// Start configuration φ1⁰,φ2⁰ in radians (at rest).
    #[arg(long, value_name = "PHI1,PHI2", default_value = "0,0", value_parser = parse_pair, allow_hyphen_values = true)]
    pub from: [f64; 2],
    /// Integration tolerance (relative and absolute), 1e-14 to 1e-6.
    #[arg(long, default_value = "1e-12", allow_hyphen_values = true)]
    pub tol: f64,
}

/// `regionmap solve`.
#[derive(Debug, Args)]
pub struct SolveArgs {
    /// Target configuration φ1ᵀ,φ2ᵀ in radians (at rest).
    #[arg(long, value_name = "PHI1,PHI2", value_parser = parse_pair, allow_hyphen_values = true)]
    pub target: [f64; 2],
    /// The arm and the start.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Iteration limit of each Levenberg–Marquardt run (0 disables solving).
    #[arg(long, default_value_t = 60)]
    pub max_iter: usize,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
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

/// A command-line error: message and exit status.
#[derive(Debug)]
pub struct CliError {
    /// Exit status.
    pub code: u8,
    /// Message for stderr.
    pub message: String,
}

impl CliError {
    fn usage(message: impl Into<String>) -> Self {
        Self {
            code: EXIT_USAGE,
            message: message.into(),
        }
    }
}

fn flag_of(param: &str) -> &str {
    match param {
        "i1" => "--i1",
        "i2" => "--i2",
        "l" => "--l",
        "m1_max" => "--m1-max",
        "from" => "--from",
        "target" => "--target",
        other => other,
    }
}

fn model_error(e: ModelError) -> CliError {
    match e {
        ModelError::Invalid { param, value, rule } => {
            CliError::usage(format!("{} = {value}: {rule}", flag_of(param)))
        }
        ModelError::MassMatrix { lhs, rhs, .. } => CliError::usage(format!(
            "--i1, --i2, --l: the mass matrix must be positive definite for every angle, which needs \
             (I1 + 1)·I2 > l², but (I1 + 1)·I2 = {lhs} and l² = {rhs}"
        )),
        other => CliError::usage(other.to_string()),
    }
}

/// The validated arm, its SI scale when `--params` is given, and the tolerance.
pub fn resolve_model(m: &ModelArgs) -> Result<(Arm, Option<Scale>, Tolerance), CliError> {
    if !(m.tol.is_finite() && (1e-14..=1e-6).contains(&m.tol)) {
        return Err(CliError::usage(format!(
            "--tol = {}: must be between 1e-14 and 1e-6",
            m.tol
        )));
    }
    let tol = Tolerance::uniform(m.tol);
    match &m.params {
        Some(path) => {
            let si = io::read_params(path).map_err(|e| CliError::usage(e.to_string()))?;
            let (arm, scale) = si
                .to_dimensionless()
                .map_err(|e| CliError::usage(e.to_string()))?;
            Ok((arm, Some(scale), tol))
        }
        None => {
            let arm = Arm::new(m.i1, m.i2, m.l, m.m1_max).map_err(model_error)?;
            Ok((arm, None, tol))
        }
    }
}

fn describe(answer: &Answer, arm: &Arm, e: &Endpoints, scale: Option<Scale>) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "target ({}, {}) rad from ({}, {}) rad",
        e.target[0], e.target[1], e.start[0], e.start[1]
    );
    let _ = writeln!(
        s,
        "arm (dimensionless): I1 = {}, I2 = {}, l = {}, M1max/M2max = {}",
        arm.i1(),
        arm.i2(),
        arm.l(),
        arm.m1_max()
    );
    let kind = match answer.region.kind() {
        Some(OneSwitch::M1) => "mode (3.1)(1): M1 switches once, M2 twice",
        Some(OneSwitch::M2) => "mode (3.1)(2): M2 switches once, M1 twice",
        None => "nothing to do",
    };
    let _ = writeln!(s, "region {}: {kind}", answer.region);
    if answer.fell_back {
        let _ = writeln!(
            s,
            "note: that kind has no solution here; the other kind was used"
        );
    }
    let _ = writeln!(s, "candidates:");
    for (i, c) in answer.candidates.iter().enumerate() {
        let mark = if Some(i) == answer.best { "*" } else { " " };
        let _ = writeln!(s, " {mark} {c}");
    }
    if let Some(best) = answer.best() {
        let t = best.times;
        let _ = writeln!(
            s,
            "best: {}  t1 = {:.6}  t2 = {:.6}  t3 = {:.6}  T = {:.6}  (max |(3.2)| = {:.1e})",
            best.mode, t.t1, t.t2, t.t3, t.t_final, best.residual
        );
        if let Some(sc) = scale {
            let ts = t.scaled(sc.time);
            let _ = writeln!(
                s,
                "in seconds:  t1 = {:.6}  t2 = {:.6}  t3 = {:.6}  T = {:.6}  (time unit sqrt(m L1²/M2max) = {:.6} s)",
                ts.t1, ts.t2, ts.t3, ts.t_final, sc.time
            );
        }
    } else {
        let _ = writeln!(s, "no mode converged");
    }
    s
}

fn run_solve(a: &SolveArgs) -> Result<u8, CliError> {
    let (arm, scale, tol) = resolve_model(&a.model)?;
    let e = Endpoints {
        start: a.model.from,
        target: a.target,
    };
    e.validate().map_err(model_error)?;
    let opts = SolverOptions {
        tol,
        max_iter: a.max_iter,
        ..SolverOptions::default()
    };
    let answer = solve::solve(&arm, &e, &opts);
    if a.json {
        let v = io::answer_json(&answer, scale);
        println!("{}", serde_json::to_string_pretty(&v).expect("JSON"));
    } else {
        print!("{}", describe(&answer, &arm, &e, scale));
    }
    Ok(if answer.best.is_some() {
        0
    } else {
        EXIT_NO_SOLUTION
    })
}

/// Runs a parsed command line; returns the exit status.
pub fn run(cli: Cli) -> Result<u8, CliError> {
    match &cli.command {
        Command::Solve(a) => run_solve(a),
    }
}

/// Entry point of the binary: parses `std::env::args`, runs, prints errors.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(e.exit_code().clamp(0, 255) as u8);
        }
    };
    match run(cli) {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("error: {}", e.message);
            ExitCode::from(e.code)
        }
    }
}
