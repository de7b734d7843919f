//! The command line: it parses, calls the pipeline and prints. Exit status: 0 done,
//! 1 no solution, 2 bad input.
//!
//! One file per subcommand; [`args`] holds the shared argument types, [`text`] the
//! human-readable output, `files` the output paths, `progress` the progress bars.

pub mod args;
mod arm;
mod boundary;
mod files;
mod map;
mod progress;
mod solve;
mod study;
mod sweep;
pub mod text;
mod trajectory;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

pub use arm::ArmArgs;
pub use boundary::BoundaryArgs;
pub use map::MapArgs;
pub use solve::SolveArgs;
pub use study::StudyArgs;
pub use sweep::SweepArgs;
pub use trajectory::TrajectoryArgs;

use crate::model::ModelError;
use crate::pipeline::ProblemError;

/// Exit status for bad input.
pub const EXIT_USAGE: u8 = 2;
/// Exit status when no mode converged.
pub const EXIT_NO_SOLUTION: u8 = 1;

/// Minimum-time relay controls of a planar two-link manipulator.
///
/// Without a subcommand: trace Φ0(l) (and Φ0(0) for comparison), classify and solve a
/// grid of targets, and draw the region map (the paper's Fig. 2) with the grid CSV and
/// the boundary CSV. Angles are in rad; times are dimensionless (unit sqrt(m L1²/M2⁰))
/// unless --params gives the arm in SI units.
#[derive(Debug, Parser)]
#[command(
    name = "regionmap",
    version,
    about,
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true
)]
pub struct Cli {
    /// What to do (default: the region map).
    #[command(subcommand)]
    pub command: Option<Command>,
    /// The region map's options.
    #[command(flatten)]
    pub map: MapArgs,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Solve one target: the best three-switch control (mode, t1, t2, t3, T).
    ///
    /// Classifies the target by the traced Φ0(l), solves system (3.2) for the modes of its
    /// region along the lattice's continuation chain (exactly the sweep's answer where the
    /// target is a grid point) and prints the fastest, re-verified by simulation, as text
    /// or --json. With --optimal: its maximum-principle certificate and the fastest
    /// certified control found with any number of switchings and singular arcs, searched
    /// along the same chain from the start (the parents' optima, every three-switch mode,
    /// the modes stopped on a constraint) and repaired from the neighbours, as the optimal
    /// sweep does: not a proof of global optimality (README, "True optimum").
    Solve(SolveArgs),
    /// Trace the boundary Φ0(l) (semi-inverse method) and write its points as CSV.
    ///
    /// Φ0(l) is the set of targets where both drives switch once (section 3.1); it is
    /// traced from the start in four branches (alpha, beta) until each leaves the box.
    Boundary(BoundaryArgs),
    /// Solve a grid of targets and write its CSV (and a heatmap of T with --out).
    ///
    /// The grid CSV has one row per target with its region, mode and switching times;
    /// --optimal adds the certificate and the searched optimum per target and draws the
    /// gap T/T_opt − 1 instead of T.
    Sweep(SweepArgs),
    /// Fig. 3 for one target: angles, velocities and torques against time.
    ///
    /// The best three-switch control of `solve`, simulated; the switching instants are
    /// marked. With --optimal the time-optimal control of `solve --optimal` instead
    /// (singular arcs shaded, the three-switch T marked; --compare overlays the
    /// three-switch histories). --csv writes the samples.
    Trajectory(TrajectoryArgs),
    /// The moving arm in the plane for one target (still image, or an animated GIF).
    ///
    /// Both links at evenly spaced instants of the best three-switch control (with
    /// --optimal, of the time-optimal one), with the gripper's path; the view is cropped
    /// to what the motion reaches.
    Arm(ArmArgs),
    /// Parameter studies: one map per arm over many arms, sharded (by hand or as a Slurm
    /// array), merged into a summary and an atlas.
    ///
    /// `study run STUDY.toml --out-dir DIR [--shard K/N]` runs the jobs (all, or one
    /// shard); `study merge DIR` checks that all are complete and writes summary.csv, the
    /// atlas and manifest.json. Every CSV and figure is byte-identical however the jobs
    /// were split.
    Study(StudyArgs),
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
    /// Bad input (exit status 2).
    pub fn usage(message: impl Into<String>) -> Self {
        Self {
            code: EXIT_USAGE,
            message: message.into(),
        }
    }

    /// No solution, or a computation that failed (exit status 1).
    pub fn failed(message: impl Into<String>) -> Self {
        Self {
            code: EXIT_NO_SOLUTION,
            message: message.into(),
        }
    }
}

/// The command-line flag of a library parameter.
pub fn flag_of(param: &str) -> &str {
    match param {
        "i1" => "--i1",
        "i2" => "--i2",
        "l" => "--l",
        "m1_max" => "--m1-max",
        "start" => "--from",
        "target" => "--target",
        "tol" => "--tol",
        "grid" => "--grid",
        "extent" => "--extent",
        "max_iter" => "--max-iter",
        "dt" => "--dt",
        other => other,
    }
}

/// A library error in the terms of the command line.
pub fn library_error(e: ProblemError) -> CliError {
    match e {
        ProblemError::Model(ModelError::Invalid { param, value, rule }) => {
            CliError::usage(format!("{} = {value:?}: {rule}", flag_of(param)))
        }
        ProblemError::Model(ModelError::MassMatrix { lhs, rhs, .. }) => CliError::usage(format!(
            "--i1, --i2, --l: the mass matrix must be positive definite for every angle, which needs \
             (I1 + 1)·I2 > l², but (I1 + 1)·I2 = {lhs} and l² = {rhs}"
        )),
        ProblemError::Model(other) => CliError::usage(other.to_string()),
        ProblemError::Option(o) => {
            CliError::usage(format!("{} = {}: {}", flag_of(o.param), o.value, o.rule))
        }
        ProblemError::NonFinite { what, value } => CliError::usage(format!(
            "{} {},{}: both angles must be finite numbers",
            flag_of(what),
            value[0],
            value[1]
        )),
        other @ (ProblemError::Map(_)
        | ProblemError::Unclassified { .. }
        | ProblemError::NoSolution { .. }
        | ProblemError::Integration(_)
        | ProblemError::NoOptimum { .. }) => CliError::failed(other.to_string()),
    }
}

/// Runs a parsed command line; returns the exit status.
pub fn run(cli: Cli) -> Result<u8, CliError> {
    match &cli.command {
        Some(Command::Solve(a)) => solve::run(a),
        Some(Command::Boundary(a)) => boundary::run(a),
        Some(Command::Sweep(a)) => sweep::run(a),
        Some(Command::Trajectory(a)) => trajectory::run(a),
        Some(Command::Arm(a)) => arm::run(a),
        Some(Command::Study(a)) => study::run(a),
        None => map::run(&cli.map),
    }
}

/// Entry point of the binary: parses `std::env::args`, runs, prints errors. Without
/// arguments it prints the help on stderr and exits with status 2.
pub fn main() -> ExitCode {
    files::install_signal_cleanup();
    if std::env::args_os().len() <= 1 {
        let mut cmd = <Cli as clap::CommandFactory>::command();
        eprintln!("{}", cmd.render_help());
        return ExitCode::from(2);
    }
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
