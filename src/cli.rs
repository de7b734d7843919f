//! Command-line parsing and dispatch. Exit status: 0 done, 1 no solution, 2 bad input.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::boundary::{self, BranchEnd, TraceOptions};
use crate::integrate::Tolerance;
use crate::io;
use crate::map::{self, RegionMap, Sweep, SweepOptions};
use crate::model::{Arm, Endpoints, ModelError, Scale};
use crate::modes::OneSwitch;
use crate::plot;
use crate::solve::{self, Answer, SolverOptions};

/// Exit status for bad input.
pub const EXIT_USAGE: u8 = 2;
/// Exit status when no mode converged.
pub const EXIT_NO_SOLUTION: u8 = 1;

/// Minimum-time relay controls of a planar two-link manipulator.
///
/// Without a subcommand: trace Φ0(l) and Φ0(0), classify and solve a grid of targets,
/// and draw the region map (the paper's Fig. 2) with its CSV files.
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
    /// Solve one target: switching times t1, t2, t3 and T of the best three-switch mode.
    Solve(SolveArgs),
    /// Trace the boundary Φ0(l) only (semi-inverse method) and write its CSV.
    Boundary(BoundaryArgs),
    /// Classify and solve a grid of targets and write its CSV (and a T-map with --out).
    Sweep(SweepArgs),
    /// Fig. 3: time histories of the best three-switch control for one target.
    Trajectory(TrajectoryArgs),
    /// The moving arm in the plane for one target (still image or animated GIF).
    Arm(ArmArgs),
}

/// `regionmap trajectory`.
#[derive(Debug, Args)]
pub struct TrajectoryArgs {
    /// Target configuration φ1ᵀ,φ2ᵀ in radians (at rest).
    #[arg(long, value_name = "PHI1,PHI2", value_parser = parse_pair, allow_hyphen_values = true)]
    pub target: [f64; 2],
    /// The figure, .svg or .png.
    #[arg(long, value_name = "FIG.svg|FIG.png")]
    pub out: PathBuf,
    /// Samples t,phi1,dphi1,phi2,dphi2,M1,M2 at the step --dt (and at every switching
    /// instant and T); in s, rad/s and N·m with --params.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Sample step of the CSV, in the output time unit (s with --params).
    #[arg(long, default_value_t = 0.01, allow_hyphen_values = true)]
    pub dt: f64,
    /// The arm and the start.
    #[command(flatten)]
    pub model: ModelArgs,
}

/// `regionmap arm`.
#[derive(Debug, Args)]
pub struct ArmArgs {
    /// Target configuration φ1ᵀ,φ2ᵀ in radians (at rest).
    #[arg(long, value_name = "PHI1,PHI2", value_parser = parse_pair, allow_hyphen_values = true)]
    pub target: [f64; 2],
    /// The figure: .svg or .png (a still with the instants), .gif (an animation).
    #[arg(long, value_name = "ARM.svg|ARM.png|ARM.gif")]
    pub out: PathBuf,
    /// Number of evenly spaced instants drawn (start and target included), 2 to 100.
    #[arg(long, default_value_t = 14)]
    pub instants: usize,
    /// Length of link 2 (O2 to the gripper) over L1; for drawing only.
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub l2: f64,
    /// The arm and the start.
    #[command(flatten)]
    pub model: ModelArgs,
}

/// The box and the grid.
#[derive(Debug, Args, Clone)]
pub struct GridArgs {
    /// Points per axis of the grid over Φ (2 to 2001).
    #[arg(long, default_value_t = 101)]
    pub grid: usize,
    /// Half-width E of the box Φ = [−E, E]² of absolute target angles, rad.
    #[arg(long, default_value_t = 2.0 * std::f64::consts::PI, allow_hyphen_values = true)]
    pub extent: f64,
    /// No progress bar (it is also hidden when stderr is not a terminal).
    #[arg(long)]
    pub no_progress: bool,
}

/// `regionmap --out FIG` (no subcommand): the paper's Fig. 2 for any arm.
#[derive(Debug, Args, Clone)]
pub struct MapArgs {
    /// The figure, .svg or .png.
    #[arg(long, value_name = "FIG.svg|FIG.png", required = true)]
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
    /// The arm and the start.
    #[command(flatten)]
    pub model: ModelArgs,
}

/// `regionmap boundary`.
#[derive(Debug, Args)]
pub struct BoundaryArgs {
    /// Boundary CSV to write.
    #[arg(long, value_name = "FILE")]
    pub csv: PathBuf,
    /// Half-width E of the box Φ = [−E, E]², rad.
    #[arg(long, default_value_t = 2.0 * std::f64::consts::PI, allow_hyphen_values = true)]
    pub extent: f64,
    /// Accepted for symmetry with `sweep` (tracing shows no progress bar).
    #[arg(long)]
    pub no_progress: bool,
    /// The arm and the start.
    #[command(flatten)]
    pub model: ModelArgs,
}

/// `regionmap sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// Grid CSV to write.
    #[arg(long, value_name = "FILE")]
    pub csv: PathBuf,
    /// Also draw T over the grid as a heatmap (.svg or .png); with --optimal, the gap
    /// T/T_opt − 1 instead.
    #[arg(long, value_name = "TMAP.svg|TMAP.png")]
    pub out: Option<PathBuf>,
    /// Certify every point's answer with the maximum principle and search the true
    /// optimum (adds CSV columns pmp_status, T_opt, M1_switch_count, M2_switch_count, gap).
    #[arg(long)]
    pub optimal: bool,
    /// The grid.
    #[command(flatten)]
    pub grid: GridArgs,
    /// The arm and the start.
    #[command(flatten)]
    pub model: ModelArgs,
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
    /// Also certify the answer with the maximum principle and search the true
    /// time-optimal control (any number of switchings).
    #[arg(long)]
    pub optimal: bool,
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
    let _ = writeln!(s, "region {} (by the traced Φ0(l)): {kind}", answer.region);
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

fn describe_analysis(a: &crate::optimal::Analysis, t3: f64, scale: Option<Scale>) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let c = &a.pmp;
    let _ = writeln!(
        s,
        "maximum principle, three-switch answer: {} (max violation {:.2e}){}",
        c.status.name(),
        c.max_violation,
        c.reason
            .as_ref()
            .map(|r| format!(": {r}"))
            .unwrap_or_default()
    );
    match &a.optimum {
        Ok(o) => {
            let first = o.first_sign();
            let sign = |d: usize| if first[d] > 0 { '+' } else { '−' };
            let fmt = |xs: &[f64]| {
                xs.iter()
                    .map(|t| format!("{t:.6}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let _ = writeln!(
                s,
                "time-optimal: T = {:.6}{}  (gap of the three-switch answer {:.4} %)",
                o.t_final,
                scale
                    .map(|sc| format!(" ({:.6} s)", o.t_final * sc.time))
                    .unwrap_or_default(),
                100.0 * (t3 / o.t_final - 1.0)
            );
            for d in 0..2 {
                let arc = o
                    .singular
                    .as_ref()
                    .map(|sg| &sg.control.arc)
                    .filter(|a| a.drive == d + 1)
                    .map(|a| {
                        format!(
                            "; singular arc on [{:.6}, {:.6}], torque {:.4} … {:.4}, then {}M{}⁰",
                            a.t_entry,
                            a.t_exit,
                            a.torque_range[0],
                            a.torque_range[1],
                            if a.sign_after > 0 { '+' } else { '−' },
                            d + 1
                        )
                    })
                    .unwrap_or_default();
                let _ = writeln!(
                    s,
                    "  M{}: first {}M{}⁰, switches at [{}]{arc}",
                    d + 1,
                    sign(d),
                    d + 1,
                    fmt(o.switches(d))
                );
            }
            let _ = writeln!(
                s,
                "  max |(3.2)| = {:.1e}, certificate {}, {} needle(s) inserted",
                o.residual,
                o.certificate.status.name(),
                o.needles
            );
            if let Some(note) = &o.note {
                let _ = writeln!(s, "  note: {note}");
            }
        }
        Err(err) => {
            let _ = writeln!(s, "time-optimal: not found ({err})");
        }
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
    let answer = answer_for(&arm, &e, &opts);
    let analysis = match (a.optimal, answer.best()) {
        (true, Some(best)) if best.times.t_final > 0.0 => {
            let oopts = crate::optimal::OptimumOptions {
                tol,
                ..Default::default()
            };
            Some(
                crate::optimal::analyse(&arm, &e, best, &oopts).map_err(|err| CliError {
                    code: EXIT_NO_SOLUTION,
                    message: format!("maximum-principle analysis failed: {err}"),
                })?,
            )
        }
        _ => None,
    };
    if a.json {
        let mut v = io::answer_json(&answer, scale);
        if let Some(an) = &analysis {
            io::add_analysis(&mut v, an, scale);
        }
        println!("{}", serde_json::to_string_pretty(&v).expect("JSON"));
    } else {
        print!("{}", describe(&answer, &arm, &e, scale));
        if let (Some(an), Some(best)) = (&analysis, answer.best()) {
            print!("{}", describe_analysis(an, best.times.t_final, scale));
        }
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
        Some(Command::Solve(a)) => run_solve(a),
        Some(Command::Boundary(a)) => run_boundary(a),
        Some(Command::Sweep(a)) => run_sweep(a),
        Some(Command::Trajectory(a)) => run_trajectory(a),
        Some(Command::Arm(a)) => run_arm(a),
        None => run_map(&cli.map),
    }
}

fn check_extent(extent: f64) -> Result<(), CliError> {
    if extent.is_finite() && extent > 0.0 {
        Ok(())
    } else {
        Err(CliError::usage(format!(
            "--extent = {extent}: must be finite and positive"
        )))
    }
}

fn check_grid(grid: &GridArgs) -> Result<(), CliError> {
    if !(2..=2001).contains(&grid.grid) {
        return Err(CliError::usage(format!(
            "--grid = {}: must be between 2 and 2001",
            grid.grid
        )));
    }
    check_extent(grid.extent)
}

/// An output file must be in an existing folder.
fn check_output(flag: &str, path: &Path) -> Result<(), CliError> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(CliError::usage(format!(
            "{flag} {}: the folder {} does not exist",
            path.display(),
            dir.display()
        )));
    }
    if path.is_dir() {
        return Err(CliError::usage(format!(
            "{flag} {}: is a folder, not a file",
            path.display()
        )));
    }
    // Probe: can a file be created in that folder?
    let probe = dir.join(format!(".regionmap-probe-{}", std::process::id()));
    match std::fs::File::create(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(CliError::usage(format!(
            "{flag} {}: cannot write in {}: {e}",
            path.display(),
            dir.display()
        ))),
    }
}

fn check_start(start: [f64; 2], extent: f64) -> Result<(), CliError> {
    if start[0].abs() < extent && start[1].abs() < extent {
        Ok(())
    } else {
        Err(CliError::usage(format!(
            "--from {},{}: must lie strictly inside the box [−{extent}, {extent}]² (--extent)",
            start[0], start[1]
        )))
    }
}

fn write(flag: &str, path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    io::write_atomic(path, bytes)
        .map_err(|e| CliError::usage(format!("{flag} {}: cannot write: {e}", path.display())))
}

/// The grid CSV, streamed to its file atomically.
fn write_grid(flag: &str, path: &Path, sweep: &Sweep) -> Result<(), CliError> {
    io::write_atomic_with(path, |w| io::write_grid_csv(sweep, w))
        .map_err(|e| CliError::usage(format!("{flag} {}: cannot write: {e}", path.display())))
}

fn render_error(e: plot::PlotError) -> CliError {
    CliError {
        code: EXIT_NO_SOLUTION,
        message: e.to_string(),
    }
}

fn trace_options(extent: f64, tol: Tolerance) -> TraceOptions {
    TraceOptions {
        extent,
        tol,
        ..TraceOptions::default()
    }
}

fn build_map(arm: &Arm, start: [f64; 2], opts: &TraceOptions) -> Result<RegionMap, CliError> {
    RegionMap::trace(arm, start, opts).map_err(|e| CliError {
        code: EXIT_NO_SOLUTION,
        message: format!("region map: {e}"),
    })
}

fn progress_bar(len: u64, hidden: bool) -> ProgressBar {
    if hidden || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} targets ({eta} left)",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar
}

fn run_sweep_on(map: &RegionMap, grid: &GridArgs, tol: Tolerance) -> Sweep {
    let opts = SweepOptions {
        grid: grid.grid,
        solver: SolverOptions {
            tol,
            multistart: false,
            ..SolverOptions::default()
        },
        ..SweepOptions::default()
    };
    let bar = progress_bar((grid.grid * grid.grid) as u64, grid.no_progress);
    let sweep = map::sweep(map, &opts, &|| bar.inc(1));
    bar.finish_and_clear();
    sweep
}

fn summary(sweep: &Sweep) -> String {
    let mut counts: std::collections::BTreeMap<&str, usize> = std::collections::BTreeMap::new();
    for p in &sweep.points {
        *counts.entry(p.status()).or_default() += 1;
    }
    let total = sweep.points.len();
    let ok = counts.get("ok").copied().unwrap_or(0);
    let mut s = format!(
        "{}×{} grid: {ok} of {total} targets solved ({:.2} %)",
        sweep.n,
        sweep.n,
        100.0 * ok as f64 / total as f64
    );
    for (k, v) in counts.iter().filter(|(k, _)| **k != "ok") {
        s.push_str(&format!(", {k}: {v}"));
    }
    s
}

fn run_boundary(a: &BoundaryArgs) -> Result<u8, CliError> {
    let (arm, _, tol) = resolve_model(&a.model)?;
    check_extent(a.extent)?;
    check_output("--csv", &a.csv)?;
    check_start(a.model.from, a.extent)?;
    let b = boundary::trace(&arm, a.model.from, &trace_options(a.extent, tol));
    write("--csv", &a.csv, &io::boundary_csv(&b))?;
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

fn run_sweep(a: &SweepArgs) -> Result<u8, CliError> {
    let (arm, scale, tol) = resolve_model(&a.model)?;
    check_grid(&a.grid)?;
    check_output("--csv", &a.csv)?;
    let format = match &a.out {
        Some(out) => {
            check_output("--out", out)?;
            Some(
                plot::Format::from_path(out, false)
                    .map_err(|e| CliError::usage(format!("--out {e}")))?,
            )
        }
        None => None,
    };
    check_start(a.model.from, a.grid.extent)?;
    let clock = std::time::Instant::now();
    let map = build_map(&arm, a.model.from, &trace_options(a.grid.extent, tol))?;
    let mut sweep = run_sweep_on(&map, &a.grid, tol);
    if a.optimal {
        let oopts = crate::optimal::OptimumOptions {
            tol,
            ..Default::default()
        };
        let bar = progress_bar((a.grid.grid * a.grid.grid) as u64, a.grid.no_progress);
        map::analyse_sweep(&map, &mut sweep, &oopts, &|| bar.inc(1));
        bar.finish_and_clear();
    }
    if let (Some(out), Some(format)) = (&a.out, format) {
        let bytes = if a.optimal {
            plot::render(&gap_map(&map, &sweep), format)
        } else {
            plot::render(&tmap(&map, &sweep, scale), format)
        }
        .map_err(render_error)?;
        write("--out", out, &bytes)?;
        eprintln!("wrote {}", out.display());
    }
    write_grid("--csv", &a.csv, &sweep)?;
    eprintln!("{}", summary(&sweep));
    if a.optimal {
        eprintln!("{}", optimal_summary(&sweep));
    }
    eprintln!(
        "wrote {} (wall time {:.2} s)",
        a.csv.display(),
        clock.elapsed().as_secs_f64()
    );
    Ok(0)
}

/// One target, classified by Φ0(l) traced over a box just large enough for the start
/// and the target (the closed-form regions if the map cannot be built).
fn answer_for(arm: &Arm, e: &Endpoints, opts: &SolverOptions) -> Answer {
    let reach = e
        .start
        .iter()
        .chain(&e.target)
        .fold(0.0f64, |m, v| m.max(v.abs()));
    match RegionMap::trace(arm, e.start, &trace_options(1.05 * reach + 0.1, opts.tol)) {
        Ok(map) => map::solve_target(&map, e.target, SweepOptions::default().on_tol, opts),
        Err(err) => {
            eprintln!(
                "note: region map unavailable ({err}); using the closed-form regions of section 2"
            );
            solve::solve(arm, e, opts)
        }
    }
}

/// A heatmap of `values` over a sweep's grid, with the arm in the title.
fn heatmap<'a>(
    map: &'a RegionMap,
    sweep: &Sweep,
    values: Vec<Option<f64>>,
    what: &str,
    bar_label: &str,
    missing_label: &str,
) -> plot::Heatmap<'a> {
    let arm = map.boundary.arm;
    plot::Heatmap {
        n: sweep.n,
        extent: sweep.extent,
        values,
        boundary: &map.boundary,
        title: format!(
            "{what}: l = {}, I1 = {:.4}, I2 = {:.4}, M1⁰/M2⁰ = {}",
            arm.l(),
            arm.i1(),
            arm.i2(),
            arm.m1_max()
        ),
        bar_label: bar_label.into(),
        missing_label: missing_label.into(),
    }
}

/// The T of a grid point's fastest three-switch solution.
fn t_three_switch(p: &map::GridPoint) -> Option<f64> {
    Some(p.answer.as_ref()?.best()?.times.t_final)
}

/// The T-map of a sweep (seconds with a scale).
pub fn tmap<'a>(map: &'a RegionMap, sweep: &Sweep, scale: Option<Scale>) -> plot::Heatmap<'a> {
    let f = scale.map_or(1.0, |s| s.time);
    let values = sweep
        .points
        .iter()
        .map(|p| t_three_switch(p).map(|t| t * f))
        .collect();
    let bar = if scale.is_some() { "T, s" } else { "T" };
    heatmap(
        map,
        sweep,
        values,
        "T of the fastest three-switch control",
        bar,
        "no solution",
    )
}

/// The gap map of an analysed sweep.
pub fn gap_map<'a>(map: &'a RegionMap, sweep: &Sweep) -> plot::Heatmap<'a> {
    let values = sweep
        .points
        .iter()
        .map(|p| {
            let t = t_three_switch(p)?;
            if t == 0.0 {
                return Some(0.0);
            }
            p.optimal.as_ref()?.gap(t)
        })
        .collect();
    heatmap(
        map,
        sweep,
        values,
        "Gap of the three-switch control, T/T_opt − 1",
        "T/T_opt − 1",
        "no optimum",
    )
}

/// Shares of certificate outcomes, optima found, and the largest gap.
fn optimal_summary(sweep: &Sweep) -> String {
    let solved: Vec<&map::GridPoint> = sweep
        .points
        .iter()
        .filter(|p| {
            p.answer
                .as_ref()
                .and_then(|a| a.best())
                .is_some_and(|s| s.times.t_final > 0.0)
        })
        .collect();
    let n = solved.len().max(1) as f64;
    let count = |name: &str| {
        solved
            .iter()
            .filter(|p| {
                p.optimal
                    .as_ref()
                    .is_some_and(|a| a.pmp.status.name() == name)
            })
            .count()
    };
    let found: Vec<&&map::GridPoint> = solved
        .iter()
        .filter(|p| {
            p.optimal
                .as_ref()
                .and_then(|a| a.optimum.as_ref().ok())
                .is_some_and(|o| o.certificate.status.name() != "not_extremal")
        })
        .collect();
    let with_arc = found
        .iter()
        .filter(|p| {
            p.optimal
                .as_ref()
                .and_then(|a| a.optimum.as_ref().ok())
                .is_some_and(|o| o.singular.is_some())
        })
        .count();
    let mut worst: Option<(f64, [f64; 2])> = None;
    for p in &solved {
        let t = p
            .answer
            .as_ref()
            .and_then(|a| a.best())
            .map(|s| s.times.t_final)
            .unwrap_or(0.0);
        if let Some(g) = p.optimal.as_ref().and_then(|a| a.gap(t)) {
            if worst.is_none_or(|(w, _)| g > w) {
                worst = Some((g, p.phi));
            }
        }
    }
    let (e, ne, sg) = (count("extremal"), count("not_extremal"), count("singular"));
    let short: Vec<f64> = solved
        .iter()
        .filter_map(|p| p.optimal.as_ref().and_then(|a| a.optimum.as_ref().ok()))
        .filter(|o| o.certificate.status.name() == "not_extremal")
        .map(|o| o.certificate.max_violation)
        .collect();
    let short_note = if short.is_empty() {
        String::new()
    } else {
        format!(
            "; search ended short of an extremal at {} (largest remaining violation {:.1e}, median {:.1e})",
            short.len(),
            short.iter().fold(0.0f64, |m, v| m.max(*v)),
            {
                let mut v = short.clone();
                v.sort_by(f64::total_cmp);
                v[v.len() / 2]
            }
        )
    };
    format!(
        "maximum principle on {} solved targets: three-switch control extremal {e} ({:.1} %), not extremal {ne} ({:.1} %), singular {sg} ({:.1} %); certified optimum found {} ({:.1} %; {with_arc} of them with a singular arc){short_note}; largest gap {}",
        solved.len(),
        100.0 * e as f64 / n,
        100.0 * ne as f64 / n,
        100.0 * sg as f64 / n,
        found.len(),
        100.0 * found.len() as f64 / n,
        worst
            .map(|(g, p)| format!("{:.2} % at ({:.4}, {:.4})", 100.0 * g, p[0], p[1]))
            .unwrap_or_else(|| "none".into())
    )
}

/// The best three-switch solution for one target.
fn solve_one(
    model: &ModelArgs,
    target: [f64; 2],
) -> Result<
    (
        Arm,
        Option<Scale>,
        Tolerance,
        solve::ModeSolution,
        Endpoints,
    ),
    CliError,
> {
    let (arm, scale, tol) = resolve_model(model)?;
    let e = Endpoints {
        start: model.from,
        target,
    };
    e.validate().map_err(model_error)?;
    let opts = SolverOptions {
        tol,
        ..SolverOptions::default()
    };
    let answer = answer_for(&arm, &e, &opts);
    let best = answer.best().cloned().ok_or_else(|| CliError {
        code: EXIT_NO_SOLUTION,
        message: format!(
            "no three-switch mode converged for target ({}, {}); `regionmap solve` lists the reasons",
            target[0], target[1]
        ),
    })?;
    Ok((arm, scale, tol, best, e))
}

/// Samples in absolute angles (the solver works in the rotated frame of (1.6)).
fn absolute(
    mut samples: Vec<crate::integrate::Sample>,
    start: [f64; 2],
) -> Vec<crate::integrate::Sample> {
    for s in &mut samples {
        s.x[0] += start[0];
        s.x[2] += start[0];
    }
    samples
}

fn instants(best: &solve::ModeSolution) -> Vec<(String, f64)> {
    let t = best.times;
    let (once, twice) = match best.mode.kind {
        OneSwitch::M1 => ("M1", "M2"),
        OneSwitch::M2 => ("M2", "M1"),
    };
    vec![
        (format!("t1 ({once})"), t.t1),
        (format!("t2 ({twice})"), t.t2),
        (format!("t3 ({twice})"), t.t3),
    ]
}

fn check_dt(dt: f64) -> Result<(), CliError> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(CliError::usage(format!(
            "--dt = {dt}: must be finite and positive"
        )))
    }
}

fn run_trajectory(a: &TrajectoryArgs) -> Result<u8, CliError> {
    let format = plot::Format::from_path(&a.out, false)
        .map_err(|e| CliError::usage(format!("--out {e}")))?;
    check_output("--out", &a.out)?;
    if let Some(csv) = &a.csv {
        check_output("--csv", csv)?;
    }
    check_dt(a.dt)?;
    let (arm, scale, tol, best, e) = solve_one(&a.model, a.target)?;
    let u = best
        .mode
        .relay(&arm, best.times)
        .expect("solved times are feasible");
    let t_unit = scale.map_or(1.0, |s| s.time);
    let dt = a.dt / t_unit;
    if best.times.t_final / dt > 1e7 {
        return Err(CliError::usage(format!(
            "--dt = {}: more than 10⁷ samples",
            a.dt
        )));
    }
    let sim = |step: f64| {
        crate::integrate::samples(&arm, e.x0(), &u, step, tol)
            .map(|s| absolute(s, e.start))
            .map_err(|err| CliError {
                code: EXIT_NO_SOLUTION,
                message: format!("simulation failed: {err}"),
            })
    };
    let dense = sim(best.times.t_final / 600.0)?;
    let units = match scale {
        Some(s) => plot::Units {
            time: s.time,
            torque: s.torque,
            si: true,
        },
        None => plot::Units::DIMENSIONLESS,
    };
    let fig = plot::Fig3 {
        samples: &dense,
        control: &u,
        instants: instants(&best),
        title: format!(
            "Target ({}, {}): mode {}, T = {:.6}{}  (l = {}, M1⁰/M2⁰ = {})",
            a.target[0],
            a.target[1],
            best.mode,
            best.times.t_final * t_unit,
            if scale.is_some() { " s" } else { "" },
            arm.l(),
            arm.m1_max()
        ),
        units,
    };
    let bytes = plot::render(&fig, format).map_err(render_error)?;
    if let Some(csv) = &a.csv {
        let rows = sim(dt)?;
        write(
            "--csv",
            csv,
            &io::trajectory_csv(&rows, units.time, units.torque),
        )?;
        eprintln!("wrote {}", csv.display());
    }
    write("--out", &a.out, &bytes)?;
    eprintln!("wrote {}", a.out.display());
    Ok(0)
}

fn run_arm(a: &ArmArgs) -> Result<u8, CliError> {
    let format =
        plot::Format::from_path(&a.out, true).map_err(|e| CliError::usage(format!("--out {e}")))?;
    check_output("--out", &a.out)?;
    if !(2..=100).contains(&a.instants) {
        return Err(CliError::usage(format!(
            "--instants = {}: must be between 2 and 100",
            a.instants
        )));
    }
    if !(a.l2.is_finite() && a.l2 > 0.0) {
        return Err(CliError::usage(format!(
            "--l2 = {}: must be finite and positive",
            a.l2
        )));
    }
    let (arm, scale, tol, best, e) = solve_one(&a.model, a.target)?;
    let u = best
        .mode
        .relay(&arm, best.times)
        .expect("solved times are feasible");
    let frames = 60usize;
    let samples = crate::integrate::samples(
        &arm,
        e.x0(),
        &u,
        best.times.t_final / (frames - 1) as f64,
        tol,
    )
    .map(|s| absolute(s, e.start))
    .map_err(|err| CliError {
        code: EXIT_NO_SOLUTION,
        message: format!("simulation failed: {err}"),
    })?;
    let (len, unit) = match (&a.model.params, scale) {
        (Some(path), Some(_)) => (
            io::read_params(path)
                .map(|si| si.link1_length)
                .unwrap_or(1.0),
            "m",
        ),
        _ => (1.0, "L1"),
    };
    let geometry = plot::Geometry {
        link1: len,
        link2: a.l2 * len,
        com: arm.l() * len,
        unit,
    };
    let title = format!(
        "Target ({}, {}): mode {}, T = {:.4}  (l = {}, L2/L1 = {})",
        a.target[0],
        a.target[1],
        best.mode,
        best.times.t_final,
        arm.l(),
        a.l2
    );
    let fig = plot::ArmFigure {
        samples: &samples,
        geometry,
        instants: a.instants,
        title,
        frame: None,
    };
    let bytes = match format {
        plot::Format::Gif => {
            let frames: Vec<plot::ArmFigure> = (0..samples.len())
                .map(|k| plot::ArmFigure {
                    frame: Some(k),
                    ..fig.clone()
                })
                .collect();
            plot::animate(&frames, 80).map_err(render_error)?
        }
        _ => plot::render(&fig, format).map_err(render_error)?,
    };
    write("--out", &a.out, &bytes)?;
    eprintln!("wrote {}", a.out.display());
    Ok(0)
}

/// `FIG.svg` → `FIG.csv` and `FIG-boundary.csv`.
fn beside(out: &Path, suffix: &str) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    out.with_file_name(format!("{stem}{suffix}"))
}

fn run_map(a: &MapArgs) -> Result<u8, CliError> {
    let clock = std::time::Instant::now();
    let out = a.out.clone().expect("required by clap");
    let format =
        plot::Format::from_path(&out, false).map_err(|e| CliError::usage(format!("--out {e}")))?;
    let (arm, _, tol) = resolve_model(&a.model)?;
    check_grid(&a.grid)?;
    let csv_path = a.csv.clone().unwrap_or_else(|| beside(&out, ".csv"));
    let bcsv_path = a
        .boundary_csv
        .clone()
        .unwrap_or_else(|| beside(&out, "-boundary.csv"));
    check_output("--out", &out)?;
    check_output("--csv", &csv_path)?;
    check_output("--boundary-csv", &bcsv_path)?;
    check_start(a.model.from, a.grid.extent)?;
    let topts = trace_options(a.grid.extent, tol);
    let linear_arm = arm.with_l(0.0).expect("l = 0 keeps the arm valid");
    let (map, linear) = rayon::join(
        || build_map(&arm, a.model.from, &topts),
        || (arm.l() > 0.0).then(|| build_map(&linear_arm, a.model.from, &topts)),
    );
    let map = map?;
    let linear = linear.transpose()?;
    let sweep = run_sweep_on(&map, &a.grid, tol);
    let fig = plot::Fig2 {
        map: &map,
        linear: linear.as_ref(),
        sweep: Some(&sweep),
    };
    let bytes = plot::render(&fig, format).map_err(render_error)?;
    write_grid("--csv", &csv_path, &sweep)?;
    write(
        "--boundary-csv",
        &bcsv_path,
        &io::boundary_csv(&map.boundary),
    )?;
    write("--out", &out, &bytes)?;
    eprintln!("{}", summary(&sweep));
    for br in &map.boundary.branches {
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
