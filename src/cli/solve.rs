//! `regionmap solve`: one target.

use clap::Args;

use super::args::{GridArgs, ModelArgs, SearchArgs, answer, number, parse_pair, problem_with};
use super::text::{describe, describe_analysis};
use super::{CliError, EXIT_NO_SOLUTION};
use crate::io;

/// `regionmap solve`.
#[derive(Debug, Args)]
pub struct SolveArgs {
    /// Target configuration φ1ᵀ,φ2ᵀ in radians (at rest), within 4π of the start.
    #[arg(long, value_name = "PHI1,PHI2", value_parser = parse_pair, allow_hyphen_values = true)]
    pub target: [f64; 2],
    /// The arm and the start.
    #[command(flatten)]
    pub model: ModelArgs,
    /// The lattice the target is continued along (that of the map with these options).
    #[command(flatten)]
    pub grid: GridArgs,
    /// Iteration limit of each Levenberg–Marquardt run, 0 to 1000 (0 disables solving).
    #[arg(value_parser = number::<usize>, long, default_value_t = 60)]
    pub max_iter: usize,
    /// Also certify the answer with the maximum principle and search the fastest control
    /// (any number of switchings, singular arcs) by continuation from the start along the
    /// lattice: from the parent's optima and from the three-switch solutions of all eight
    /// modes (see --starts); the optimum found carries its own first- and second-order
    /// verdicts.
    #[arg(long)]
    pub optimal: bool,
    /// The optimum search.
    #[command(flatten)]
    pub search: SearchArgs,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `solve`.
pub fn run(a: &SolveArgs) -> Result<u8, CliError> {
    let p = problem_with(&a.model, &a.grid, a.max_iter, a.search)?;
    if a.max_iter > 1000 {
        return Err(CliError::usage(format!(
            "--max-iter = {}: must be at most 1000",
            a.max_iter
        )));
    }
    a.search.check(a.optimal)?;
    let t = answer(&p, a.target, a.optimal)?;
    if a.json {
        let v = io::answer_json(&p, &t);
        println!("{}", serde_json::to_string_pretty(&v).expect("JSON"));
    } else {
        print!("{}", describe(&t, p.arm(), p.scale()));
        if let Some(an) = &t.analysis {
            let t3 = t.answer.best().map(|b| b.times.t_final);
            print!("{}", describe_analysis(an, t3, p.scale()));
        }
    }
    // With --optimal, an optimum found answers the question even without a three-switch
    // solution.
    let optimum = t.analysis.as_ref().is_some_and(|a| a.optimum.is_ok());
    Ok(if t.answer.best.is_some() || optimum {
        0
    } else {
        EXIT_NO_SOLUTION
    })
}
