//! Errors of the planner loop.

use dualgf_sim::SimError;
use thiserror::Error;

/// What can stop a rollout. `E` is the field implementation's own error, kept unchanged.
#[derive(Debug, Error)]
pub enum PlanError<E> {
    /// A field evaluation failed (for Python fields: the exception the callback raised).
    #[error("evaluating the {which} raised an error")]
    Field {
        /// `"target"` or `"support"` (or `"fields"` when both are evaluated together).
        which: &'static str,
        /// The implementation's error.
        source: E,
    },
    /// A field returned a value the planner cannot use.
    #[error("the {which} field returned {problem}")]
    BadFieldOutput {
        /// `"target"` or `"support"`.
        which: &'static str,
        /// What was wrong, with the first offending position.
        problem: String,
    },
    /// The simulation refused an input.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A planner setting is out of range.
    #[error("{0}")]
    Config(String),
}
