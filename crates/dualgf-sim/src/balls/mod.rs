//! Ball Rearrangement (App. A.2 of the DualGF paper): Circling, Clustering and
//! Circling + Clustering.
//!
//! 21 balls of three classes (red, green, blue; 7 each) move by velocity commands between
//! four walls. The state holds, per ball, its normalised position (agent part) and its
//! class (condition): `*ball0:2,class0:1,*ball1:2,class1:1,...` (see [`encoding`]); the
//! action is the joint `2N`-vector of ball velocities.
//!
//! - [`BallConfig`]: every physical and task constant, with its source ([`NUM_CLASSES`] and
//!   the Eq. 15 constants [`CLUSTER_RADIUS`], [`CLUSTER_STD`] and [`CLUSTER_ASSIGNMENTS`],
//!   which the metrics share, stand beside it);
//! - [`BallTask`]: the three tasks;
//! - [`BallScene`]: positions and classes of one episode;
//! - [`BallWorld`]: the rapier2d world, contact counting and overlap removal;
//! - [`BallEnv`]: the episode logic;
//! - [`samplers`]: initial states, target examples, support examples;
//! - [`mixing`]: hard-disc Monte Carlo that makes support examples uniform;
//! - [`Balls`]: the family, as a [`crate::Family`].

pub mod config;
pub mod encoding;
pub mod env;
pub mod family;
pub mod mixing;
pub mod samplers;
pub mod scene;
pub mod task;
pub mod world;

pub use config::{BallConfig, CLUSTER_ASSIGNMENTS, CLUSTER_RADIUS, CLUSTER_STD, NUM_CLASSES};
pub use env::BallEnv;
pub use family::Balls;
pub use scene::BallScene;
pub use task::BallTask;
pub use world::BallWorld;
