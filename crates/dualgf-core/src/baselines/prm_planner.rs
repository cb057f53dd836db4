//! PRM as a closed-loop policy: plan on the first step and whenever the goal moves, follow
//! the path with the controller of Eq. 11, and time the planning (Table 2).

use std::time::{Duration, Instant};

use dualgf_sim::navigation::{CollisionChecker, NavigationConfig};
use dualgf_sim::seeding;

use super::ConfigError;
use super::follow::{FollowerConfig, VelocityController, WaypointFollower};
use super::prm::{PRM_SALT, Prm, PrmConfig, PrmOutcome, SampleBounds};

/// Settings of the [`PrmPlanner`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PrmPlannerConfig {
    /// The roadmap. Its `seed` seeds the first episode (see [`PrmPlanner::reset`]).
    pub prm: PrmConfig,
    /// The waypoint follower.
    pub follower: FollowerConfig,
    /// Keep one roadmap per episode and only re-run the query when the goal moves.
    /// Default `false`: every plan samples a fresh roadmap, as PythonRobotics'
    /// `PRM_planning` does on each call and as the paper's Table 2 timings reflect ("PRM
    /// needs to search a path again when the agent reaches the goal").
    pub reuse_roadmap: bool,
}

/// What the planner spent in one episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PlanningStats {
    /// Plans made (the first step, then one per goal change).
    pub plans: usize,
    /// Plans that found no path.
    pub failures: usize,
    /// Calls to [`PrmPlanner::act`].
    pub steps: usize,
    /// Wall time spent building roadmaps and querying them.
    pub planning_time: Duration,
}

impl PlanningStats {
    /// Planning time per step: the paper's "whole planning time per episode / steps".
    pub fn time_per_step(&self) -> Duration {
        if self.steps == 0 {
            Duration::ZERO
        } else {
            self.planning_time / self.steps as u32
        }
    }
}

/// The PRM baseline as a policy: position and goal in, velocity out.
///
/// Call [`reset`](Self::reset) at the start of every episode (the scene may have changed);
/// then [`act`](Self::act) once per step with the checker of the current scene. With no
/// path, the agent holds still until the goal changes.
#[derive(Debug, Clone)]
pub struct PrmPlanner {
    config: PrmPlannerConfig,
    bounds: SampleBounds,
    episode_seed: u64,
    roadmap: Option<Prm>,
    goal: Option<[f32; 2]>,
    follower: WaypointFollower,
    last_outcome: Option<PrmOutcome>,
    stats: PlanningStats,
}

impl PrmPlanner {
    /// A planner for the navigation tasks: samples over the reachable square, the
    /// task's `v_max` and `Δt`.
    pub fn new(config: PrmPlannerConfig, nav: &NavigationConfig) -> Result<Self, ConfigError> {
        config.prm.validate()?;
        config.follower.validate()?;
        let controller = VelocityController::for_navigation(nav);
        controller.validate()?;
        Ok(PrmPlanner {
            bounds: SampleBounds::arena(nav),
            episode_seed: config.prm.seed,
            roadmap: None,
            goal: None,
            follower: WaypointFollower::new(controller, config.follower),
            last_outcome: None,
            stats: PlanningStats::default(),
            config,
        })
    }

    /// Starts an episode: forgets roadmap, goal and path, zeroes the stats, and seeds this
    /// episode's roadmaps with `seed`.
    pub fn reset(&mut self, seed: u64) {
        self.episode_seed = seed;
        self.roadmap = None;
        self.goal = None;
        self.follower.clear();
        self.last_outcome = None;
        self.stats = PlanningStats::default();
    }

    /// The velocity command (m/s) for the agent at `position` heading for `goal` (metres),
    /// re-planning first on the first call of the episode and whenever `goal` changed.
    pub fn act(
        &mut self,
        checker: &CollisionChecker,
        position: [f32; 2],
        goal: [f32; 2],
    ) -> [f32; 2] {
        self.stats.steps += 1;
        if self.goal != Some(goal) {
            self.replan(checker, position, goal);
        }
        self.follower.command(position)
    }

    fn replan(&mut self, checker: &CollisionChecker, position: [f32; 2], goal: [f32; 2]) {
        let started = Instant::now();
        if self.roadmap.is_none() || !self.config.reuse_roadmap {
            // Plan k of an episode draws from its own stream, so results do not depend on
            // whether earlier plans were made.
            let prm = PrmConfig {
                seed: seeding::derive_seed(self.episode_seed, PRM_SALT, self.stats.plans as u64),
                ..self.config.prm.clone()
            };
            let roadmap = Prm::build(checker, &prm, self.bounds)
                .expect("the config was validated in PrmPlanner::new");
            self.roadmap = Some(roadmap);
        }
        let outcome = self
            .roadmap
            .as_ref()
            .map(|roadmap| roadmap.plan(checker, position, goal))
            .expect("a roadmap was just built");
        self.stats.planning_time += started.elapsed();
        self.stats.plans += 1;
        match outcome.path() {
            Some(path) => self.follower.set_path(path.waypoints.clone()),
            None => {
                self.stats.failures += 1;
                self.follower.clear();
            }
        }
        self.goal = Some(goal);
        self.last_outcome = Some(outcome);
    }

    /// The outcome of the latest plan of this episode.
    pub fn last_outcome(&self) -> Option<&PrmOutcome> {
        self.last_outcome.as_ref()
    }

    /// Plans, failures, steps and planning time of this episode.
    pub fn stats(&self) -> PlanningStats {
        self.stats
    }

    /// One planner per episode of a batch of `count`; episode `i`'s roadmaps are seeded
    /// from `seed + i`.
    pub fn batch(
        config: &PrmPlannerConfig,
        nav: &NavigationConfig,
        count: usize,
        seed: u64,
    ) -> Result<Vec<PrmPlanner>, ConfigError> {
        (0..count as u64)
            .map(|i| {
                let mut p = PrmPlanner::new(config.clone(), nav)?;
                p.reset(seed.wrapping_add(i));
                Ok(p)
            })
            .collect()
    }
}

/// What a batch of planners spent, one entry per episode.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BatchReport {
    /// Plans made per episode.
    pub plans: Vec<u64>,
    /// Plans that found no path, per episode.
    pub failures: Vec<u64>,
    /// Wall time spent planning per episode, seconds.
    pub planning_seconds: Vec<f64>,
    /// Length of the latest plan's path per episode, metres (NaN when it found none).
    pub path_lengths: Vec<f32>,
}

impl BatchReport {
    /// The report of a batch of planners after their episodes.
    pub fn of(planners: &[PrmPlanner]) -> Self {
        BatchReport {
            plans: planners.iter().map(|p| p.stats.plans as u64).collect(),
            failures: planners.iter().map(|p| p.stats.failures as u64).collect(),
            planning_seconds: planners
                .iter()
                .map(|p| p.stats.planning_time.as_secs_f64())
                .collect(),
            path_lengths: planners
                .iter()
                .map(|p| {
                    p.last_outcome()
                        .and_then(|o| o.path())
                        .map_or(f32::NAN, |path| path.length)
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plans_once_per_goal_and_counts_time() {
        let nav = NavigationConfig::default();
        let checker = CollisionChecker::new(&nav, &[]);
        let config = PrmPlannerConfig {
            prm: PrmConfig {
                num_samples: 200,
                ..PrmConfig::default()
            },
            ..PrmPlannerConfig::default()
        };
        let mut planner = PrmPlanner::new(config, &nav).unwrap();
        let mut x = [-0.05f32, 0.0];
        for _ in 0..5 {
            let v = planner.act(&checker, x, [0.05, 0.0]);
            x = [x[0] + v[0] * nav.dt, x[1] + v[1] * nav.dt];
        }
        assert_eq!(planner.stats().plans, 1);
        planner.act(&checker, x, [0.0, 0.05]);
        let stats = planner.stats();
        assert_eq!((stats.plans, stats.failures, stats.steps), (2, 0, 6));
        assert!(stats.planning_time > Duration::ZERO);
        assert!(stats.time_per_step() <= stats.planning_time);
        planner.reset(7);
        assert_eq!(planner.stats(), PlanningStats::default());
        assert!(planner.last_outcome().is_none());
    }

    #[test]
    fn no_path_holds_still() {
        let nav = NavigationConfig::default();
        let checker = CollisionChecker::new(&nav, &[]);
        let mut planner = PrmPlanner::new(PrmPlannerConfig::default(), &nav).unwrap();
        // The goal lies outside the arena, so it is not free.
        assert_eq!(planner.act(&checker, [0.0, 0.0], [0.3, 0.0]), [0.0, 0.0]);
        assert_eq!(planner.act(&checker, [0.0, 0.0], [0.3, 0.0]), [0.0, 0.0]);
        assert_eq!(planner.stats().plans, 1, "the same goal is not re-planned");
        assert_eq!(planner.stats().failures, 1);
    }
}
