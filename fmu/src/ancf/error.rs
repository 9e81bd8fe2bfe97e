//! The one error type of the ANCF net model: every refusal names the variable and the reason.

use std::fmt;

/// Why a net-model operation failed.
#[derive(Clone, Debug, PartialEq)]
pub enum AncfError {
    /// A parameter or input is out of its domain.
    InvalidParameter {
        /// The variable's name as the user knows it.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// A computed quantity became NaN or infinite.
    NonFinite {
        /// What was being computed.
        what: &'static str,
    },
    /// The sparse factorisation failed (LLT and the LU fallback).
    Factorization {
        /// The factoriser's message.
        reason: String,
    },
    /// Newton's method did not converge.
    NewtonFailed {
        /// Iterations performed.
        iterations: usize,
        /// Infinity norm of the last residual (N, or the system's force unit).
        residual: f64,
        /// Infinity norm of the last increment.
        increment: f64,
        /// Why it stopped.
        reason: &'static str,
    },
}

impl AncfError {
    /// Shorthand for [`AncfError::InvalidParameter`].
    pub fn invalid(name: &'static str, reason: impl Into<String>) -> Self {
        Self::InvalidParameter {
            name,
            reason: reason.into(),
        }
    }
}

impl fmt::Display for AncfError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidParameter { name, reason } => write!(f, "invalid `{name}`: {reason}"),
            Self::NonFinite { what } => write!(f, "non-finite value in {what}"),
            Self::Factorization { reason } => write!(f, "sparse factorisation failed: {reason}"),
            Self::NewtonFailed {
                iterations,
                residual,
                increment,
                reason,
            } => write!(
                f,
                "Newton failed after {iterations} iterations ({reason}): residual {residual:e}, increment {increment:e}"
            ),
        }
    }
}

impl std::error::Error for AncfError {}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, AncfError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(AncfError::invalid(
            name,
            format!("must be finite and > 0, got {value}"),
        ))
    }
}

/// Checks that `value` is finite and >= 0.
pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64, AncfError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(AncfError::invalid(
            name,
            format!("must be finite and >= 0, got {value}"),
        ))
    }
}
