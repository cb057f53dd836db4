//! One vector environment over every family (the pattern of `tokenizers`' `ModelWrapper`):
//! a binding written once against [`AnyVecEnv`] serves every family.

use std::sync::Arc;

use crate::{
    BatchTransition, ExampleKind, ExampleSet, Family, FamilyEnv, SceneArrays, SimError, SimResult,
    StateLayout, VecEnv,
};

/// The one table of families: each family's variant of [`AnyVecEnv`], its [`Family`] type,
/// its environment type, and the name of the accessor of a batch of it. Passes the table to
/// the macro `$callback`, after the tokens given in brackets. A new family is one line here
/// (and its name in the Python registry).
#[doc(hidden)]
#[macro_export]
macro_rules! family_table {
    ($callback:ident [$($args:tt)*]) => {
        $crate::$callback! {
            [$($args)*]
            Navigation: $crate::navigation::Navigation, $crate::navigation::NavigationEnv,
                as_navigation_mut;
            Balls: $crate::balls::Balls, $crate::balls::BallEnv, as_balls_mut;
            Rooms: $crate::rooms::Rooms, $crate::rooms::RoomEnv, as_rooms_mut;
        }
    };
}

/// Runs `$body` with `$env` bound to the [`VecEnv`] inside an [`AnyVecEnv`] (by reference
/// or by mutable reference, as `$value` is), whatever its family. `$family` names the
/// family type inside `$body`.
#[macro_export]
macro_rules! with_family_env {
    ($value:expr, $env:ident, $family:ident => $body:expr) => {
        $crate::family_table!(__with_family_env [$value, $env, $family, $body])
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __with_family_env {
    ([$value:expr, $env:ident, $family:ident, $body:expr]
     $($variant:ident: $ty:ty, $env_ty:ty, $accessor:ident;)*) => {
        match $value {
            $(
                $crate::AnyVecEnv::$variant($env) => {
                    #[allow(unused)]
                    type $family = $ty;
                    $body
                }
            )*
        }
    };
}

/// Runs `$body` with `$family` naming the family type whose name is `$name`; an unknown
/// name is an [`SimError::UnknownTask`].
macro_rules! with_family_named {
    ($name:expr, $family:ident => $body:expr) => {
        $crate::family_table!(__with_family_named [$name, $family, $body])
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __with_family_named {
    ([$name:expr, $family:ident, $body:expr]
     $($variant:ident: $ty:ty, $env_ty:ty, $accessor:ident;)*) => {
        match $name {
            $(
                n if n == <$ty as $crate::Family>::NAME => {
                    type $family = $ty;
                    $body
                }
            )*
            other => Err(unknown_family(other)),
        }
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __define_any_vec_env {
    ([] $($variant:ident: $ty:ty, $env_ty:ty, $accessor:ident;)*) => {
        /// A batch of environments of one task of any family.
        pub enum AnyVecEnv {
            $(
                #[doc = concat!("A batch of the `", stringify!($variant), "` family.")]
                $variant(VecEnv<$env_ty>),
            )*
        }

        /// The public names of every family.
        pub const FAMILIES: &[&str] = &[$(<$ty as Family>::NAME),*];

        /// `(family, task)` names of every task of every family, in the paper's order.
        pub fn all_tasks() -> Vec<(&'static str, &'static str)> {
            fn of<F: Family>() -> impl Iterator<Item = (&'static str, &'static str)> {
                F::tasks().iter().map(|t| (F::NAME, F::task_name(*t)))
            }
            std::iter::empty()$(.chain(of::<$ty>()))*.collect()
        }

        impl AnyVecEnv {
            /// `num_envs` environments of `task` with the family's default configuration;
            /// environment `i` is seeded with `seed + i`.
            pub fn new(task: &str, num_envs: usize, seed: u64) -> SimResult<Self> {
                match family_of(task)? {
                    $(
                        f if f == <$ty as Family>::NAME => {
                            Ok(AnyVecEnv::$variant(build::<$ty>(task, num_envs, seed)?))
                        }
                    )*
                    other => Err(unknown_family(other)),
                }
            }

            $(
                #[doc = concat!("The batch, if it is of the `", stringify!($variant),
                                "` family (for what only that family has).")]
                pub fn $accessor(&mut self) -> Option<&mut VecEnv<$env_ty>> {
                    #[allow(irrefutable_let_patterns)]
                    if let AnyVecEnv::$variant(e) = self { Some(e) } else { None }
                }
            )*
        }
    };
}

family_table!(__define_any_vec_env []);

fn unknown_family(name: &str) -> SimError {
    SimError::UnknownTask {
        name: name.to_string(),
        known: format!("families {}", FAMILIES.join(", ")),
    }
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
    /// The family's name.
    pub fn family(&self) -> &'static str {
        with_family_env!(self, _e, F => F::NAME)
    }

    /// The names of the arrays that describe this family's scenes.
    pub fn scene_array_names(&self) -> &'static [&'static str] {
        with_family_env!(self, _e, F => F::SCENE_ARRAYS)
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
