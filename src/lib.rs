//! # regionmap
//!
//! Minimum-time, rest-to-rest relay (bang-bang) controls for a planar two-link
//! manipulator with arbitrary geometry and inertia, after *Time-suboptimal control of a
//! two-link manipulator motion* (equation numbers below are the paper's), with the
//! corrections listed in the README's Errata. "NOTES" in these docs is `docs/NOTES.md`, the
//! verified notes on the paper the project started from (what they establish is summarised
//! in the README, "What regionmap relies on").
//!
//! **The pipeline in one paragraph.** A [`pipeline::Problem`] (an arm, a start, options;
//! validated when built) answers every question: [`pipeline::Problem::solve`] gives the
//! three-switch answer for one target (its region by the traced Φ0(l), the fastest mode,
//! its switching times, every mode tried), [`pipeline::Problem::solve_optimal`] adds the
//! maximum-principle certificate and the true optimum, [`pipeline::Problem::region_map`]
//! traces Φ0(l) and the regions, and [`pipeline::Problem::sweep`] solves the grid behind
//! Fig. 2; [`plot`] draws the figures and [`io`] writes JSON and CSV. A grid node's answer
//! depends only on its chain of parents on the lattice, so `solve` gives exactly what the
//! sweep gives at a grid point.
//!
//! Modules, in pipeline order: [`numerics`] (small matrices, root finding, Newton steps),
//! [`model`] (parameters, validation, scaling, the dynamics (1.1) generic over the number
//! type), [`control`] (relay controls as data), [`integrate`] (DOP853, arcs, events,
//! variational equations, the verification policy), [`linear`] (section 2), [`modes`]
//! ((3.1), (3.3), regions), [`three_switch`] (system (3.2) and the seeding strategy),
//! [`boundary`] (Φ0(l), section 3.1), [`region`] (polygons, classification), [`sweep`]
//! (lattice, continuation tree, grid), [`optimal`] (certificate, optimum, singular arcs),
//! [`pipeline`], [`plot`], [`io`], [`study`] (parameter studies in shards), [`status`]
//! (typed statuses), and, with the default
//! feature `cli`, the command line.
//!
//! ```
//! use regionmap::pipeline::Problem;
//! // The paper's example (4.2)–(4.4).
//! let answer = Problem::builder().build().unwrap().solve([1.0, 2.0]).unwrap();
//! let best = answer.answer.best().expect("converged");
//! assert!((best.times.t_final - 2.146970).abs() < 1e-6);
//! ```

#![warn(missing_docs)]

pub mod boundary;
#[cfg(feature = "cli")]
pub mod cli;
pub mod control;
pub mod error;
pub mod integrate;
pub mod io;
pub mod linear;
pub mod model;
pub mod modes;
pub mod numerics;
pub mod optimal;
pub mod pipeline;
pub mod plot;
pub mod progress;
pub mod region;
pub mod status;
pub mod study;
pub mod sweep;
pub mod three_switch;

/// The README's Rust examples, compiled and run as doc-tests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
