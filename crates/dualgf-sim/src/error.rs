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
    /// The work was interrupted (Ctrl-C; [`crate::interrupt`]).
    #[error("interrupted")]
    Interrupted,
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

/// Checks that every `(name, value)` is finite and `> 0`, naming the first that is not.
pub fn check_positive(values: &[(&str, f32)]) -> SimResult<()> {
    check_each(values, "finite and > 0", |v| v.is_finite() && v > 0.0)
}

/// Checks that every `(name, value)` is finite and `>= 0`, naming the first that is not.
pub fn check_non_negative(values: &[(&str, f32)]) -> SimResult<()> {
    check_each(values, "finite and >= 0", |v| v.is_finite() && v >= 0.0)
}

/// Checks that every `(name, count)` is at least 1, naming the first that is not.
pub fn check_at_least_one(values: &[(&str, usize)]) -> SimResult<()> {
    check_each(values, ">= 1", |v| v >= 1)
}

/// The first `(name, value)` for which `ok` fails, as a [`SimError::OutOfRange`] saying
/// `requirement`.
fn check_each<T: Copy + std::fmt::Display>(
    values: &[(&str, T)],
    requirement: &str,
    ok: impl Fn(T) -> bool,
) -> SimResult<()> {
    match values.iter().find(|(_, v)| !ok(*v)) {
        Some((name, value)) => Err(SimError::out_of_range(name, requirement, *value)),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_checks_name_the_first_bad_value() {
        assert_eq!(check_positive(&[("a", 1.0), ("b", 0.5)]), Ok(()));
        let err = check_positive(&[("a", 1.0), ("b", 0.0), ("c", -1.0)]).unwrap_err();
        assert_eq!(err.to_string(), "b must be finite and > 0, got 0");
        let err = check_non_negative(&[("a", 0.0), ("b", f32::NAN)]).unwrap_err();
        assert_eq!(err.to_string(), "b must be finite and >= 0, got NaN");
        assert_eq!(check_at_least_one(&[("n", 1), ("m", 7)]), Ok(()));
        let err = check_at_least_one(&[("n", 1), ("m", 0)]).unwrap_err();
        assert_eq!(err.to_string(), "m must be >= 1, got 0");
    }
}
