//! The episode logic of the ball rearrangement tasks.

use std::sync::Arc;

use rand::{RngExt, SeedableRng};

use super::world::settle;
use super::{BallConfig, BallScene, BallTask, BallWorld, encoding};
use crate::seeding::{self, Rng};
use crate::{Environment, FamilyEnv, SimError, SimResult, StateLayout, Transition};

/// One ball rearrangement environment (21 balls, App. A.2).
///
/// A reset draws every ball uniformly in the arena and removes overlaps by simulation
/// ([`draw_initial_scene`]); a step sets every ball's velocity from the `2N`-dimensional
/// action and runs the physics sub-steps, counting the ball pairs that touched. Episodes
/// never terminate by themselves; they are truncated at the task's horizon.
pub struct BallEnv {
    config: Arc<BallConfig>,
    task: BallTask,
    layout: StateLayout,
    rng: Rng,
    classes: Vec<u8>,
    world: BallWorld,
    elapsed: usize,
}

impl BallEnv {
    /// A new environment, reset with `seed`.
    pub fn new(config: Arc<BallConfig>, task: BallTask, seed: u64) -> SimResult<Self> {
        config.validate()?;
        let mut rng = Rng::seed_from_u64(seed);
        let scene = draw_initial_scene(&config, config.num_balls(), &mut rng)?;
        let world = BallWorld::new(&config, &scene.positions, &scene.classes);
        Ok(BallEnv {
            layout: encoding::layout(config.num_balls()),
            config,
            task,
            rng,
            classes: scene.classes,
            world,
            elapsed: 0,
        })
    }

    /// The task.
    pub fn task(&self) -> BallTask {
        self.task
    }

    /// The configuration.
    pub fn config(&self) -> &BallConfig {
        &self.config
    }

    /// Ball centres, in metres.
    pub fn positions(&self) -> &[[f32; 2]] {
        self.world.positions()
    }

    /// Ball classes.
    pub fn classes(&self) -> &[u8] {
        &self.classes
    }

    /// The physics world.
    pub fn world(&self) -> &BallWorld {
        &self.world
    }

    fn start(&mut self, scene: BallScene) {
        self.world = BallWorld::new(&self.config, &scene.positions, &scene.classes);
        self.classes = scene.classes;
        self.elapsed = 0;
    }

    /// The reward of the state reached: 0 for now.
    ///
    /// This is the hook for a task reward; the pseudo-likelihood metrics of App. B.1 are
    /// computed separately by the planner core from the states.
    fn reward(&self) -> f32 {
        0.0
    }
}

/// `n` ball positions drawn as EbOR's random reset: each coordinate uniform in
/// `±wall_bound`, then clipped to `±position_scale` (so ≈ 8 % of coordinates land on the
/// clip line, as in the reference).
pub fn draw_uniform_positions(config: &BallConfig, n: usize, rng: &mut Rng) -> Vec<[f32; 2]> {
    let (b, s) = (config.wall_bound, config.position_scale());
    (0..n)
        .map(|_| {
            [
                rng.random_range(-b..=b).clamp(-s, s),
                rng.random_range(-b..=b).clamp(-s, s),
            ]
        })
        .collect()
}

/// An initial scene of `n` balls: uniform positions ([`draw_uniform_positions`]), classes
/// in class-major order, then overlap removal by simulation.
pub fn draw_initial_scene(config: &BallConfig, n: usize, rng: &mut Rng) -> SimResult<BallScene> {
    let classes = config.classes(n);
    let positions = settle(config, draw_uniform_positions(config, n, rng), &classes)?;
    Ok(BallScene { positions, classes })
}

impl FamilyEnv for BallEnv {
    type Scene = BallScene;

    /// The current scene, with every ball where it is now.
    fn scene(&self) -> BallScene {
        BallScene {
            positions: self.world.positions().to_vec(),
            classes: self.classes.clone(),
        }
    }

    /// Starts an episode in a given scene (validated first, never changed: overlapping
    /// balls are refused, not separated). It must hold as many balls as the layout.
    fn reset_to_scene(&mut self, scene: BallScene, seed: Option<u64>) -> SimResult<()> {
        scene.validate(&self.config)?;
        let n = self.config.num_balls();
        if scene.len() != n {
            return Err(SimError::InvalidScene(format!(
                "the scene has {} balls; this task's state layout has {n}",
                scene.len()
            )));
        }
        seeding::reseed(&mut self.rng, seed);
        self.start(scene);
        Ok(())
    }
}

impl Environment for BallEnv {
    fn layout(&self) -> &StateLayout {
        &self.layout
    }

    fn action_dim(&self) -> usize {
        2 * self.config.num_balls()
    }

    fn reset(&mut self, seed: Option<u64>) -> SimResult<()> {
        seeding::reseed(&mut self.rng, seed);
        let scene = draw_initial_scene(&self.config, self.config.num_balls(), &mut self.rng)?;
        self.start(scene);
        Ok(())
    }

    fn observe(&self, out: &mut [f32]) {
        encoding::encode(&self.config, self.world.positions(), &self.classes, out);
    }

    fn step(&mut self, action: &[f32]) -> Transition {
        let collisions = self.world.step(action);
        self.elapsed += 1;
        Transition {
            reward: self.reward(),
            collisions,
            contact_events: self.world.contact_events(),
            terminated: false,
            truncated: self.elapsed >= self.config.horizon(self.task),
        }
    }

    fn elapsed(&self) -> usize {
        self.elapsed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(task: BallTask, seed: u64) -> BallEnv {
        BallEnv::new(Arc::new(BallConfig::default()), task, seed).unwrap()
    }

    fn run(e: &mut BallEnv, steps: usize) -> (Vec<f32>, u32) {
        let mut states = Vec::new();
        let mut collisions = 0;
        for k in 0..steps {
            let a: Vec<f32> = (0..42)
                .map(|j| ((j * 5 + k) as f32 * 0.61).sin() * 0.3)
                .collect();
            collisions += e.step(&a).collisions;
            let mut s = vec![0.0; 63];
            e.observe(&mut s);
            states.extend(s);
        }
        (states, collisions)
    }

    #[test]
    fn same_seed_same_episode() {
        let (a, ca) = run(&mut env(BallTask::Clustering, 3), 30);
        let (b, cb) = run(&mut env(BallTask::Clustering, 3), 30);
        assert_eq!((a.clone(), ca), (b, cb));
        assert_ne!(a, run(&mut env(BallTask::Clustering, 4), 30).0);
        // reset(seed) starts where new(seed) does; a scene replays identically.
        let mut e = env(BallTask::Clustering, 9);
        e.reset(Some(3)).unwrap();
        let scene = e.scene();
        assert_eq!(run(&mut e, 30).0, a);
        e.reset_to_scene(scene, None).unwrap();
        assert_eq!(run(&mut e, 30).0, a);
    }

    #[test]
    fn episodes_are_truncated_at_the_task_horizon() {
        for (task, horizon) in [
            (BallTask::Circling, 100),
            (BallTask::CirclingClustering, 300),
        ] {
            let mut e = env(task, 0);
            assert_eq!(e.action_dim(), 42);
            assert_eq!(e.layout().dim(), 63);
            for k in 1..=horizon {
                let t = e.step(&[0.0; 42]);
                assert_eq!(t.truncated, k == horizon);
                assert!(!t.terminated);
                assert_eq!(t.reward, 0.0);
            }
            assert_eq!(e.elapsed(), horizon);
            e.reset(None).unwrap();
            assert_eq!(e.elapsed(), 0);
        }
    }

    #[test]
    fn user_scenes_are_validated_and_start_exactly_as_given() {
        let c = BallConfig::default();
        let mut e = env(BallTask::Circling, 0);
        let positions: Vec<[f32; 2]> = (0..21)
            .map(|i| [-0.25 + 0.06 * (i % 7) as f32, -0.2 + 0.1 * (i / 7) as f32])
            .collect();
        let scene = BallScene {
            positions: positions.clone(),
            classes: c.classes(21),
        };
        e.reset_to_scene(scene.clone(), Some(1)).unwrap();
        assert_eq!(e.scene(), scene);
        let mut bad = scene.clone();
        bad.positions[4] = [bad.positions[3][0] + 0.03, bad.positions[3][1]];
        let err = e.reset_to_scene(bad, None).unwrap_err().to_string();
        assert!(err.contains("balls 3 at") && err.contains("4 at"), "{err}");
        let mut bad = scene.clone();
        bad.positions[20] = [0.0, 0.4];
        let err = e.reset_to_scene(bad, None).unwrap_err().to_string();
        assert!(
            err.contains("ball 20") && err.contains("outside the walls"),
            "{err}"
        );
        let mut bad = scene.clone();
        bad.positions.pop();
        bad.classes.pop();
        let err = e.reset_to_scene(bad, None).unwrap_err().to_string();
        assert!(err.contains("20 balls") && err.contains("21"), "{err}");
        // A scene read back from a running episode is accepted.
        run(&mut e, 50);
        let now = e.scene();
        e.reset_to_scene(now, None).unwrap();
    }

    #[test]
    fn balls_driven_into_a_crowd_stay_apart_and_their_scenes_validate() {
        let c = BallConfig::default();
        let mut e = env(BallTask::Clustering, 2);
        let mut deepest = 0.0f32;
        for _ in 0..60 {
            // Every ball towards the centre: heavy red balls press light ones together.
            let a: Vec<f32> = e.positions().iter().flat_map(|p| [-p[0], -p[1]]).collect();
            e.step(&a);
            let (gap, _, _) =
                crate::balls::scene::closest_pair(e.positions(), c.ball_radius).unwrap();
            deepest = deepest.min(gap);
            e.scene().validate(&c).unwrap();
        }
        assert!(deepest > -c.scene_overlap_tolerance, "{deepest}");
    }
}
