//! The geometry of one episode: box obstacles, goal and agent position (in metres).

use rand::RngExt;

use super::{CollisionChecker, NavigationConfig};
use crate::error::check_finite;
use crate::seeding::Rng;
use crate::{SimError, SimResult};

/// A square box obstacle, in metres and radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxObstacle {
    /// Centre `[x, y]`, in metres.
    pub center: [f32; 2],
    /// Rotation about the centre, in radians.
    pub yaw: f32,
    /// Side length, in metres.
    pub side: f32,
}

impl BoxObstacle {
    /// Draws a box: centre uniform over the agent's reachable square, yaw uniform in
    /// `[0, π/2)` (a square's pose repeats every quarter turn), side uniform in the
    /// configured range.
    pub fn sample(config: &NavigationConfig, rng: &mut Rng) -> Self {
        let scale = config.position_scale();
        BoxObstacle {
            center: [
                rng.random_range(-scale..=scale),
                rng.random_range(-scale..=scale),
            ],
            yaw: rng.random_range(0.0..std::f32::consts::FRAC_PI_2),
            side: rng.random_range(config.obstacle_side_min..=config.obstacle_side_max),
        }
    }
}

/// One episode's scene: obstacles, goal and agent, in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// The box obstacles (`NavigationConfig::num_obstacles` of them).
    pub obstacles: Vec<BoxObstacle>,
    /// Goal position, in metres.
    pub goal: [f32; 2],
    /// Agent position, in metres.
    pub agent: [f32; 2],
}

impl Scene {
    /// Checks a scene given by a user: the number of boxes, their sizes, every coordinate
    /// inside the arena, and agent and goal clear of every obstacle and wall.
    pub fn validate(&self, config: &NavigationConfig) -> SimResult<()> {
        if self.obstacles.len() != config.num_obstacles {
            return Err(SimError::InvalidScene(format!(
                "the scene has {} obstacles; this task's state layout has {}",
                self.obstacles.len(),
                config.num_obstacles
            )));
        }
        let scale = config.position_scale();
        for (i, o) in self.obstacles.iter().enumerate() {
            check_finite(
                &format!("obstacle {i}"),
                &[o.center[0], o.center[1], o.yaw, o.side],
            )?;
            if o.center.iter().any(|c| c.abs() > scale * (1.0 + 1e-5)) {
                return Err(SimError::InvalidScene(format!(
                    "obstacle {i} centre {:?} m is outside the square |x|, |y| <= {scale} m",
                    o.center
                )));
            }
            if o.side < config.obstacle_side_min * (1.0 - 1e-5)
                || o.side > config.obstacle_side_max * (1.0 + 1e-5)
            {
                return Err(SimError::InvalidScene(format!(
                    "obstacle {i} side {} m is outside [{}, {}] m",
                    o.side, config.obstacle_side_min, config.obstacle_side_max
                )));
            }
        }
        check_finite("goal", &self.goal)?;
        check_finite("agent", &self.agent)?;
        let checker = CollisionChecker::new(config, &self.obstacles);
        for (name, p) in [("agent", self.agent), ("goal", self.goal)] {
            if p.iter().any(|c| c.abs() > scale) {
                return Err(SimError::InvalidScene(format!(
                    "{name} position {p:?} m is outside the arena (|x|, |y| <= {scale} m for \
                     a disc of radius {} m)",
                    config.agent_radius
                )));
            }
            if !checker.is_free(p) {
                return Err(SimError::InvalidScene(format!(
                    "{name} position {p:?} m collides with an obstacle (clearance {:.5} m, \
                     tolerance {} m)",
                    checker.clearance(p),
                    config.contact_tolerance
                )));
            }
        }
        Ok(())
    }
}

/// Draws `config.num_obstacles` boxes.
pub fn sample_obstacles(config: &NavigationConfig, rng: &mut Rng) -> Vec<BoxObstacle> {
    (0..config.num_obstacles)
        .map(|_| BoxObstacle::sample(config, rng))
        .collect()
}

/// Draws an agent position uniformly over the free space (rejection sampling).
pub fn sample_free_point(
    config: &NavigationConfig,
    checker: &CollisionChecker,
    rng: &mut Rng,
) -> SimResult<[f32; 2]> {
    let scale = config.position_scale();
    for _ in 0..config.max_rejection_tries {
        let p = [
            rng.random_range(-scale..=scale),
            rng.random_range(-scale..=scale),
        ];
        if checker.is_free(p) {
            return Ok(p);
        }
    }
    Err(SimError::SamplingFailed(format!(
        "no collision-free agent position in {} uniform draws",
        config.max_rejection_tries
    )))
}

/// Draws a collision-free agent position from `N(center, std²·I)` (metres), rejecting
/// draws that collide.
pub fn sample_free_near(
    config: &NavigationConfig,
    checker: &CollisionChecker,
    center: [f32; 2],
    std: f32,
    rng: &mut Rng,
) -> SimResult<[f32; 2]> {
    let normal = rand_distr::Normal::new(0.0f32, std)
        .map_err(|e| SimError::out_of_range("std", "finite and >= 0", e))?;
    for _ in 0..config.max_rejection_tries {
        let p = [
            center[0] + rng.sample(normal),
            center[1] + rng.sample(normal),
        ];
        if checker.is_free(p) {
            return Ok(p);
        }
    }
    Err(SimError::SamplingFailed(format!(
        "no collision-free position near {center:?} in {} Gaussian draws",
        config.max_rejection_tries
    )))
}

/// Draws a goal uniformly over the free space, at least the reach radius from `agent`
/// (so that an episode does not start at its goal).
pub fn sample_goal(
    config: &NavigationConfig,
    checker: &CollisionChecker,
    agent: [f32; 2],
    rng: &mut Rng,
) -> SimResult<[f32; 2]> {
    for _ in 0..config.max_rejection_tries {
        let g = sample_free_point(config, checker, rng)?;
        if distance(g, agent) > config.goal_reach_radius {
            return Ok(g);
        }
    }
    Err(SimError::SamplingFailed(
        "no free goal away from the agent".to_string(),
    ))
}

/// Euclidean distance of two points.
pub fn distance(a: [f32; 2], b: [f32; 2]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}
