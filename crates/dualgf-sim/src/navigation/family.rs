//! Navigation and Tracking as a [`Family`].

use std::sync::Arc;

use super::{
    BoxObstacle, NavigationConfig, NavigationEnv, NavigationTask, Scene, encoding, samplers,
};
use crate::family::{ArrayValues, NamedArray};
use crate::{ExampleKind, ExampleSet, Family, SceneArrays, SimError, SimResult, StateLayout};

/// Values per box row in scene arrays: `[x, y, yaw, side]` (metres, radians).
pub const BOX_ROW: usize = 4;

/// The Navigation / Tracking family (App. A.1).
pub struct Navigation;

impl Family for Navigation {
    type Config = NavigationConfig;
    type Task = NavigationTask;
    type Env = NavigationEnv;

    const NAME: &'static str = "navigation";

    const SCENE_ARRAYS: &'static [&'static str] = &["agents", "goals", "obstacles"];

    /// App. A.1: 1000 agents per layout (200 layouts).
    const SUPPORT_GROUP: usize = 1000;

    fn tasks() -> &'static [NavigationTask] {
        &NavigationTask::ALL
    }

    fn task_name(task: NavigationTask) -> &'static str {
        task.name()
    }

    fn config_entries(
        config: &NavigationConfig,
        _task: NavigationTask,
    ) -> Vec<(&'static str, f64)> {
        config.entries()
    }

    fn layout(config: &NavigationConfig, _task: NavigationTask) -> StateLayout {
        encoding::layout(config)
    }

    fn new_env(
        config: Arc<NavigationConfig>,
        task: NavigationTask,
        seed: u64,
    ) -> SimResult<NavigationEnv> {
        NavigationEnv::new(config, task, seed)
    }

    /// Layouts are random for every task, so one target field serves all three; both
    /// support procedures draw the same examples (A.1's rejection sampling is uniform).
    fn examples(
        config: &NavigationConfig,
        task: NavigationTask,
        kind: ExampleKind,
        count: usize,
        seed: u64,
    ) -> SimResult<ExampleSet> {
        match kind {
            ExampleKind::Initial => samplers::initial_states(config, task, count, seed),
            ExampleKind::Target => samplers::target_examples(config, count, seed),
            ExampleKind::Support { group, .. } if group == 0 || !count.is_multiple_of(group) => {
                Err(SimError::out_of_range(
                    "count",
                    &format!("a positive multiple of the examples per layout ({group})"),
                    count,
                ))
            }
            ExampleKind::Support { group, .. } => {
                samplers::support_examples(config, count / group, group, seed)
            }
        }
    }

    /// `agents (B, 2)`, `goals (B, 2)` and `obstacles (B, n, 4)` rows `[x, y, yaw, side]`.
    fn scenes_to_arrays(scenes: &[Scene]) -> SceneArrays {
        let b = scenes.len();
        let n = scenes.first().map_or(0, |s| s.obstacles.len());
        let f32s = |name, shape, values| NamedArray {
            name,
            shape,
            values: ArrayValues::F32(values),
        };
        SceneArrays {
            arrays: vec![
                f32s(
                    "agents",
                    vec![b, 2],
                    scenes.iter().flat_map(|s| s.agent).collect(),
                ),
                f32s(
                    "goals",
                    vec![b, 2],
                    scenes.iter().flat_map(|s| s.goal).collect(),
                ),
                f32s(
                    "obstacles",
                    vec![b, n, BOX_ROW],
                    scenes
                        .iter()
                        .flat_map(|s| s.obstacles.iter())
                        .flat_map(|o| [o.center[0], o.center[1], o.yaw, o.side])
                        .collect(),
                ),
            ],
        }
    }

    fn scenes_from_arrays(arrays: &SceneArrays, batch: usize) -> SimResult<Vec<Scene>> {
        let (agents, _) = arrays.f32s("agents", &[Some(batch), Some(2)])?;
        let (goals, _) = arrays.f32s("goals", &[Some(batch), Some(2)])?;
        let (obstacles, shape) = arrays.f32s("obstacles", &[Some(batch), None, Some(BOX_ROW)])?;
        let n = shape[1];
        Ok((0..batch)
            .map(|i| Scene {
                agent: [agents[2 * i], agents[2 * i + 1]],
                goal: [goals[2 * i], goals[2 * i + 1]],
                obstacles: obstacles[BOX_ROW * n * i..BOX_ROW * n * (i + 1)]
                    .chunks_exact(BOX_ROW)
                    .map(|o| BoxObstacle {
                        center: [o[0], o[1]],
                        yaw: o[2],
                        side: o[3],
                    })
                    .collect(),
            })
            .collect())
    }

    fn decode(config: &NavigationConfig, state: &[f32]) -> Scene {
        encoding::decode(config, state)
    }
}
