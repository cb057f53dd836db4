//! Ball Rearrangement as a [`Family`].

use std::sync::Arc;

use super::{BallConfig, BallEnv, BallScene, BallTask, encoding, samplers};
use crate::family::{ArrayValues, NamedArray};
use crate::{ExampleKind, ExampleSet, Family, SceneArrays, SimError, SimResult, StateLayout};

/// The Ball Rearrangement family (App. A.2): Circling, Clustering, Circling + Clustering.
pub struct Balls;

impl Family for Balls {
    type Config = BallConfig;
    type Task = BallTask;
    type Env = BallEnv;

    const NAME: &'static str = "balls";

    const SCENE_ARRAYS: &'static [&'static str] = &["positions", "classes"];

    /// App. A.2: every support example is a scene of its own.
    const SUPPORT_GROUP: usize = 1;

    fn tasks() -> &'static [BallTask] {
        &BallTask::ALL
    }

    fn task_name(task: BallTask) -> &'static str {
        task.name()
    }

    fn config_entries(config: &BallConfig, task: BallTask) -> Vec<(&'static str, f64)> {
        config.entries(task)
    }

    /// 21 balls for every task.
    fn layout(config: &BallConfig, _task: BallTask) -> StateLayout {
        encoding::layout(config.num_balls())
    }

    fn new_env(config: Arc<BallConfig>, task: BallTask, seed: u64) -> SimResult<BallEnv> {
        BallEnv::new(config, task, seed)
    }

    /// Support examples hold 30 balls and share no condition, so `group` must be 1.
    fn examples(
        config: &BallConfig,
        task: BallTask,
        kind: ExampleKind,
        count: usize,
        seed: u64,
    ) -> SimResult<ExampleSet> {
        match kind {
            ExampleKind::Initial => samplers::initial_states(config, task, count, seed),
            ExampleKind::Target => samplers::target_examples(config, task, count, seed),
            ExampleKind::Support { group, .. } if group != 1 => Err(SimError::out_of_range(
                "group",
                "1 (ball support examples share no condition)",
                group,
            )),
            ExampleKind::Support { procedure, .. } => {
                samplers::support_examples(config, count, procedure, seed)
            }
        }
    }

    /// `positions (B, n, 2)` in metres and `classes (B, n)` as integers.
    fn scenes_to_arrays(scenes: &[BallScene]) -> SceneArrays {
        let b = scenes.len();
        let n = scenes.first().map_or(0, |s| s.len());
        SceneArrays {
            arrays: vec![
                NamedArray {
                    name: "positions",
                    shape: vec![b, n, 2],
                    values: ArrayValues::F32(
                        scenes
                            .iter()
                            .flat_map(|s| s.positions.iter().flatten().copied())
                            .collect(),
                    ),
                },
                NamedArray {
                    name: "classes",
                    shape: vec![b, n],
                    values: ArrayValues::I64(
                        scenes
                            .iter()
                            .flat_map(|s| s.classes.iter().map(|&c| i64::from(c)))
                            .collect(),
                    ),
                },
            ],
        }
    }

    fn scenes_from_arrays(arrays: &SceneArrays, batch: usize) -> SimResult<Vec<BallScene>> {
        let (positions, shape) = arrays.f32s("positions", &[Some(batch), None, Some(2)])?;
        let n = shape[1];
        let (classes, _) = arrays.i64s("classes", &[Some(batch), Some(n)])?;
        if let Some(k) = classes.iter().position(|c| !(0..=255).contains(c)) {
            return Err(SimError::InvalidScene(format!(
                "scene {} ball {}: class {} is not a class label (0, 1, 2)",
                k / n.max(1),
                k % n.max(1),
                classes[k]
            )));
        }
        Ok((0..batch)
            .map(|i| BallScene {
                positions: positions[2 * n * i..2 * n * (i + 1)]
                    .chunks_exact(2)
                    .map(|p| [p[0], p[1]])
                    .collect(),
                classes: classes[n * i..n * (i + 1)]
                    .iter()
                    .map(|&c| c as u8)
                    .collect(),
            })
            .collect())
    }

    fn decode(config: &BallConfig, state: &[f32]) -> BallScene {
        encoding::decode(config, state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{
        AnyVecEnv, FamilyEnv, SupportProcedure, all_tasks, decode_states, family_of,
        sample_examples, task_config, task_layout,
    };

    #[test]
    fn the_family_is_registered() {
        for task in ["circling", "clustering", "circling-clustering"] {
            assert_eq!(family_of(task).unwrap(), "balls");
            assert!(all_tasks().contains(&("balls", task)));
            assert_eq!(task_layout(task).unwrap().dim(), 63);
        }
        let horizon = |task| {
            task_config(task)
                .unwrap()
                .into_iter()
                .find(|(k, _)| *k == "horizon")
                .unwrap()
                .1
        };
        assert_eq!(horizon("circling"), 100.0);
        assert_eq!(horizon("circling-clustering"), 300.0);
        assert!(crate::FAMILIES.contains(&"balls"));
    }

    #[test]
    fn a_vector_env_of_balls_steps_and_resets_to_scenes() {
        let mut env = AnyVecEnv::new("clustering", 4, 0).unwrap();
        assert_eq!(env.family(), "balls");
        assert_eq!(
            (env.num_envs(), env.action_dim(), env.layout().dim()),
            (4, 42, 63)
        );
        let out = env.step_where(&[0.1; 4 * 42], None).unwrap();
        assert_eq!(out.states.len(), 4 * 63);
        let scenes = env.scenes();
        assert_eq!(scenes.get("positions").unwrap().shape, vec![4, 21, 2]);
        assert_eq!(scenes.get("classes").unwrap().shape, vec![4, 21]);
        let before = env.states();
        env.step_where(&[0.2; 4 * 42], None).unwrap();
        env.reset_to_scenes(&scenes, None).unwrap();
        assert_eq!(env.states(), before);
        // A bad scene is named by its index.
        let mut bad = scenes.clone();
        if let ArrayValues::I64(c) = &mut bad.arrays[1].values {
            c[21 + 5] = 7;
        }
        let err = env.reset_to_scenes(&bad, None).unwrap_err().to_string();
        assert!(
            err.contains("scene 1") && err.contains("ball 5 has class 7"),
            "{err}"
        );
    }

    #[test]
    fn every_example_kind_can_be_sampled() {
        for task in ["circling", "clustering", "circling-clustering"] {
            let t = sample_examples(task, ExampleKind::Target, 3, 0).unwrap();
            let i = sample_examples(task, ExampleKind::Initial, 3, 0).unwrap();
            assert_eq!((t.count(), i.count(), t.layout.dim()), (3, 3, 63));
        }
        let s = sample_examples(
            "circling",
            ExampleKind::Support {
                group: 1,
                procedure: SupportProcedure::Uniform,
            },
            3,
            0,
        )
        .unwrap();
        assert_eq!((s.count(), s.layout.dim(), s.layout.objects), (3, 90, 30));
        let err = sample_examples(
            "circling",
            ExampleKind::Support {
                group: 2,
                procedure: SupportProcedure::Uniform,
            },
            4,
            0,
        );
        assert!(matches!(err, Err(SimError::OutOfRange { .. })), "{err:?}");
        let decoded = decode_states("clustering", &t_states()).unwrap();
        assert_eq!(decoded.get("positions").unwrap().shape, vec![2, 21, 2]);
    }

    fn t_states() -> Vec<f32> {
        sample_examples("clustering", ExampleKind::Target, 2, 5)
            .unwrap()
            .states
    }

    #[test]
    fn scene_arrays_round_trip() {
        let config = BallConfig::default();
        let envs: Vec<BallEnv> = (0..3)
            .map(|s| BallEnv::new(Arc::new(config.clone()), BallTask::Circling, s).unwrap())
            .collect();
        let scenes: Vec<BallScene> = envs.iter().map(|e| e.scene()).collect();
        let arrays = Balls::scenes_to_arrays(&scenes);
        assert_eq!(Balls::scenes_from_arrays(&arrays, 3).unwrap(), scenes);
        assert!(
            Balls::scenes_from_arrays(&arrays, 2).is_err(),
            "batch size checked"
        );
        let mut wrong = arrays.clone();
        wrong.arrays[1].values = ArrayValues::F32(vec![0.0; 63]);
        assert!(
            Balls::scenes_from_arrays(&wrong, 3).is_err(),
            "classes must be integers"
        );
        let mut negative = arrays.clone();
        if let ArrayValues::I64(c) = &mut negative.arrays[1].values {
            c[4] = -1;
        }
        let err = Balls::scenes_from_arrays(&negative, 3)
            .unwrap_err()
            .to_string();
        assert!(err.contains("scene 0 ball 4"), "{err}");
        // decode(encode(scene)) is the scene, up to rounding.
        let mut s = vec![0.0; 63];
        crate::Environment::observe(&envs[1], &mut s);
        let back = Balls::decode(&config, &s);
        assert_eq!(back.classes, scenes[1].classes);
        for (a, b) in back.positions.iter().zip(&scenes[1].positions) {
            assert!((a[0] - b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6);
        }
    }
}
