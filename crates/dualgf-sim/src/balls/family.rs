//! Ball Rearrangement as a [`Family`].

use std::sync::Arc;

use super::{BallConfig, BallEnv, BallScene, BallTask, encoding, samplers};
use crate::family::{ArrayValues, NamedArray};
use crate::{ExampleSet, Family, SceneArrays, SimError, SimResult, StateLayout};

/// The Ball Rearrangement family (App. A.2): Circling, Clustering, Circling + Clustering.
pub struct Balls;

impl Family for Balls {
    type Config = BallConfig;
    type Task = BallTask;
    type Env = BallEnv;

    const NAME: &'static str = "balls";

    const SCENE_ARRAYS: &'static [&'static str] = &["positions", "classes"];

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

    fn initial_states(
        config: &BallConfig,
        task: BallTask,
        count: usize,
        seed: u64,
    ) -> SimResult<ExampleSet> {
        samplers::initial_states(config, task, count, seed)
    }

    fn target_examples(
        config: &BallConfig,
        task: BallTask,
        count: usize,
        seed: u64,
    ) -> SimResult<ExampleSet> {
        samplers::target_examples(config, task, count, seed)
    }

    /// 30-ball states; balls have no shared condition, so `group` must be 1.
    fn support_examples(
        config: &BallConfig,
        count: usize,
        group: usize,
        seed: u64,
    ) -> SimResult<ExampleSet> {
        if group != 1 {
            return Err(SimError::out_of_range(
                "group",
                "1 (ball support examples share no condition)",
                group,
            ));
        }
        samplers::support_examples(config, count, seed)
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
