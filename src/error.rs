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

/// Checks both tolerances of an integration tolerance against `1e-14 ≤ tol ≤ 1e-6`.
pub(crate) fn tolerance_in_range(
    param: &'static str,
    tol: crate::integrate::Tolerance,
) -> Result<(), OptionError> {
    let rule = "must be between 1e-14 and 1e-6";
    in_range(param, tol.rtol.min(tol.atol), 1e-14, 1e-6, rule)?;
    in_range(param, tol.rtol.max(tol.atol), 1e-14, 1e-6, rule)
}
