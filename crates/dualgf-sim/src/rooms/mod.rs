//! Room Rearrangement (App. A.3 of the DualGF paper): a bedroom's furniture, moved as boxes
//! that translate and rotate, towards the layouts of real bedrooms.
//!
//! The paper's rooms are 3D-FRONT's, which may not be redistributed; this module generates
//! a fixed, seeded set of bedrooms instead, from published furniture statistics
//! (`shared/notes/rooms.md` §3). Numbers on this set are not comparable with the paper's.
//!
//! - [`Label`]: the ten object classes of the reference code, in its order;
//! - [`RoomObject`], [`Room`]: one room's walls and objects (metres, radians), checked;
//! - [`generator`]: the procedural bedroom;
//! - [`dataset`]: the fixed set of 839 rooms, split by room, and its 8 augmentations;
//! - [`RoomConfig`]: every physical and task constant, with its source;
//! - [`RoomWorld`]: the rapier world of boxes that translate and turn;
//! - [`encoding`]: the padded state (one angle per object, a presence entry per slot);
//! - [`RoomEnv`]: the episode logic; [`samplers`]: initial, target and support states;
//! - [`Rooms`]: the family, as a [`crate::Family`] (a line of the table of families).

pub mod config;
pub mod dataset;
pub mod encoding;
pub mod env;
pub mod family;
pub mod generator;
pub mod label;
pub mod samplers;
pub mod scene;
pub mod task;
pub mod world;

pub use config::RoomConfig;
pub use dataset::{AUGMENTATIONS, Augmentation, RoomSet, Split};
pub use env::RoomEnv;
pub use family::Rooms;
pub use label::{Label, NUM_LABELS};
pub use scene::{Room, RoomObject};
pub use task::RoomTask;
pub use world::RoomWorld;
