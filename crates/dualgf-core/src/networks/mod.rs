//! Native evaluation of the score networks that ship, read from their field files.
//!
//! Networks are trained in PyTorch and saved as field files (safetensors weights with a JSON
//! description, [`file`]); for every network this module implements (`NavigationScoreNet`,
//! `ImageScoreNet`, `BallScoreNet`, `BallPairNet`: every field that ships) the planner evaluates it here,
//! without a Python callback per step. Agreement with PyTorch is tested on the shipped
//! fields; any other network stays a Python callback.

mod ball_gnn;
mod ball_pair;
mod dense;
mod fields;
pub mod file;
mod native;
mod navigation;
mod navigation_image;
mod parameters;

pub use ball_gnn::{BallActivation, BallGnn, BallGnnSpec, BallScratch};
pub use ball_pair::{BallPair, BallPairSpec};
pub use dense::{Dense, silu_in_place};
pub use fields::NativeFields;
pub use file::{FieldFile, FieldMetadata};
pub use native::{NativeNetwork, NetworkScratch, STD_EPS};
pub use navigation::{NavigationMlp, NavigationMlpSpec, Scratch};
pub use navigation_image::{ImageNet, ImageNetSpec, ImageScratch};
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
    /// A field file is malformed (the message names the problem).
    #[error("{0}")]
    File(String),
    /// A state the network cannot read (a ball class out of range, a wrong width).
    #[error("{0}")]
    State(String),
    /// The file's network is not one the core evaluates natively.
    #[error("the core has no native evaluator for network {0:?}")]
    Unknown(String),
    /// An interrupt arrived while a batch was evaluated ([`dualgf_sim::interrupt`]).
    #[error("interrupted")]
    Interrupted,
}
