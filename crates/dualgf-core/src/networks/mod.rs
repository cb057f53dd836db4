//! Native evaluation of the shipped score networks, an optional fast path.
//!
//! The fields stay TorchScript files trained in Python; for a network this module knows
//! (today `NavigationScoreNet`, the Navigation and Tracking fields), the bindings can hand
//! its parameters over and the planner evaluates it here, without a Python callback per
//! step. Agreement with TorchScript is tested on the shipped fields; any other network
//! keeps its TorchScript callback.

mod dense;
mod fields;
mod navigation;
mod parameters;

pub use dense::{Dense, silu_in_place};
pub use fields::NativeFields;
pub use navigation::{NavigationMlp, NavigationMlpSpec, Scratch};
pub use parameters::{Parameters, Tensor};

use thiserror::Error;

/// Why a network could not be built from its parameters.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum NetworkError {
    /// A parameter the architecture needs is absent.
    #[error("the network has no parameter {0:?}")]
    Missing(String),
    /// A parameter has the wrong shape.
    #[error("parameter {name:?} has shape {got:?}, expected {expected:?}")]
    Shape {
        /// The parameter's name.
        name: String,
        /// The shape the architecture needs.
        expected: Vec<usize>,
        /// The shape it has.
        got: Vec<usize>,
    },
    /// The settings or the parameters are inconsistent.
    #[error("{0}")]
    Invalid(String),
}
