//! The constants of the Navigation and Tracking tasks, each with its source.
//!
//! Values marked *A.1* are the paper's (App. A.1); values marked *ours* are our choice where
//! the paper is silent, with the reason beside them.

use crate::error::{check_at_least_one, check_non_negative, check_positive};
use crate::{SimError, SimResult};

/// Physical and task constants of Navigation and Tracking.
#[derive(Debug, Clone, PartialEq)]
pub struct NavigationConfig {
    /// Half the side of the square arena, in metres. A.1: "a 0.25 m × 0.25 m area".
    pub arena_half_extent: f32,
    /// Half-thickness of the four wall boxes outside the arena, in metres (ours; any value
    /// well above a step length keeps the agent from tunnelling).
    pub wall_half_thickness: f32,
    /// Radius of the disc agent, in metres. A.1: 0.015 m.
    pub agent_radius: f32,
    /// Number of box obstacles. A.1: four.
    pub num_obstacles: usize,
    /// Smallest side of a (square) box obstacle, in metres (ours). With the range below the
    /// boxes, inflated by the agent radius, block 31 % of the space an agent centre can take
    /// (mean over 1000 layouts), and gaps narrower than the agent's diameter occur between
    /// neighbouring boxes.
    pub obstacle_side_min: f32,
    /// Largest side of a box obstacle, in metres (ours; see `obstacle_side_min`).
    pub obstacle_side_max: f32,
    /// Friction coefficient of the agent and the obstacles. A.1: 10 ("to penalise the
    /// collision"). Coefficients multiply, as in PyBullet, which the paper used.
    pub friction: f32,
    /// Friction of the walls. A.1: "absolutely smooth planes", so 0.
    pub wall_friction: f32,
    /// Duration of one environment step, in seconds (ours: EbOR's 0.02 s, see
    /// `shared/notes/reference-environments.md` §1).
    pub dt: f32,
    /// rapier steps per environment step; collisions are checked after each one (ours: 1).
    /// EbOR runs 4 PyBullet steps per 0.02 s; here rapier's own solver sub-steps
    /// (`solver_iterations`) resolve contacts within the step, and one rapier step costs
    /// about 10 µs whatever the scene, so 1 keeps batched stepping cheap.
    pub substeps: usize,
    /// Move the agent without a rapier step when its swept disc clears everything by more
    /// than `contact_tolerance` (ours; see `NavigationWorld::step`). Same trajectories to
    /// 1e-6 m (tested), at a fraction of the cost.
    pub free_motion_fast_path: bool,
    /// rapier's `num_solver_iterations` (its solver sub-steps per rapier step; rapier's
    /// default 4).
    pub solver_iterations: usize,
    /// Speed limit `v_max`, in m/s (ours). One step moves at most `v_max·dt` = 6 mm, so 50
    /// steps (half the horizon) cover 0.30 m, about the 0.31 m diagonal that the agent
    /// centre can span.
    pub v_max: f32,
    /// Episode length. A.1: 100.
    pub horizon: usize,
    /// Standard deviation of the target distribution `N(g, σ² I)` around the goal, in
    /// normalised units. A.1: 0.1.
    pub target_std: f32,
    /// Width of Navigation's reward `r = exp(-‖x - g‖² / (2 w²))`, normalised units. The
    /// paper does not define the reward; we read it as the unnormalised target density, so
    /// `w` = `target_std`.
    pub reward_width: f32,
    /// Tracking's reward per normalised unit of distance to the goal closed in a step (ours,
    /// after Safety Gym's Goal task, whose goal is also re-drawn once reached: its
    /// `reward_distance` 1). Tracking's reward is `w_p (d_{t-1} - d_t) + b·1[reached]`,
    /// both distances to the goal held during the step. The target density paid an agent
    /// for staying just outside the reach radius (0.49 per step there) more than for reaching
    /// goals, which re-draws them far away: it ranked a planner that reached one goal per
    /// episode above one that reached 2.6, the reverse of the paper's Table 4, whose
    /// goal-reaching planners earn 4× DualGF's return. A closed distance telescopes, so no
    /// path that does not reach a goal earns more than the distance it closed.
    pub tracking_progress_weight: f32,
    /// Tracking's reward for a step that reaches the goal, `b` above (ours, after Safety
    /// Gym's `reward_goal` 1). Paid when the goal is re-drawn, so a goal that must stay (no
    /// goal far enough is reachable from the agent) does not pay at every step on it.
    pub tracking_goal_bonus: f32,
    /// In Tracking, the goal is re-drawn once the agent centre is this close to it, in
    /// metres (ours: one agent radius, so the disc covers the goal point).
    pub goal_reach_radius: f32,
    /// The agent touches an obstacle or a wall when the gap between them is at most this,
    /// in metres (ours). rapier stops the agent at up to its prediction distance
    /// (`0.02·length_unit` = 0.2 mm) from a surface, so resting contact counts.
    pub contact_tolerance: f32,
    /// rapier's `length_unit` (ours): the typical object size, so that its tolerances
    /// (prediction distance, allowed penetration) fit centimetre bodies.
    pub length_unit: f32,
    /// Boxes are drawn around a random path (`scene::sample_layout`): each centre at a
    /// uniform fraction of the path within this span (ours, see `obstacle_side_min`) ...
    pub obstacle_path_span: (f32, f32),
    /// ... and moved across the path by a normal offset of this standard deviation, in
    /// metres (ours, see `obstacle_side_min`).
    pub obstacle_path_offset: f32,
    /// Smallest distance from the start to the goal in Navigation, in metres (ours, see
    /// `obstacle_side_min`).
    pub navigation_min_goal_distance: f32,
    /// Smallest distance from the agent to a new goal in Tracking, in metres (ours, see
    /// `obstacle_side_min`).
    pub tracking_min_goal_distance: f32,
    /// Cell side of the grid that proves a goal reachable from the start, in metres (ours:
    /// passages narrower than about this are treated as closed; see
    /// [`FreeSpaceGrid`](super::connectivity::FreeSpaceGrid)).
    pub connectivity_cell: f32,
    /// Seed of the one fixed layout of `navigation-static` (ours).
    pub static_layout_seed: u64,
    /// Rejection sampling gives up after this many tries for one point (ours; it is reached
    /// only when the free space is (nearly) empty).
    pub max_rejection_tries: usize,
    /// A start (and its layout, in the dynamic tasks) is re-drawn after this many goals
    /// that are too close or unreachable (ours).
    pub max_goal_tries: usize,
}

impl Default for NavigationConfig {
    fn default() -> Self {
        NavigationConfig {
            arena_half_extent: 0.125,
            wall_half_thickness: 0.05,
            agent_radius: 0.015,
            num_obstacles: 4,
            obstacle_side_min: 0.02,
            obstacle_side_max: 0.06,
            friction: 10.0,
            wall_friction: 0.0,
            dt: 0.02,
            substeps: 1,
            free_motion_fast_path: true,
            solver_iterations: 4,
            v_max: 0.3,
            horizon: 100,
            target_std: 0.1,
            reward_width: 0.1,
            tracking_progress_weight: 1.0,
            tracking_goal_bonus: 1.0,
            goal_reach_radius: 0.015,
            contact_tolerance: 5e-4,
            length_unit: 0.01,
            obstacle_path_span: (0.2, 0.8),
            obstacle_path_offset: 0.065,
            navigation_min_goal_distance: 0.15,
            tracking_min_goal_distance: 0.1,
            connectivity_cell: 0.002,
            static_layout_seed: 1,
            max_rejection_tries: 100_000,
            max_goal_tries: 200,
        }
    }
}

impl NavigationConfig {
    /// Metres per normalised unit of position: the agent centre's reachable half-range,
    /// so that agent positions fill `[-1, 1]` (as EbOR normalises ball positions).
    pub fn position_scale(&self) -> f32 {
        self.arena_half_extent - self.agent_radius
    }

    /// The planner's step `ε = v_max·Δt`, in normalised units (Eq. 12).
    pub fn step_epsilon(&self) -> f32 {
        self.v_max * self.dt / self.position_scale()
    }

    /// Smallest distance from the agent to a goal drawn in `task`, in metres.
    pub fn min_goal_distance(&self, task: super::NavigationTask) -> f32 {
        if task.moves_goal() {
            self.tracking_min_goal_distance
        } else {
            self.navigation_min_goal_distance
        }
    }

    /// Every constant as `(name, value)`, for metadata stored with examples and fields.
    pub fn entries(&self) -> Vec<(&'static str, f64)> {
        vec![
            ("arena_half_extent", self.arena_half_extent.into()),
            ("wall_half_thickness", self.wall_half_thickness.into()),
            ("agent_radius", self.agent_radius.into()),
            ("num_obstacles", self.num_obstacles as f64),
            ("obstacle_side_min", self.obstacle_side_min.into()),
            ("obstacle_side_max", self.obstacle_side_max.into()),
            ("friction", self.friction.into()),
            ("wall_friction", self.wall_friction.into()),
            ("dt", self.dt.into()),
            ("substeps", self.substeps as f64),
            (
                "free_motion_fast_path",
                f64::from(u8::from(self.free_motion_fast_path)),
            ),
            ("solver_iterations", self.solver_iterations as f64),
            ("v_max", self.v_max.into()),
            ("horizon", self.horizon as f64),
            ("target_std", self.target_std.into()),
            ("reward_width", self.reward_width.into()),
            (
                "tracking_progress_weight",
                self.tracking_progress_weight.into(),
            ),
            ("tracking_goal_bonus", self.tracking_goal_bonus.into()),
            ("goal_reach_radius", self.goal_reach_radius.into()),
            ("contact_tolerance", self.contact_tolerance.into()),
            ("length_unit", self.length_unit.into()),
            ("obstacle_path_span_min", self.obstacle_path_span.0.into()),
            ("obstacle_path_span_max", self.obstacle_path_span.1.into()),
            ("obstacle_path_offset", self.obstacle_path_offset.into()),
            (
                "navigation_min_goal_distance",
                self.navigation_min_goal_distance.into(),
            ),
            (
                "tracking_min_goal_distance",
                self.tracking_min_goal_distance.into(),
            ),
            ("connectivity_cell", self.connectivity_cell.into()),
            ("static_layout_seed", self.static_layout_seed as f64),
            ("max_rejection_tries", self.max_rejection_tries as f64),
            ("max_goal_tries", self.max_goal_tries as f64),
            ("position_scale", self.position_scale().into()),
            ("step_epsilon", self.step_epsilon().into()),
        ]
    }

    /// Checks that the constants describe a world that can be built.
    pub fn validate(&self) -> SimResult<()> {
        check_positive(&[
            ("arena_half_extent", self.arena_half_extent),
            ("wall_half_thickness", self.wall_half_thickness),
            ("agent_radius", self.agent_radius),
            ("obstacle_side_min", self.obstacle_side_min),
            ("dt", self.dt),
            ("v_max", self.v_max),
            ("target_std", self.target_std),
            ("reward_width", self.reward_width),
            ("length_unit", self.length_unit),
            ("connectivity_cell", self.connectivity_cell),
        ])?;
        check_non_negative(&[
            ("friction", self.friction),
            ("wall_friction", self.wall_friction),
            ("goal_reach_radius", self.goal_reach_radius),
            ("tracking_progress_weight", self.tracking_progress_weight),
            ("tracking_goal_bonus", self.tracking_goal_bonus),
            ("contact_tolerance", self.contact_tolerance),
            (
                "navigation_min_goal_distance",
                self.navigation_min_goal_distance,
            ),
            (
                "tracking_min_goal_distance",
                self.tracking_min_goal_distance,
            ),
            ("obstacle_path_offset", self.obstacle_path_offset),
        ])?;
        let (lo, hi) = self.obstacle_path_span;
        if !(0.0..=1.0).contains(&lo) || !(lo..=1.0).contains(&hi) {
            return Err(SimError::out_of_range(
                "obstacle_path_span",
                "0 <= min <= max <= 1",
                format!("({lo}, {hi})"),
            ));
        }
        if self.obstacle_side_max < self.obstacle_side_min {
            return Err(SimError::out_of_range(
                "obstacle_side_max",
                "at least obstacle_side_min",
                self.obstacle_side_max,
            ));
        }
        if self.agent_radius >= self.arena_half_extent {
            return Err(SimError::out_of_range(
                "agent_radius",
                "smaller than arena_half_extent",
                self.agent_radius,
            ));
        }
        check_at_least_one(&[
            ("substeps", self.substeps),
            ("solver_iterations", self.solver_iterations),
            ("horizon", self.horizon),
            ("max_rejection_tries", self.max_rejection_tries),
            ("max_goal_tries", self.max_goal_tries),
        ])
    }
}
