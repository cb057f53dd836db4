//! One vector environment over every family (the pattern of `tokenizers`' `ModelWrapper`):
//! a binding written once against [`AnyVecEnv`] serves every family.

use std::sync::Arc;

use crate::balls::Balls;
use crate::navigation::Navigation;
use crate::{
    BatchTransition, ExampleKind, ExampleSet, Family, FamilyEnv, SceneArrays, SimError, SimResult,
    StateLayout, VecEnv,
};

/// Runs `$body` with `$env` bound to the [`VecEnv`] inside an [`AnyVecEnv`] (by reference
/// or by mutable reference, as `$value` is), whatever its family. `$family` names the
/// family type inside `$body`.
#[macro_export]
macro_rules! with_family_env {
    ($value:expr, $env:ident, $family:ident => $body:expr) => {
        match $value {
            $crate::AnyVecEnv::Navigation($env) => {
                #[allow(unused)]
                type $family = $crate::navigation::Navigation;
                $body
            }
            $crate::AnyVecEnv::Balls($env) => {
                #[allow(unused)]
                type $family = $crate::balls::Balls;
                $body
            }
        }
    };
}

/// Runs `$body` with `$family` naming the family type whose name is `$name`; evaluates to
/// `Err(SimError::UnknownTask)`-style errors for unknown names through `$unknown`.
macro_rules! with_family_named {
    ($name:expr, $family:ident => $body:expr) => {
        match $name {
            n if n == Navigation::NAME => {
                type $family = Navigation;
                $body
            }
            n if n == Balls::NAME => {
                type $family = Balls;
                $body
            }
            other => Err(unknown_family(other)),
        }
    };
}

/// The public names of every family.
pub const FAMILIES: &[&str] = &[Navigation::NAME, Balls::NAME];

fn unknown_family(name: &str) -> SimError {
    SimError::UnknownTask {
        name: name.to_string(),
        known: format!("families {}", FAMILIES.join(", ")),
    }
}

/// `(family, task)` names of every task of every family, in the paper's order.
pub fn all_tasks() -> Vec<(&'static str, &'static str)> {
    fn of<F: Family>() -> impl Iterator<Item = (&'static str, &'static str)> {
        F::tasks().iter().map(|t| (F::NAME, F::task_name(*t)))
    }
    of::<Navigation>().chain(of::<Balls>()).collect()
}

/// The family a task belongs to.
pub fn family_of(task: &str) -> SimResult<&'static str> {
    all_tasks()
        .into_iter()
        .find(|(_, t)| *t == task)
        .map(|(f, _)| f)
        .ok_or_else(|| SimError::UnknownTask {
            name: task.to_string(),
            known: all_tasks()
                .iter()
                .map(|(_, t)| *t)
                .collect::<Vec<_>>()
                .join(", "),
        })
}

/// A task's constants, with the default configuration of its family.
pub fn task_config(task: &str) -> SimResult<Vec<(&'static str, f64)>> {
    with_family_named!(family_of(task)?, F => {
        let t = F::task_from_name(task)?;
        Ok(F::config_entries(&<F as Family>::Config::default(), t))
    })
}

/// The support examples drawn per shared condition in `task`'s family
/// ([`Family::SUPPORT_GROUP`]).
pub fn task_support_group(task: &str) -> SimResult<usize> {
    with_family_named!(family_of(task)?, F => Ok(F::SUPPORT_GROUP))
}

/// A task's state layout, with the default configuration of its family.
pub fn task_layout(task: &str) -> SimResult<StateLayout> {
    with_family_named!(family_of(task)?, F => {
        let t = F::task_from_name(task)?;
        Ok(F::layout(&<F as Family>::Config::default(), t))
    })
}

/// `count` examples of `kind` for `task`, with its family's default configuration.
pub fn sample_examples(
    task: &str,
    kind: ExampleKind,
    count: usize,
    seed: u64,
) -> SimResult<ExampleSet> {
    with_family_named!(family_of(task)?, F => {
        let t = F::task_from_name(task)?;
        let config = <F as Family>::Config::default();
        F::examples(&config, t, kind, count, seed)
    })
}

/// Decodes normalised states (`N × d`) of `task` into scenes, as named arrays.
pub fn decode_states(task: &str, states: &[f32]) -> SimResult<SceneArrays> {
    with_family_named!(family_of(task)?, F => {
        let t = F::task_from_name(task)?;
        let config = <F as Family>::Config::default();
        let d = F::layout(&config, t).dim();
        if !states.len().is_multiple_of(d) {
            return Err(SimError::shape("states", format!("(N, {d})"), states.len()));
        }
        let scenes: Vec<_> = states.chunks_exact(d).map(|row| F::decode(&config, row)).collect();
        Ok(F::scenes_to_arrays(&scenes))
    })
}

/// A batch of environments of one task of any family.
pub enum AnyVecEnv {
    /// Navigation and Tracking.
    Navigation(VecEnv<crate::navigation::NavigationEnv>),
    /// Ball Rearrangement (Circling, Clustering, Circling + Clustering).
    Balls(VecEnv<crate::balls::BallEnv>),
}

fn build<F: Family>(task: &str, num_envs: usize, seed: u64) -> SimResult<VecEnv<F::Env>> {
    let t = F::task_from_name(task)?;
    if num_envs == 0 {
        return Err(SimError::out_of_range("num_envs", ">= 1", 0));
    }
    let config = Arc::new(F::Config::default());
    let watch = crate::interrupt::Watch::start();
    let envs = (0..num_envs as u64)
        .map(|i| {
            watch.check()?;
            F::new_env(config.clone(), t, seed.wrapping_add(i))
        })
        .collect::<SimResult<Vec<_>>>()?;
    VecEnv::new(envs)
}

impl AnyVecEnv {
    /// `num_envs` environments of `task` with the family's default configuration;
    /// environment `i` is seeded with `seed + i`.
    pub fn new(task: &str, num_envs: usize, seed: u64) -> SimResult<Self> {
        match family_of(task)? {
            f if f == Navigation::NAME => Ok(AnyVecEnv::Navigation(build::<Navigation>(
                task, num_envs, seed,
            )?)),
            f if f == Balls::NAME => Ok(AnyVecEnv::Balls(build::<Balls>(task, num_envs, seed)?)),
            other => Err(unknown_family(other)),
        }
    }

    /// The family's name.
    pub fn family(&self) -> &'static str {
        with_family_env!(self, _e, F => F::NAME)
    }

    /// The names of the arrays that describe this family's scenes.
    pub fn scene_array_names(&self) -> &'static [&'static str] {
        with_family_env!(self, _e, F => F::SCENE_ARRAYS)
    }

    /// The Navigation batch, if this is one (for the planners that need its geometry).
    pub fn as_navigation_mut(&mut self) -> Option<&mut VecEnv<crate::navigation::NavigationEnv>> {
        if let AnyVecEnv::Navigation(e) = self {
            Some(e)
        } else {
            None
        }
    }

    /// The Ball Rearrangement batch, if this is one.
    pub fn as_balls_mut(&mut self) -> Option<&mut VecEnv<crate::balls::BallEnv>> {
        if let AnyVecEnv::Balls(e) = self {
            Some(e)
        } else {
            None
        }
    }

    /// Number of environments `B`.
    pub fn num_envs(&self) -> usize {
        with_family_env!(self, e, F => e.num_envs())
    }

    /// The state layout shared by the batch.
    pub fn layout(&self) -> &StateLayout {
        with_family_env!(self, e, F => e.layout())
    }

    /// Dimension of one action.
    pub fn action_dim(&self) -> usize {
        with_family_env!(self, e, F => e.action_dim())
    }

    /// Steps taken in each environment's current episode.
    pub fn elapsed(&self) -> Vec<usize> {
        use crate::Environment;
        with_family_env!(self, e, F => e.envs().iter().map(|x| x.elapsed()).collect())
    }

    /// See [`VecEnv::reset`].
    pub fn reset(&mut self, mask: Option<&[bool]>, seeds: Option<&[u64]>) -> SimResult<()> {
        with_family_env!(self, e, F => e.reset(mask, seeds))
    }

    /// All states, `B × d`.
    pub fn states(&self) -> Vec<f32> {
        with_family_env!(self, e, F => e.states())
    }

    /// See [`VecEnv::step_where`].
    pub fn step_where(
        &mut self,
        actions: &[f32],
        active: Option<&[bool]>,
    ) -> SimResult<BatchTransition> {
        with_family_env!(self, e, F => e.step_where(actions, active))
    }

    /// The current scenes as named arrays.
    pub fn scenes(&self) -> SceneArrays {
        with_family_env!(self, e, F => {
            let scenes: Vec<_> = e.envs().iter().map(|x| x.scene()).collect();
            F::scenes_to_arrays(&scenes)
        })
    }

    /// Starts every environment in the scenes given as named arrays (one per environment),
    /// each validated; `seeds` re-seeds each environment's stream. An invalid scene is
    /// named by its index.
    pub fn reset_to_scenes(
        &mut self,
        arrays: &SceneArrays,
        seeds: Option<&[u64]>,
    ) -> SimResult<()> {
        let b = self.num_envs();
        if let Some(s) = seeds
            && s.len() != b
        {
            return Err(SimError::shape("seeds", format!("({b},)"), s.len()));
        }
        with_family_env!(self, e, F => {
            let scenes = F::scenes_from_arrays(arrays, b)?;
            for (i, (env, scene)) in e.envs_mut().iter_mut().zip(scenes).enumerate() {
                env.reset_to_scene(scene, seeds.map(|s| s[i])).map_err(|err| match err {
                    SimError::InvalidScene(msg) => SimError::InvalidScene(format!("scene {i}: {msg}")),
                    other => other,
                })?;
            }
            Ok(())
        })
    }
}
