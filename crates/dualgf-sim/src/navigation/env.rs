//! The episode logic of Navigation and Tracking.

use std::sync::Arc;

use rand::SeedableRng;

use super::connectivity::FreeSpaceGrid;
use super::scene::{distance, sample_free_point, sample_goal, sample_layout, sample_obstacles};
use super::{BoxObstacle, CollisionChecker, NavigationConfig, NavigationTask, encoding};
use super::{NavigationWorld, Scene};
use crate::seeding::{self, Rng};
use crate::{Environment, FamilyEnv, SimError, SimResult, StateLayout, Transition};

/// One Navigation / Tracking environment.
///
/// A reset draws the obstacles (or takes the fixed layout of `navigation-static`), then a
/// collision-free agent, then a collision-free goal (A.1). A step moves the agent with the
/// commanded velocity, counts the bodies it touched, and returns the task reward: in
/// Navigation the target density at the state reached, in Tracking the distance to the goal
/// closed plus a bonus when the step reaches it, after which the goal is re-drawn.
pub struct NavigationEnv {
    config: Arc<NavigationConfig>,
    task: NavigationTask,
    layout: StateLayout,
    rng: Rng,
    scene: Scene,
    world: NavigationWorld,
    /// Tracking's reachability grid of the current layout, built at its first new goal.
    grid: Option<FreeSpaceGrid>,
    /// The bodies the agent touched during the previous step (bits), for contact events.
    touched_before: u64,
    elapsed: usize,
}

impl NavigationEnv {
    /// A new environment, reset with `seed`.
    pub fn new(config: Arc<NavigationConfig>, task: NavigationTask, seed: u64) -> SimResult<Self> {
        config.validate()?;
        let mut rng = Rng::seed_from_u64(seed);
        let scene = draw_scene(&config, task, &mut rng)?;
        let world = NavigationWorld::new(&config, &scene.obstacles, scene.agent);
        Ok(NavigationEnv {
            layout: encoding::layout(&config),
            config,
            task,
            rng,
            scene,
            world,
            grid: None,
            touched_before: 0,
            elapsed: 0,
        })
    }

    /// The task variant.
    pub fn task(&self) -> NavigationTask {
        self.task
    }

    /// The configuration.
    pub fn config(&self) -> &NavigationConfig {
        &self.config
    }

    /// The agent's position, in metres.
    pub fn agent(&self) -> [f32; 2] {
        self.world.agent_position()
    }

    /// The current goal, in metres.
    pub fn goal(&self) -> [f32; 2] {
        self.scene.goal
    }

    /// The collision checker of the current scene.
    pub fn checker(&self) -> &CollisionChecker {
        self.world.checker()
    }

    fn start(&mut self, scene: Scene) {
        self.world = NavigationWorld::new(&self.config, &scene.obstacles, scene.agent);
        self.scene = scene;
        self.grid = None;
        self.touched_before = 0;
        self.elapsed = 0;
    }

    /// The task reward of a step from `before` to `after` towards the goal `goal` held during
    /// it, in normalised coordinates: Navigation `exp(-d_t² / (2 w²))`, Tracking
    /// `w_p (d_{t-1} - d_t) + b·1[redrawn]`, `redrawn` when the step reached the goal and it was
    /// re-drawn (see `NavigationConfig::tracking_progress_weight`).
    fn reward(&self, before: [f32; 2], after: [f32; 2], goal: [f32; 2], redrawn: bool) -> f32 {
        let scale = self.config.position_scale();
        let d = distance(after, goal) / scale;
        if self.task.moves_goal() {
            let progress = distance(before, goal) / scale - d;
            let bonus = if redrawn {
                self.config.tracking_goal_bonus
            } else {
                0.0
            };
            self.config.tracking_progress_weight * progress + bonus
        } else {
            let w = self.config.reward_width;
            (-d * d / (2.0 * w * w)).exp()
        }
    }
}

/// The one layout of `navigation-static`, drawn from the configured seed.
pub fn static_obstacles(config: &NavigationConfig) -> SimResult<Vec<BoxObstacle>> {
    let mut rng = seeding::stream(config.static_layout_seed, seeding::salt::STATIC_LAYOUT, 0);
    sample_obstacles(config, &mut rng)
}

/// Draws an initial scene of `task`.
///
/// - `navigation-dynamic`: a layout drawn around a random path
///   ([`sample_layout`](super::scene::sample_layout)) whose ends, when both are free and
///   reachable from each other, are the start and the goal;
/// - `navigation-static` (its one layout) and `tracking` (a layout drawn as above): a free
///   start, then a free goal farther than the task's `min_goal_distance` and reachable.
///
/// A start without such a goal is re-drawn, with its layout where the task re-draws them.
pub fn draw_scene(
    config: &NavigationConfig,
    task: NavigationTask,
    rng: &mut Rng,
) -> SimResult<Scene> {
    // The fixed layout of `navigation-static`, its checker and its grid, built once.
    let fixed = if task.redraws_obstacles() {
        None
    } else {
        let obstacles = static_obstacles(config)?;
        let checker = CollisionChecker::new(config, &obstacles);
        let grid = FreeSpaceGrid::new(config, &checker);
        Some((obstacles, checker, grid))
    };
    for _ in 0..config.max_goal_tries {
        let drawn;
        let (obstacles, checker, grid, path) = match &fixed {
            Some((obstacles, checker, grid)) => (obstacles, checker, grid, None),
            None => {
                let layout = sample_layout(config, rng)?;
                let checker = CollisionChecker::new(config, &layout.obstacles);
                let grid = FreeSpaceGrid::new(config, &checker);
                drawn = (layout.obstacles, checker, grid);
                let (obstacles, checker, grid) = &drawn;
                (obstacles, checker, grid, Some((layout.start, layout.goal)))
            }
        };
        let path_ends = path.filter(|_| task == NavigationTask::NavigationDynamic);
        let (agent, goal) = if let Some((start, goal)) = path_ends {
            let ends_free = checker.is_free(start) && checker.is_free(goal);
            if !(ends_free && grid.connects(checker, start, goal)) {
                continue;
            }
            (start, goal)
        } else {
            let agent = sample_free_point(config, checker, rng)?;
            let min_distance = config.min_goal_distance(task);
            match sample_goal(config, checker, grid, agent, min_distance, rng) {
                Ok(goal) => (agent, goal),
                Err(SimError::SamplingFailed(_)) => continue,
                Err(e) => return Err(e),
            }
        };
        return Ok(Scene {
            obstacles: obstacles.clone(),
            goal,
            agent,
        });
    }
    Err(SimError::SamplingFailed(format!(
        "no start with a reachable goal in {} scenes of {}",
        config.max_goal_tries,
        task.name()
    )))
}

impl FamilyEnv for NavigationEnv {
    type Scene = Scene;

    /// The current scene, with the agent where it is now.
    fn scene(&self) -> Scene {
        Scene {
            agent: self.world.agent_position(),
            ..self.scene.clone()
        }
    }

    /// Starts an episode in a given scene (validated first). Goals that Tracking re-draws
    /// come from the environment's stream, re-seeded with `seed` when given.
    fn reset_to_scene(&mut self, scene: Scene, seed: Option<u64>) -> SimResult<()> {
        scene.validate(&self.config)?;
        seeding::reseed(&mut self.rng, seed);
        self.start(scene);
        Ok(())
    }
}

impl Environment for NavigationEnv {
    fn layout(&self) -> &StateLayout {
        &self.layout
    }

    fn action_dim(&self) -> usize {
        encoding::AGENT_DIM
    }

    fn reset(&mut self, seed: Option<u64>) -> SimResult<()> {
        seeding::reseed(&mut self.rng, seed);
        let scene = draw_scene(&self.config, self.task, &mut self.rng)?;
        self.start(scene);
        Ok(())
    }

    fn observe(&self, out: &mut [f32]) {
        encoding::encode(&self.config, &self.scene, self.world.agent_position(), out);
    }

    fn step(&mut self, action: &[f32]) -> Transition {
        let before = self.world.agent_position();
        let touched = self.world.step([action[0], action[1]]);
        self.elapsed += 1;
        let agent = self.world.agent_position();
        let held = self.scene.goal;
        let reached =
            self.task.moves_goal() && distance(agent, held) <= self.config.goal_reach_radius;
        if reached {
            // A new goal is far enough from the agent and reachable from it; when the
            // agent's pocket of free space holds none, the goal stays.
            let checker = self.world.checker();
            let grid = self
                .grid
                .get_or_insert_with(|| FreeSpaceGrid::new(&self.config, checker));
            let min_distance = self.config.tracking_min_goal_distance;
            if let Ok(goal) = sample_goal(
                &self.config,
                checker,
                grid,
                agent,
                min_distance,
                &mut self.rng,
            ) {
                self.scene.goal = goal;
            }
        }
        // The bonus is paid for a goal reached and re-drawn, so a goal that stays (no goal
        // far enough is reachable from where the agent is) does not pay at every step on it,
        // and the goals paid are the goals the state sequence shows re-drawn.
        let reward = self.reward(before, agent, held, self.scene.goal != held);
        Transition {
            reward,
            collisions: touched.count_ones(),
            contact_events: (touched & !std::mem::replace(&mut self.touched_before, touched))
                .count_ones(),
            terminated: false,
            truncated: self.elapsed >= self.config.horizon,
        }
    }

    fn elapsed(&self) -> usize {
        self.elapsed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(task: NavigationTask, seed: u64) -> NavigationEnv {
        NavigationEnv::new(Arc::new(NavigationConfig::default()), task, seed).unwrap()
    }

    /// The agent at the origin, `goal`, and four small boxes out of the way in one corner.
    fn open_scene(goal: [f32; 2]) -> Scene {
        open_scene_at(goal, [0.0, 0.0])
    }

    /// `open_scene` with the agent at `agent`.
    fn open_scene_at(goal: [f32; 2], agent: [f32; 2]) -> Scene {
        let corner = BoxObstacle {
            center: [0.1, 0.1],
            yaw: 0.0,
            side: 0.02,
        };
        Scene {
            obstacles: vec![corner; 4],
            goal,
            agent,
        }
    }

    #[test]
    fn same_seed_same_episode() {
        let run = |seed| {
            let mut e = env(NavigationTask::NavigationDynamic, seed);
            let mut states = Vec::new();
            for k in 0..30 {
                let a = [(k as f32 * 0.7).sin() * 0.3, (k as f32 * 0.3).cos() * 0.3];
                e.step(&a);
                let mut s = vec![0.0; 24];
                e.observe(&mut s);
                states.extend(s);
            }
            states
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
    }

    #[test]
    fn static_task_keeps_its_layout_dynamic_task_redraws_it() {
        let mut s = env(NavigationTask::NavigationStatic, 1);
        let first = s.scene().obstacles;
        s.reset(Some(99)).unwrap();
        assert_eq!(s.scene().obstacles, first);
        let mut d = env(NavigationTask::NavigationDynamic, 1);
        let first = d.scene().obstacles;
        d.reset(None).unwrap();
        assert_ne!(d.scene().obstacles, first);
    }

    #[test]
    fn tracking_redraws_a_reached_goal_and_horizon_truncates() {
        let cfg = NavigationConfig::default();
        let mut e = env(NavigationTask::Tracking, 5);
        e.reset_to_scene(open_scene([0.004, 0.0]), None).unwrap();
        let t = e.step(&[0.2, 0.0]);
        let closed = 0.004 / cfg.position_scale();
        assert!(
            (t.reward - (cfg.tracking_goal_bonus + closed)).abs() < 1e-3,
            "reached: {}",
            t.reward
        );
        assert_ne!(e.scene().goal, [0.004, 0.0], "goal re-drawn");
        let mut last = t;
        for _ in 1..cfg.horizon {
            last = e.step(&[0.0, 0.0]);
        }
        assert!(last.truncated && !last.terminated);
        assert_eq!(e.elapsed(), cfg.horizon);
    }

    /// A goal that cannot be re-drawn (here: the agent sealed in a corner pocket by two
    /// boxes, so no goal far enough is reachable) stays and pays no bonus, however long the
    /// agent sits on it: the bonus counts goals re-drawn.
    #[test]
    fn a_goal_that_stays_pays_no_bonus() {
        let cfg = NavigationConfig::default();
        let wall = |center| BoxObstacle {
            center,
            yaw: 0.0,
            side: 0.06,
        };
        let mut scene = open_scene_at([-0.108, -0.108], [-0.107, -0.107]);
        scene.obstacles[0] = wall([-0.06, -0.095]);
        scene.obstacles[1] = wall([-0.095, -0.06]);
        let mut e = env(NavigationTask::Tracking, 5);
        e.reset_to_scene(scene, None).unwrap();
        let mut total = 0.0;
        for _ in 0..20 {
            total += e.step(&[0.0, 0.0]).reward;
        }
        assert_eq!(e.scene().goal, [-0.108, -0.108], "the goal stays");
        let closed = (distance([-0.107, -0.107], [-0.108, -0.108])
            - distance(e.agent(), [-0.108, -0.108]))
            / cfg.position_scale();
        assert!((total - closed).abs() < 1e-4, "no bonus: {total}");
    }

    /// Tracking pays the distance closed and the goals reached, nothing for hovering:
    /// a path that leaves its start and comes back without reaching the goal earns 0.
    #[test]
    fn tracking_pays_progress_and_reaching_not_hovering() {
        let mut e = env(NavigationTask::Tracking, 5);
        e.reset_to_scene(open_scene([0.05, 0.0]), None).unwrap();
        let mut total = 0.0;
        for k in 0..40 {
            // Out towards the goal, stop 20 mm short of it (outside the reach radius), back.
            let v = if k < 5 {
                0.3
            } else if k < 20 {
                0.0
            } else if k < 25 {
                -0.3
            } else {
                0.0
            };
            let t = e.step(&[v, 0.0]);
            assert!(
                t.reward.abs() < 0.06,
                "one step closes at most 6 mm: {}",
                t.reward
            );
            total += t.reward;
        }
        assert_eq!(e.scene().goal, [0.05, 0.0], "not reached");
        assert!(total.abs() < 1e-4, "a closed loop earns nothing: {total}");
        // Navigation's reward is the target density of the state reached, whatever the path.
        let mut n = env(NavigationTask::NavigationDynamic, 5);
        n.reset_to_scene(open_scene([0.0, 0.0]), None).unwrap();
        assert!((n.step(&[0.0, 0.0]).reward - 1.0).abs() < 1e-6);
    }
}
