//! The error shared by the `vehicle:` and `sonar:` parameter sections.

use thiserror::Error;

/// A vehicle or sonar parameter out of its range. Displays as `section.key: problem`,
/// e.g. `vehicle.max_speed: must be positive and finite, got -1`.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{section}.{key}: {problem}")]
pub struct SimParamError {
    /// `"vehicle"` or `"sonar"`.
    pub section: &'static str,
    /// The parameter's name as written in a scenario file.
    pub key: &'static str,
    /// What is wrong with it.
    pub problem: String,
}

pub(crate) struct Checker {
    pub section: &'static str,
}

impl Checker {
    pub fn err(&self, key: &'static str, problem: impl Into<String>) -> SimParamError {
        SimParamError {
            section: self.section,
            key,
            problem: problem.into(),
        }
    }
    /// `v` finite and `> 0`.
    pub fn positive(&self, key: &'static str, v: f64) -> Result<(), SimParamError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(self.err(key, format!("must be positive and finite, got {v}")))
        }
    }
    /// `v` finite and `>= 0`.
    pub fn non_negative(&self, key: &'static str, v: f64) -> Result<(), SimParamError> {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(self.err(key, format!("must be finite and not negative, got {v}")))
        }
    }
    /// `v` finite and in `[lo, hi]`.
    pub fn within(&self, key: &'static str, v: f64, lo: f64, hi: f64) -> Result<(), SimParamError> {
        if v.is_finite() && v >= lo && v <= hi {
            Ok(())
        } else {
            Err(self.err(key, format!("must be in [{lo}, {hi}], got {v}")))
        }
    }
}
