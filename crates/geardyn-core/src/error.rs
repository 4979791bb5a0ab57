//! One error type for the whole core; the bindings turn it into a Python exception whose
//! message is `Display` of this value.

use std::fmt;

/// What went wrong, with enough context to act on it.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// A parameter outside its allowed range: names the field, its value and the range.
    InvalidInput { field: String, message: String },
    /// The integrator could not continue: where (time) and in which state.
    Integration { message: String, time: f64, state: Vec<f64> },
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        Error::InvalidInput { field: field.into(), message: message.into() }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::InvalidInput { field, message } => write!(f, "invalid {field}: {message}"),
            Error::Integration { message, time, state } => {
                write!(f, "integration failed at t = {time:.12e}: {message}; state = [")?;
                for (i, v) in state.iter().enumerate() {
                    if i > 0 {
                        write!(f, ", ")?;
                    }
                    write!(f, "{v:.6e}")?;
                }
                write!(f, "]")
            }
        }
    }
}

impl std::error::Error for Error {}

/// Refuse a non-finite value, naming the field.
pub fn require_finite(field: &str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::invalid(field, format!("must be a finite number, got {value}")))
    }
}

/// Refuse a value that is not finite and strictly positive.
pub fn require_positive(field: &str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(Error::invalid(field, format!("must be finite and > 0, got {value}")))
    }
}

/// Refuse a value that is not finite and ≥ 0.
pub fn require_nonnegative(field: &str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(Error::invalid(field, format!("must be finite and ≥ 0, got {value}")))
    }
}
