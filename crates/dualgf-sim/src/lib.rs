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
//! Tasks are grouped in *families* ([`Family`]): tasks that share a world, a scene type, a
//! state layout rule and samplers. Implemented (App. A of the DualGF paper):
//! - *Navigation (static / dynamic)* and *Tracking* (A.1), in [`navigation`];
//! - *Ball Rearrangement*: *Circling*, *Clustering* and *Circling + Clustering* (A.2), in
//!   [`balls`].
//!
//! [`AnyVecEnv`] holds a batch of any family's environments, so bindings are written once;
//! [`StateLayout`] says which entries are the agent part (not necessarily the leading ones)
//! and how many objects a scene holds; [`ContactCounter`] is the one collision-counting
//! rule.

#![warn(missing_docs)]

mod any_env;
pub mod arena;
pub mod balls;
pub mod contacts;
pub mod environment;
pub mod error;
pub mod examples;
pub mod family;
pub mod interrupt;
pub mod layout;
pub mod navigation;
pub mod rooms;
pub mod seeding;
pub mod vec_env;

pub use any_env::{
    AnyVecEnv, FAMILIES, all_tasks, decode_states, family_of, sample_examples, task_config,
    task_layout, task_support_group,
};
pub use contacts::ContactCounter;
pub use environment::{Environment, Transition};
pub use error::{SimError, SimResult};
pub use examples::ExampleSet;
pub use family::{
    ArrayValues, ExampleKind, Family, FamilyEnv, NamedArray, SceneArrays, SupportProcedure,
};
pub use layout::{Role, Segment, StateLayout};
pub use vec_env::{BatchTransition, VecEnv};

/// The parry version that rapier re-exports (glam-based math types).
pub use rapier2d::parry;
