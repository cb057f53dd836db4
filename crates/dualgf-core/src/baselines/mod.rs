//! Planning-based baselines of the DualGF paper (Table 1), for Navigation and Tracking, and
//! the collision avoidance of TarGF(ORCA) for Ball Rearrangement.
//!
//! - [`prm`]: the probabilistic roadmap (App. C.6), after PythonRobotics'
//!   `probabilistic_road_map.py`, with exact swept-disc edge checks;
//! - [`prm_planner`]: PRM as a closed-loop policy that re-plans when the goal moves and
//!   times its planning, as the paper's Table 2 reports;
//! - [`potential_field`]: the artificial potential field (App. C.7), with exact distances to
//!   boxes and walls;
//! - [`follow`]: the velocity controller of Eq. 11 and the waypoint follower that drives a
//!   PRM path;
//! - [`orca`]: ORCA collision avoidance (RVO2's algorithm) for TarGF(ORCA) on Ball
//!   Rearrangement (App. C.3);
//! - [`speed_limit`]: TarGF's joint ∞-norm rescale of all agents' velocities.
//!
//! Positions are in metres, as in [`dualgf_sim::navigation`]; velocities in m/s. The
//! potential field works internally in normalised units (metres / `position_scale`), because
//! the paper's constants ζ, η and Q* are given for the normalised state. ORCA and the speed
//! limit are pure functions on flat `[x_0, y_0, x_1, …]` slices of any number of agents.

use thiserror::Error;

pub mod follow;
mod grid;
pub mod orca;
pub mod potential_field;
pub mod prm;
pub mod prm_planner;
pub mod speed_limit;

pub use follow::{FollowerConfig, VelocityController, WaypointFollower};
pub use orca::{Infeasible, Orca, OrcaConfig};
pub use potential_field::{PotentialField, PotentialFieldConfig};
pub use prm::{NoPathReason, Prm, PrmConfig, PrmOutcome, PrmPath, RoadmapStats, SampleBounds};
pub use prm_planner::{BatchReport, PlanningStats, PrmPlanner, PrmPlannerConfig};
pub use speed_limit::scale_joint_inf_norm;

/// A baseline's configuration holds a value it cannot work with.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{what} must be {requirement}, got {got}")]
pub struct ConfigError {
    /// The offending field.
    pub what: String,
    /// The allowed range, in words.
    pub requirement: String,
    /// The value that was passed.
    pub got: String,
}

impl ConfigError {
    fn new(what: &str, requirement: &str, got: impl std::fmt::Display) -> Self {
        ConfigError {
            what: what.to_string(),
            requirement: requirement.to_string(),
            got: got.to_string(),
        }
    }
}

/// Checks that `value` is finite and > 0.
fn check_positive(what: &str, value: f32) -> Result<(), ConfigError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(what, "finite and > 0", value))
    }
}

/// Euclidean distance of two points.
fn distance(a: [f32; 2], b: [f32; 2]) -> f32 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}
