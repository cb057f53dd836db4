//! Errors of the simulation crate.

use thiserror::Error;

/// Result alias for this crate.
pub type SimResult<T> = Result<T, SimError>;

/// Everything that can go wrong in the simulation and the samplers.
///
/// Each variant names the offending argument, so that the Python bindings can turn it into
/// an exception that tells the user what to fix.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// An array has the wrong length or shape.
    #[error("{what}: expected shape {expected}, got {got}")]
    Shape {
        /// The argument.
        what: String,
        /// The expected shape, in words.
        expected: String,
        /// The shape that was passed.
        got: String,
    },
    /// A value is NaN or infinite.
    #[error("{what} contains a non-finite value (NaN or infinity) at index {index}")]
    NonFinite {
        /// The argument.
        what: String,
        /// Flat index of the first bad value.
        index: usize,
    },
    /// A value is outside its allowed range.
    #[error("{what} must be {requirement}, got {got}")]
    OutOfRange {
        /// The argument.
        what: String,
        /// The allowed range, in words.
        requirement: String,
        /// The value that was passed.
        got: String,
    },
    /// A task name that is not known.
    #[error("unknown task {name:?}; known tasks: {known}")]
    UnknownTask {
        /// The name that was passed.
        name: String,
        /// The known names, comma-separated.
        known: String,
    },
    /// Rejection sampling gave up (the free space is too small or empty).
    #[error("sampling failed: {0}")]
    SamplingFailed(String),
    /// A scene that cannot be simulated (an agent inside an obstacle, say).
    #[error("invalid scene: {0}")]
    InvalidScene(String),
}

impl SimError {
    /// A [`SimError::Shape`] with the shapes given as text.
    pub fn shape(what: &str, expected: impl ToString, got: impl ToString) -> Self {
        SimError::Shape {
            what: what.to_string(),
            expected: expected.to_string(),
            got: got.to_string(),
        }
    }

    /// A [`SimError::OutOfRange`].
    pub fn out_of_range(what: &str, requirement: &str, got: impl ToString) -> Self {
        SimError::OutOfRange {
            what: what.to_string(),
            requirement: requirement.to_string(),
            got: got.to_string(),
        }
    }
}

/// Checks that every value is finite, naming the argument otherwise.
pub fn check_finite(what: &str, values: &[f32]) -> SimResult<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(SimError::NonFinite {
            what: what.to_string(),
            index,
        }),
        None => Ok(()),
    }
}
