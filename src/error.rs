//! The error every validated option struct returns: the option, its value and the rule.

use thiserror::Error;

/// An option out of its range, named in library terms (`tol`, `grid`, `extent`, …).
#[derive(Debug, Clone, PartialEq, Error)]
#[error("option `{param}` = {value}: {rule}")]
pub struct OptionError {
    /// The option's name (the field of the options struct).
    pub param: &'static str,
    /// Its value, printed.
    pub value: String,
    /// The rule it broke.
    pub rule: &'static str,
}

impl OptionError {
    /// An error for `param` with `value` breaking `rule`.
    pub fn new(param: &'static str, value: impl std::fmt::Display, rule: &'static str) -> Self {
        Self {
            param,
            value: value.to_string(),
            rule,
        }
    }
}

/// Checks `lo ≤ v ≤ hi` for a finite `v`.
pub(crate) fn in_range(
    param: &'static str,
    v: f64,
    lo: f64,
    hi: f64,
    rule: &'static str,
) -> Result<(), OptionError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(OptionError::new(param, format!("{v:?}"), rule))
    }
}

/// Checks `lo ≤ v ≤ hi` for an integer.
pub(crate) fn count_in_range(
    param: &'static str,
    v: usize,
    lo: usize,
    hi: usize,
    rule: &'static str,
) -> Result<(), OptionError> {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(OptionError::new(param, v, rule))
    }
}

/// Checks a bound on `max |(3.2)|` (`residual_tol` of the solver, the certificate and the
/// optimum search) against `1e-13 ≤ v ≤ 1e-3`.
pub(crate) fn residual_tol_in_range(v: f64) -> Result<(), OptionError> {
    in_range(
        "residual_tol",
        v,
        1e-13,
        1e-3,
        "must be between 1e-13 and 1e-3",
    )
}

/// Checks both tolerances of an integration tolerance against `1e-14 ≤ tol ≤ 1e-6`.
pub(crate) fn tolerance_in_range(
    param: &'static str,
    tol: crate::integrate::Tolerance,
) -> Result<(), OptionError> {
    let rule = "must be between 1e-14 and 1e-6";
    in_range(param, tol.rtol.min(tol.atol), 1e-14, 1e-6, rule)?;
    in_range(param, tol.rtol.max(tol.atol), 1e-14, 1e-6, rule)
}

#[cfg(test)]
mod tests {
    use crate::optimal::{CertifyOptions, OptimumOptions};
    use crate::three_switch::SolverOptions;

    /// The one rule for `residual_tol`, whichever options carry it: the bounds hold, just
    /// outside them (and NaN) the error names the option and the rule.
    #[test]
    fn every_residual_tol_obeys_one_rule() {
        let checks: [fn(f64) -> Result<(), super::OptionError>; 3] = [
            |v| {
                SolverOptions {
                    residual_tol: v,
                    ..SolverOptions::default()
                }
                .validate()
            },
            |v| {
                CertifyOptions {
                    residual_tol: v,
                    ..CertifyOptions::default()
                }
                .validate()
            },
            |v| {
                OptimumOptions {
                    residual_tol: v,
                    ..OptimumOptions::default()
                }
                .validate()
            },
        ];
        for check in checks {
            assert!(check(1e-13).is_ok() && check(1e-3).is_ok());
            for bad in [0.99e-13, 1.01e-3, f64::NAN] {
                let err = check(bad).unwrap_err();
                assert_eq!(err.param, "residual_tol");
                assert_eq!(err.rule, "must be between 1e-13 and 1e-3");
            }
        }
    }
}
