//! The geometry of one episode: box obstacles, goal and agent position (in metres).

use rand::RngExt;

use super::connectivity::FreeSpaceGrid;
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
    /// Draws a box near the segment `a → b`: its centre at a uniform fraction of the
    /// segment (within `obstacle_path_span`), moved across it by `N(0, obstacle_path_offset²)`
    /// and clipped to the agent's reachable square; yaw uniform in `[0, π/2)` (a square's
    /// pose repeats every quarter turn); side uniform in the configured range.
    pub fn sample_near_path(
        config: &NavigationConfig,
        a: [f32; 2],
        b: [f32; 2],
        rng: &mut Rng,
    ) -> Self {
        let scale = config.position_scale();
        let (lo, hi) = config.obstacle_path_span;
        let along = rng.random_range(lo..=hi);
        let d = [b[0] - a[0], b[1] - a[1]];
        let length = distance(a, b).max(f32::EPSILON);
        let normal = [-d[1] / length, d[0] / length];
        let across = config.obstacle_path_offset * rng.sample::<f32, _>(rand_distr::StandardNormal);
        let center =
            [0, 1].map(|k| (a[k] + along * d[k] + across * normal[k]).clamp(-scale, scale));
        BoxObstacle {
            center,
            yaw: rng.random_range(0.0..std::f32::consts::FRAC_PI_2),
            side: rng.random_range(config.obstacle_side_min..=config.obstacle_side_max),
        }
    }
}

/// A layout and the path it was drawn around: see [`sample_layout`].
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// The boxes.
    pub obstacles: Vec<BoxObstacle>,
    /// One end of the path, in metres.
    pub start: [f32; 2],
    /// The other end, at least `navigation_min_goal_distance` from `start`.
    pub goal: [f32; 2],
}

/// Draws a layout around a random path: `start` uniform over the agent's reachable square,
/// `goal` uniform over it farther than `navigation_min_goal_distance`, then every box near
/// the segment between them ([`BoxObstacle::sample_near_path`]). The ends may collide with
/// the boxes; callers that need them free reject them.
pub fn sample_layout(config: &NavigationConfig, rng: &mut Rng) -> SimResult<Layout> {
    let scale = config.position_scale();
    let uniform = |rng: &mut Rng| {
        [
            rng.random_range(-scale..=scale),
            rng.random_range(-scale..=scale),
        ]
    };
    let start = uniform(rng);
    for _ in 0..config.max_rejection_tries {
        let goal = uniform(rng);
        if distance(start, goal) > config.navigation_min_goal_distance {
            let obstacles = (0..config.num_obstacles)
                .map(|_| BoxObstacle::sample_near_path(config, start, goal, rng))
                .collect();
            return Ok(Layout {
                obstacles,
                start,
                goal,
            });
        }
    }
    Err(SimError::SamplingFailed(format!(
        "no point farther than {} m from {start:?} m in the arena",
        config.navigation_min_goal_distance
    )))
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

/// Draws `config.num_obstacles` boxes, as [`sample_layout`] places them.
pub fn sample_obstacles(config: &NavigationConfig, rng: &mut Rng) -> SimResult<Vec<BoxObstacle>> {
    Ok(sample_layout(config, rng)?.obstacles)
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

/// Draws a goal uniformly over the free space, farther than `min_distance` (and the reach
/// radius, so that an episode does not start at its goal) from `agent`, that `grid` proves
/// reachable from it. Fails after `config.max_goal_tries` draws, when the agent sits in a
/// pocket too small to hold such a goal.
pub fn sample_goal(
    config: &NavigationConfig,
    checker: &CollisionChecker,
    grid: &FreeSpaceGrid,
    agent: [f32; 2],
    min_distance: f32,
    rng: &mut Rng,
) -> SimResult<[f32; 2]> {
    let min_distance = min_distance.max(config.goal_reach_radius);
    for _ in 0..config.max_goal_tries {
        let g = sample_free_point(config, checker, rng)?;
        if distance(g, agent) > min_distance && grid.connects(checker, agent, g) {
            return Ok(g);
        }
    }
    Err(SimError::SamplingFailed(format!(
        "no free goal reachable from the agent at {agent:?} m and farther than {min_distance} m \
         from it in {} draws",
        config.max_goal_tries
    )))
}

/// Euclidean distance of two points.
pub fn distance(a: [f32; 2], b: [f32; 2]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}
