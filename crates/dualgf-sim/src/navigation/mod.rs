//! Navigation and Tracking (App. A.1 of the DualGF paper).
//!
//! A disc agent moves by velocity commands in a walled square arena with four box
//! obstacles. The state is `s = [s_a, s_c]` with `s_a = [x, y]` and
//! `s_c = [g, o_1, .., o_4]`, `o_i = [pos(2), sin yaw, cos yaw, side]`, all in `[-1, 1]`
//! (see [`encoding`]).
//!
//! - [`NavigationConfig`]: every physical and task constant, in one place;
//! - [`Scene`], [`BoxObstacle`]: the geometry of one episode;
//! - [`CollisionChecker`]: exact parry distance queries against boxes and walls;
//! - [`NavigationWorld`]: the rapier2d world that moves the agent;
//! - [`NavigationEnv`]: the episode logic (resets, goals, reward, horizon);
//! - [`samplers`]: initial states, target examples, support examples;
//! - [`ExactScores`]: the exact smoothed target and support scores of a scene (App. D.8);
//! - [`FreeSpaceGrid`]: proves a goal reachable from a start;
//! - [`Renderer`]: the `64 × 64` RGB picture of a scene that image fields read (App. D.4);
//! - [`Navigation`]: the family, as a [`crate::Family`].

pub mod collision;
pub mod config;
pub mod connectivity;
pub mod encoding;
pub mod env;
pub mod exact_score;
pub mod family;
pub mod render;
pub mod samplers;
pub mod scene;
pub mod task;
pub mod world;

pub use collision::{CollisionChecker, collision_free, state_clearances};
pub use config::NavigationConfig;
pub use connectivity::FreeSpaceGrid;
pub use env::NavigationEnv;
pub use exact_score::{ExactKind, ExactScores, FreeSpaceQuadrature};
pub use family::{BOX_ROW, Navigation};
pub use render::{Picture, Renderer};
pub use scene::{BoxObstacle, Scene};
pub use task::NavigationTask;
pub use world::NavigationWorld;
