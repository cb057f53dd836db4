//! A test-only task family built as `docs/guides/adding-a-family.md` says, in miniature:
//! its constants, tasks, scene, state layout, environment, samplers and `Family`
//! implementation (what `crates/dualgf-sim/src/<name>/` holds), then driven through the
//! family-generic machinery a line in `family_table!` dispatches to: examples by kind, the
//! scene arrays that cross the Python boundary both ways, a seeded `VecEnv`, the DualGF loop
//! and the episode metrics. Nothing outside this file changes for it.
//!
//! The family: one disc on a rail `[-1, 1]` (metres) with its goal as the condition; its
//! reward is minus the distance to the goal.

use std::sync::Arc;

use dualgf_core::metrics::EpisodeMetrics;
mod common;

use dualgf_core::{DualGfConfig, FieldPair, run_dualgf};
use dualgf_sim::seeding::{Rng, reseed, stream};
use dualgf_sim::{
    ArrayValues, Environment, ExampleKind, ExampleSet, Family, FamilyEnv, NamedArray, SceneArrays,
    Segment, SimError, SimResult, StateLayout, Transition, VecEnv,
};
use rand::RngExt;

// --- config.rs: every constant, with its source (here: chosen for the test) -------------

/// The family's constants.
#[derive(Debug, Clone)]
struct RailConfig {
    /// Half length of the rail (m).
    half_length: f32,
    /// Control period (s).
    dt: f32,
    /// Spread of target examples around the goal (m).
    target_std: f32,
}

impl Default for RailConfig {
    fn default() -> Self {
        RailConfig {
            half_length: 1.0,
            dt: 0.1,
            target_std: 0.01,
        }
    }
}

// --- task.rs ---------------------------------------------------------------------------

/// The family's one task.
#[derive(Debug, Clone, Copy, PartialEq)]
enum RailTask {
    Reach,
}

// --- scene.rs: the scene type, checked --------------------------------------------------

/// One episode's geometry (m).
#[derive(Debug, Clone, Copy, PartialEq)]
struct RailScene {
    disc: f32,
    goal: f32,
}

impl RailScene {
    fn check(&self, config: &RailConfig) -> SimResult<()> {
        let inside = |x: f32| x.is_finite() && x.abs() <= config.half_length;
        if inside(self.disc) && inside(self.goal) {
            Ok(())
        } else {
            Err(SimError::InvalidScene(format!(
                "disc and goal must lie on the rail, got {self:?}"
            )))
        }
    }
}

// --- encoding.rs: the state layout and scene <-> state ----------------------------------

fn layout() -> StateLayout {
    StateLayout::new(
        vec![Segment::agent("disc", 1), Segment::condition("goal", 1)],
        1,
    )
    .expect("a valid layout")
}

fn encode(config: &RailConfig, scene: &RailScene) -> [f32; 2] {
    [
        scene.disc / config.half_length,
        scene.goal / config.half_length,
    ]
}

// --- env.rs: the environment -----------------------------------------------------------

struct RailEnv {
    config: Arc<RailConfig>,
    layout: StateLayout,
    scene: RailScene,
    rng: Rng,
    steps: usize,
}

impl RailEnv {
    fn draw_scene(&mut self) -> RailScene {
        let h = self.config.half_length;
        RailScene {
            disc: self.rng.random_range(-h..h),
            goal: self.rng.random_range(-h..h),
        }
    }
}

impl Environment for RailEnv {
    fn layout(&self) -> &StateLayout {
        &self.layout
    }

    fn action_dim(&self) -> usize {
        1
    }

    fn reset(&mut self, seed: Option<u64>) -> SimResult<()> {
        reseed(&mut self.rng, seed);
        self.scene = self.draw_scene();
        self.steps = 0;
        Ok(())
    }

    fn observe(&self, out: &mut [f32]) {
        out.copy_from_slice(&encode(&self.config, &self.scene));
    }

    fn step(&mut self, action: &[f32]) -> Transition {
        let h = self.config.half_length;
        self.scene.disc = (self.scene.disc + action[0] * self.config.dt).clamp(-h, h);
        self.steps += 1;
        let distance = (self.scene.disc - self.scene.goal).abs();
        Transition {
            reward: -distance,
            collisions: 0,
            contact_events: 0,
            // Episodes run to the planner's horizon (a terminated one would be reset).
            terminated: false,
            truncated: false,
        }
    }

    fn elapsed(&self) -> usize {
        self.steps
    }
}

impl FamilyEnv for RailEnv {
    type Scene = RailScene;

    fn scene(&self) -> RailScene {
        self.scene
    }

    fn reset_to_scene(&mut self, scene: RailScene, seed: Option<u64>) -> SimResult<()> {
        scene.check(&self.config)?;
        reseed(&mut self.rng, seed);
        self.scene = scene;
        self.steps = 0;
        Ok(())
    }
}

// --- samplers.rs + family.rs: the `Family` implementation -------------------------------

/// Salts of the family's seeded streams (one per kind of draw).
const INITIAL_SALT: u64 = 1;
const TARGET_SALT: u64 = 2;
const SUPPORT_SALT: u64 = 3;

struct Rail;

impl Family for Rail {
    type Config = RailConfig;
    type Task = RailTask;
    type Env = RailEnv;

    const NAME: &'static str = "rail";
    const SCENE_ARRAYS: &'static [&'static str] = &["discs", "goals"];
    const SUPPORT_GROUP: usize = 1;

    fn tasks() -> &'static [RailTask] {
        &[RailTask::Reach]
    }

    fn task_name(_task: RailTask) -> &'static str {
        "rail-reach"
    }

    fn config_entries(config: &RailConfig, _task: RailTask) -> Vec<(&'static str, f64)> {
        vec![
            ("half_length", config.half_length.into()),
            ("dt", config.dt.into()),
        ]
    }

    fn layout(_config: &RailConfig, _task: RailTask) -> StateLayout {
        layout()
    }

    fn new_env(config: Arc<RailConfig>, _task: RailTask, seed: u64) -> SimResult<RailEnv> {
        let mut env = RailEnv {
            config,
            layout: layout(),
            scene: RailScene {
                disc: 0.0,
                goal: 0.0,
            },
            rng: stream(seed, INITIAL_SALT, 0),
            steps: 0,
        };
        env.reset(Some(seed))?;
        Ok(env)
    }

    fn examples(
        config: &RailConfig,
        task: RailTask,
        kind: ExampleKind,
        count: usize,
        seed: u64,
    ) -> SimResult<ExampleSet> {
        let h = config.half_length;
        let mut states = Vec::with_capacity(2 * count);
        for i in 0..count as u64 {
            let scene = match kind {
                ExampleKind::Initial => {
                    Self::new_env(Arc::new(config.clone()), task, seed + i)?.scene()
                }
                ExampleKind::Target => {
                    let mut rng = stream(seed, TARGET_SALT, i);
                    let goal = rng.random_range(-h..h);
                    let noise: f32 = rng.random_range(-1.0..1.0) * config.target_std;
                    RailScene {
                        disc: (goal + noise).clamp(-h, h),
                        goal,
                    }
                }
                ExampleKind::Support { group, .. } => {
                    if group != Self::SUPPORT_GROUP {
                        return Err(SimError::out_of_range("group", "1", group));
                    }
                    let mut rng = stream(seed, SUPPORT_SALT, i);
                    RailScene {
                        disc: rng.random_range(-h..h),
                        goal: rng.random_range(-h..h),
                    }
                }
            };
            states.extend_from_slice(&encode(config, &scene));
        }
        Ok(ExampleSet {
            layout: layout(),
            states,
        })
    }

    fn scenes_to_arrays(scenes: &[RailScene]) -> SceneArrays {
        let array = |name, values: Vec<f32>| NamedArray {
            name,
            shape: vec![values.len()],
            values: ArrayValues::F32(values),
        };
        SceneArrays {
            arrays: vec![
                array("discs", scenes.iter().map(|s| s.disc).collect()),
                array("goals", scenes.iter().map(|s| s.goal).collect()),
            ],
        }
    }

    fn scenes_from_arrays(arrays: &SceneArrays, batch: usize) -> SimResult<Vec<RailScene>> {
        let (discs, _) = arrays.f32s("discs", &[Some(batch)])?;
        let (goals, _) = arrays.f32s("goals", &[Some(batch)])?;
        Ok(discs
            .iter()
            .zip(goals)
            .map(|(&disc, &goal)| RailScene { disc, goal })
            .collect())
    }

    fn decode(config: &RailConfig, state: &[f32]) -> RailScene {
        RailScene {
            disc: state[0] * config.half_length,
            goal: state[1] * config.half_length,
        }
    }
}

// --- the tests -------------------------------------------------------------------------

/// A batch of `n` environments seeded `seed + i`, as `AnyVecEnv::new` builds one.
fn batch(n: u64, seed: u64) -> VecEnv<RailEnv> {
    let config = Arc::new(RailConfig::default());
    let envs = (0..n)
        .map(|i| Rail::new_env(config.clone(), RailTask::Reach, seed + i).unwrap())
        .collect();
    VecEnv::new(envs).unwrap()
}

/// The exact target score of the family's target examples, coarsely: towards the goal.
struct TowardsGoal;

impl FieldPair for TowardsGoal {
    type Error = ();

    fn evaluate(
        &mut self,
        states: &[f32],
        _batch: usize,
        target: &mut [f32],
        support: Option<&mut [f32]>,
    ) -> Result<(), ()> {
        for (g, row) in target.iter_mut().zip(states.chunks_exact(2)) {
            *g = row[1] - row[0];
        }
        if let Some(s) = support {
            s.fill(0.0);
        }
        Ok(())
    }
}

fn config() -> DualGfConfig {
    common::target_only_config(0.5)
}

#[test]
fn every_example_kind_has_the_family_layout_and_is_seeded() {
    let c = RailConfig::default();
    for kind in [
        ExampleKind::Initial,
        ExampleKind::Target,
        ExampleKind::Support {
            group: 1,
            procedure: Default::default(),
        },
    ] {
        let a = Rail::examples(&c, RailTask::Reach, kind, 50, 7).unwrap();
        let b = Rail::examples(&c, RailTask::Reach, kind, 50, 7).unwrap();
        assert_eq!(a.layout.signature(), "*disc:1,goal:1");
        assert_eq!(a.count(), 50);
        assert_eq!(a.states, b.states, "{kind:?} is not reproducible");
        assert!(a.states.iter().all(|x| x.abs() <= 1.0));
    }
    let target = Rail::examples(&c, RailTask::Reach, ExampleKind::Target, 50, 7).unwrap();
    assert!(
        target
            .states
            .chunks_exact(2)
            .all(|r| (r[0] - r[1]).abs() <= c.target_std + 1e-6)
    );
}

#[test]
fn initial_examples_are_where_seeded_environments_start() {
    let c = RailConfig::default();
    let initial = Rail::examples(&c, RailTask::Reach, ExampleKind::Initial, 4, 30).unwrap();
    let env = batch(4, 30);
    assert_eq!(env.states(), initial.states);
}

#[test]
fn scenes_cross_as_arrays_and_back() {
    let mut env = batch(3, 0);
    let scenes: Vec<RailScene> = env.envs().iter().map(|e| e.scene()).collect();
    let arrays = Rail::scenes_to_arrays(&scenes);
    let names: Vec<_> = arrays.arrays.iter().map(|a| a.name).collect();
    assert_eq!(names, Rail::SCENE_ARRAYS);
    assert_eq!(Rail::scenes_from_arrays(&arrays, 3).unwrap(), scenes);
    let c = RailConfig::default();
    for (row, scene) in env.states().chunks_exact(2).zip(&scenes) {
        assert_eq!(&Rail::decode(&c, row), scene);
    }
    // A scene off the rail is refused by the environment, not planned.
    let mut bad = scenes[1];
    bad.goal = 3.0;
    assert!(env.envs_mut()[1].reset_to_scene(bad, None).is_err());
    assert!(Rail::scenes_from_arrays(&arrays, 4).is_err());
}

#[test]
fn the_dualgf_loop_plans_the_family_and_its_episodes_are_scored() {
    const STEPS: usize = 60;
    let run = || run_dualgf(&mut batch(8, 100), &mut TowardsGoal, &config(), STEPS).unwrap();
    let record = run();
    assert_eq!(
        record.states,
        run().states,
        "the same seed gives the same rollout"
    );
    let last = &record.states[STEPS * 8 * 2..];
    // Each step moves the disc v_max·Δt (unit direction): it ends within one step of the goal.
    let step = config().v_max * RailConfig::default().dt;
    for row in last.chunks_exact(2) {
        assert!(
            (row[0] - row[1]).abs() <= step + 1e-5,
            "the disc ended at {row:?}"
        );
    }
    let summary = EpisodeMetrics::from_steps(&record.rewards, &record.collisions, 8).summary();
    assert_eq!(summary.episodes, 8);
    assert_eq!(summary.acn, 0.0);
    assert!(summary.trs.is_finite());
}
