//! # dualgf-sim
//!
//! Seeded 2D simulation for the dualgf tasks: rapier2d worlds for the dynamics, parry
//! queries for collision checks, and the samplers that draw initial states, target
//! examples and support examples.
//!
//! The crate knows nothing of Python. Everything is batched over environments through
//! [`VecEnv`], and every random draw takes an explicit seed, so that the same seed gives the
//! same arrays on any machine and any thread count.
//!
//! Tasks implemented so far: *Navigation (static / dynamic)* and *Tracking* (App. A.1 of the
//! DualGF paper), in [`navigation`]. The generic pieces ([`Environment`], [`VecEnv`],
//! [`StateLayout`], [`ExampleSet`]) do not assume one agent or one state layout, so the
//! ball and room rearrangement tasks can plug in later.

#![warn(missing_docs)]

pub mod environment;
pub mod error;
pub mod examples;
pub mod layout;
pub mod navigation;
pub mod seeding;
pub mod vec_env;

pub use environment::{Environment, Transition};
pub use error::{SimError, SimResult};
pub use examples::ExampleSet;
pub use layout::StateLayout;
pub use vec_env::{BatchTransition, VecEnv};

/// The parry version that rapier re-exports (glam-based math types).
pub use rapier2d::parry;
