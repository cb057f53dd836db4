//! Room Rearrangement as a [`Family`].

use std::sync::Arc;

use super::encoding::{self, MAX_OBJECTS};
use super::{Label, Room, RoomConfig, RoomEnv, RoomObject, samplers, task::RoomTask};
use crate::family::{ArrayValues, NamedArray};
use crate::{ExampleKind, ExampleSet, Family, SceneArrays, SimError, SimResult, StateLayout};

/// The Room Rearrangement family (App. A.3).
pub struct Rooms;

impl Family for Rooms {
    type Config = RoomConfig;
    type Task = RoomTask;
    type Env = RoomEnv;

    const NAME: &'static str = "rooms";

    /// `half_extents (B, 2)`, `counts (B,)`, `labels (B, 8)` (−1 past the count), `poses
    /// (B, 8, 3)` (`x, y, yaw`) and `sizes (B, 8, 2)` (width, depth); metres and radians.
    const SCENE_ARRAYS: &'static [&'static str] =
        &["half_extents", "counts", "labels", "poses", "sizes"];

    /// Support examples share no condition across rooms: one per group.
    const SUPPORT_GROUP: usize = 1;

    fn tasks() -> &'static [RoomTask] {
        &RoomTask::ALL
    }

    fn task_name(task: RoomTask) -> &'static str {
        task.name()
    }

    fn config_entries(config: &RoomConfig, _task: RoomTask) -> Vec<(&'static str, f64)> {
        vec![
            ("mass", config.mass.into()),
            ("friction", config.friction.into()),
            ("restitution", config.restitution.into()),
            ("dt", config.dt.into()),
            ("substeps", config.substeps as f64),
            ("v_max", config.v_max.into()),
            ("omega_max", config.omega_max.into()),
            ("horizon", config.horizon as f64),
            ("contact_tolerance", config.contact_tolerance.into()),
            ("shuffle_substeps", config.shuffle_substeps as f64),
            ("shuffle_linear_std", config.shuffle_linear_std.into()),
            ("shuffle_angular_std", config.shuffle_angular_std.into()),
        ]
    }

    fn layout(_config: &RoomConfig, _task: RoomTask) -> StateLayout {
        encoding::layout()
    }

    fn new_env(config: Arc<RoomConfig>, _task: RoomTask, seed: u64) -> SimResult<RoomEnv> {
        RoomEnv::new(config, seed)
    }

    fn examples(
        config: &RoomConfig,
        _task: RoomTask,
        kind: ExampleKind,
        count: usize,
        seed: u64,
    ) -> SimResult<ExampleSet> {
        match kind {
            ExampleKind::Initial => samplers::initial_states(config, count, seed),
            ExampleKind::Target => Ok(samplers::target_examples(count, seed)),
            ExampleKind::Support { group, .. } if group != 1 => Err(SimError::out_of_range(
                "group",
                "1 (room support examples share no condition)",
                group,
            )),
            ExampleKind::Support { .. } => samplers::support_examples(config, count, seed),
        }
    }

    fn scenes_to_arrays(rooms: &[Room]) -> SceneArrays {
        let (b, k) = (rooms.len(), MAX_OBJECTS);
        let (mut labels, mut poses, mut sizes) = (
            vec![-1i64; b * k],
            vec![0f32; b * k * 3],
            vec![0f32; b * k * 2],
        );
        for (i, room) in rooms.iter().enumerate() {
            for (j, o) in room.objects.iter().enumerate().take(k) {
                labels[i * k + j] = o.label.index() as i64;
                poses[(i * k + j) * 3..][..3].copy_from_slice(&[o.x, o.y, o.yaw]);
                sizes[(i * k + j) * 2..][..2].copy_from_slice(&[o.width, o.depth]);
            }
        }
        let array = |name, shape, values| NamedArray {
            name,
            shape,
            values,
        };
        SceneArrays {
            arrays: vec![
                array(
                    "half_extents",
                    vec![b, 2],
                    ArrayValues::F32(
                        rooms
                            .iter()
                            .flat_map(|r| [r.half_width, r.half_depth])
                            .collect(),
                    ),
                ),
                array(
                    "counts",
                    vec![b],
                    ArrayValues::I64(rooms.iter().map(|r| r.objects.len() as i64).collect()),
                ),
                array("labels", vec![b, k], ArrayValues::I64(labels)),
                array("poses", vec![b, k, 3], ArrayValues::F32(poses)),
                array("sizes", vec![b, k, 2], ArrayValues::F32(sizes)),
            ],
        }
    }

    fn scenes_from_arrays(arrays: &SceneArrays, batch: usize) -> SimResult<Vec<Room>> {
        let k = MAX_OBJECTS;
        let (half, _) = arrays.f32s("half_extents", &[Some(batch), Some(2)])?;
        let (counts, _) = arrays.i64s("counts", &[Some(batch)])?;
        let (labels, _) = arrays.i64s("labels", &[Some(batch), Some(k)])?;
        let (poses, _) = arrays.f32s("poses", &[Some(batch), Some(k), Some(3)])?;
        let (sizes, _) = arrays.f32s("sizes", &[Some(batch), Some(k), Some(2)])?;
        (0..batch)
            .map(|i| {
                let n = counts[i];
                if !(1..=k as i64).contains(&n) {
                    return Err(SimError::InvalidScene(format!(
                        "room {i}: a room holds 1 to {k} objects, got {n}"
                    )));
                }
                let objects = (0..n as usize)
                    .map(|j| {
                        let label = usize::try_from(labels[i * k + j])
                            .ok()
                            .and_then(Label::from_index)
                            .ok_or_else(|| {
                                SimError::InvalidScene(format!(
                                    "room {i} object {j}: label {} is not a class (0 to {})",
                                    labels[i * k + j],
                                    Label::ALL.len() - 1
                                ))
                            })?;
                        let p = &poses[(i * k + j) * 3..][..3];
                        let s = &sizes[(i * k + j) * 2..][..2];
                        Ok(RoomObject {
                            label,
                            x: p[0],
                            y: p[1],
                            yaw: p[2],
                            width: s[0],
                            depth: s[1],
                        })
                    })
                    .collect::<SimResult<Vec<_>>>()?;
                Ok(Room {
                    half_width: half[2 * i],
                    half_depth: half[2 * i + 1],
                    objects,
                })
            })
            .collect()
    }

    fn decode(_config: &RoomConfig, state: &[f32]) -> Room {
        encoding::decode(state)
    }
}
