//! The error value every fallible controller function returns: it names the variable and the
//! reason, so the FMI binding can log it verbatim and answer fmi2Error.

use std::fmt;

/// Why the controller refused an input, a parameter or a step.
#[derive(Clone, Debug, PartialEq)]
pub enum ControlError {
    /// A value is NaN or infinite.
    NonFinite {
        /// The variable's name (as in the FMU).
        name: &'static str,
    },
    /// A quaternion input is too far from unit norm to be an attitude.
    NotUnitQuaternion {
        /// The variable's name.
        name: &'static str,
        /// Its norm.
        norm: f64,
    },
    /// A parameter is outside its admissible range.
    OutOfRange {
        /// The parameter's name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The admissible range, in words (e.g. "(0, inf)").
        range: &'static str,
    },
    /// A combination of parameters or arguments is inconsistent.
    Invalid {
        /// The variable's name.
        name: &'static str,
        /// Why.
        reason: String,
    },
}

impl fmt::Display for ControlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ControlError::NonFinite { name } => write!(f, "{name}: value is not finite"),
            ControlError::NotUnitQuaternion { name, norm } => {
                write!(f, "{name}: quaternion norm {norm} is not close to 1")
            }
            ControlError::OutOfRange { name, value, range } => {
                write!(
                    f,
                    "{name}: value {value} is outside the admissible range {range}"
                )
            }
            ControlError::Invalid { name, reason } => write!(f, "{name}: {reason}"),
        }
    }
}

impl std::error::Error for ControlError {}

/// Checks that every element of `values` is finite.
pub fn check_finite(name: &'static str, values: &[f64]) -> Result<(), ControlError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(ControlError::NonFinite { name })
    }
}
