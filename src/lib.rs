//! # regionmap
//!
//! Minimum-time, rest-to-rest relay (bang-bang) controls for a planar two-link
//! manipulator with arbitrary geometry and inertia, after *Time-suboptimal control of a
//! two-link manipulator motion* (equation numbers below are the paper's), with the
//! corrections of `NOTES.md`.
//!
//! The pipeline, one module per step:
//!
//! - [`model`]: parameters (dimensionless and SI), validation, scaling, dynamics (1.1);
//! - [`control`]: relay controls as data; [`integrate`]: arc-by-arc integration, events,
//!   variational equations;
//! - [`linear`]: the closed form of section 2; [`modes`]: the families (3.1), (3.3);
//! - [`solve`]: the switching-time solver for one target;
//! - [`io`]: params files and JSON; [`cli`]: the command line.
//!
//! ```
//! use regionmap::{model::{Arm, Endpoints}, solve};
//! // The paper's example (4.2)–(4.4).
//! let answer = solve::solve(&Arm::paper(), &Endpoints::from_origin([1.0, 2.0]), &Default::default());
//! let best = answer.best().expect("converged");
//! assert!((best.times.t_final - 2.146970).abs() < 1e-6);
//! ```

#![warn(missing_docs)]

pub mod boundary;
pub mod cli;
pub mod control;
pub mod integrate;
pub mod io;
pub mod linear;
pub mod map;
pub mod model;
pub mod modes;
pub mod optimal;
pub mod plot;
pub mod solve;

/// The README's Rust examples, compiled and run as doc-tests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
