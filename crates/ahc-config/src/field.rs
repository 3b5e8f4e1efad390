//! The error every `TryFrom<raw::…>` of this crate returns: a key and a reason, as data. The loader
//! that read the file adds its path ([`FieldError::in_file`]).

use crate::ConfigError;
use std::path::Path;

/// A value refused: its key, dotted and relative to the file (`outer.td_r`, `heave.period_s`), and
/// why.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{key}: {reason}")]
pub struct FieldError {
    pub key: String,
    pub reason: String,
}

impl FieldError {
    pub fn new(key: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            reason: reason.into(),
        }
    }

    /// The same error one table down: `period_s` under `heave` is `heave.period_s`.
    pub fn under(self, table: &str) -> Self {
        Self {
            key: format!("{table}.{}", self.key),
            reason: self.reason,
        }
    }

    /// As the error of `file`.
    pub fn in_file(self, file: &Path) -> ConfigError {
        ConfigError::Invalid {
            file: file.to_path_buf(),
            key: self.key,
            reason: self.reason,
        }
    }
}

impl From<ahc_plant::PlantError> for FieldError {
    fn from(e: ahc_plant::PlantError) -> Self {
        Self::new(e.field(), e.reason())
    }
}

impl From<ahc_control::ControlError> for FieldError {
    fn from(e: ahc_control::ControlError) -> Self {
        Self::new(e.key(), e.reason())
    }
}

impl From<ahc_heave::HeaveError> for FieldError {
    fn from(e: ahc_heave::HeaveError) -> Self {
        Self::new(e.field(), e.reason())
    }
}

/// `v` if it is finite and > 0.
pub(crate) fn positive(key: &str, v: f64) -> Result<f64, FieldError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(FieldError::new(
            key,
            format!("must be a finite number > 0 (got {v})"),
        ))
    }
}

/// `v` if it is finite and >= 0.
pub(crate) fn non_negative(key: &str, v: f64) -> Result<f64, FieldError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(FieldError::new(
            key,
            format!("must be a finite number >= 0 (got {v})"),
        ))
    }
}
