//! Task families: tasks that share one world, one scene type, one state layout rule and
//! one set of samplers (Navigation / Tracking; Ball Rearrangement; ...).
//!
//! A family is a type implementing [`Family`]; its environment implements [`FamilyEnv`].
//! Everything a binding or a generic planner needs goes through these two traits, so that
//! adding a family adds one module and one variant of [`crate::AnyVecEnv`], not a copy
//! of every binding.

use std::sync::Arc;

use crate::{Environment, ExampleSet, SimError, SimResult, StateLayout};

/// Values of a [`SceneArrays`] entry.
#[derive(Debug, Clone, PartialEq)]
pub enum ArrayValues {
    /// Real values (positions in metres, angles in radians, sizes).
    F32(Vec<f32>),
    /// Integer labels (ball classes).
    I64(Vec<i64>),
}

impl ArrayValues {
    /// Number of values.
    pub fn len(&self) -> usize {
        match self {
            ArrayValues::F32(v) => v.len(),
            ArrayValues::I64(v) => v.len(),
        }
    }

    /// Whether there are no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One named array of a batch of scenes, row-major, the batch first.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedArray {
    /// Name (`agents`, `goals`, `obstacles`, `positions`, `classes`, ...).
    pub name: &'static str,
    /// Shape, starting with the batch size.
    pub shape: Vec<usize>,
    /// The values.
    pub values: ArrayValues,
}

/// A batch of scenes as named arrays: the family-neutral form that crosses the Python
/// boundary (the bindings turn each entry into one numpy array and back).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SceneArrays {
    /// The arrays, in the family's documented order.
    pub arrays: Vec<NamedArray>,
}

impl SceneArrays {
    /// The array called `name`, or an error naming the family's expected arrays.
    pub fn get(&self, name: &str) -> SimResult<&NamedArray> {
        self.arrays.iter().find(|a| a.name == name).ok_or_else(|| {
            SimError::InvalidScene(format!(
                "scene arrays lack {name:?} (got {:?})",
                self.arrays.iter().map(|a| a.name).collect::<Vec<_>>()
            ))
        })
    }

    /// The real values of array `name`, checked to have shape `shape` (`None`: any size).
    pub fn f32s(&self, name: &str, shape: &[Option<usize>]) -> SimResult<(&[f32], Vec<usize>)> {
        let array = self.get(name)?;
        check_shape(array, shape)?;
        match &array.values {
            ArrayValues::F32(v) => Ok((v, array.shape.clone())),
            ArrayValues::I64(_) => Err(SimError::InvalidScene(format!(
                "scene array {name:?} must hold real values"
            ))),
        }
    }

    /// The integer values of array `name`, checked to have shape `shape`.
    pub fn i64s(&self, name: &str, shape: &[Option<usize>]) -> SimResult<(&[i64], Vec<usize>)> {
        let array = self.get(name)?;
        check_shape(array, shape)?;
        match &array.values {
            ArrayValues::I64(v) => Ok((v, array.shape.clone())),
            ArrayValues::F32(_) => Err(SimError::InvalidScene(format!(
                "scene array {name:?} must hold integers"
            ))),
        }
    }
}

fn check_shape(array: &NamedArray, shape: &[Option<usize>]) -> SimResult<()> {
    let fits = array.shape.len() == shape.len()
        && array
            .shape
            .iter()
            .zip(shape)
            .all(|(d, s)| s.is_none_or(|s| s == *d))
        && array.shape.iter().product::<usize>() == array.values.len();
    if fits {
        Ok(())
    } else {
        let expected: Vec<String> = shape
            .iter()
            .map(|s| s.map_or("N".to_string(), |n| n.to_string()))
            .collect();
        Err(SimError::shape(
            &format!("scene array {:?}", array.name),
            format!("({})", expected.join(", ")),
            format!("{:?}", array.shape),
        ))
    }
}

/// The task of `all` whose public name (`name(task)`) is `wanted`, or
/// [`SimError::UnknownTask`] listing every name of `all`, in order.
pub fn task_by_name<T: Copy>(all: &[T], name: fn(T) -> &'static str, wanted: &str) -> SimResult<T> {
    all.iter()
        .copied()
        .find(|&t| name(t) == wanted)
        .ok_or_else(|| SimError::UnknownTask {
            name: wanted.to_string(),
            known: all.iter().map(|&t| name(t)).collect::<Vec<_>>().join(", "),
        })
}

/// Which example set to draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExampleKind {
    /// States that look done.
    Target,
    /// Collision-free states, in groups of `group` sharing their condition.
    Support {
        /// Examples per shared condition (obstacle layout); 1 where there is none.
        group: usize,
        /// How they are drawn.
        procedure: SupportProcedure,
    },
    /// Initial states of episodes.
    Initial,
}

/// How support examples are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SupportProcedure {
    /// Uniform over the free space, as the paper defines support examples (§3). The
    /// default.
    #[default]
    Uniform,
    /// The paper's appendix procedure as written. Navigation's (A.1, rejection sampling) is
    /// uniform already, so it gives the same draws as `Uniform`; Ball Rearrangement's (A.2,
    /// uniform positions, then physics that removes overlaps) is not uniform: it piles
    /// pairs up at contact (see [`crate::balls::mixing`]).
    Paper,
}

impl SupportProcedure {
    /// The procedure named `name` (`"uniform"` or `"paper"`).
    pub fn from_name(name: &str) -> SimResult<Self> {
        match name {
            "uniform" => Ok(Self::Uniform),
            "paper" => Ok(Self::Paper),
            other => Err(SimError::out_of_range(
                "procedure",
                "'uniform' or 'paper'",
                format!("{other:?}"),
            )),
        }
    }
}

/// An environment of a family: a [`Environment`] whose episodes start from scenes.
pub trait FamilyEnv: Environment {
    /// The geometry of one episode, in SI units.
    type Scene: Clone + Send + Sync;

    /// The current scene (moving parts where they are now).
    fn scene(&self) -> Self::Scene;

    /// Starts an episode in `scene` (validated first); `seed` re-seeds the environment's
    /// stream for whatever the episode draws later.
    fn reset_to_scene(&mut self, scene: Self::Scene, seed: Option<u64>) -> SimResult<()>;
}

/// A task family.
pub trait Family: 'static {
    /// Every physical and task constant of the family.
    type Config: Default + Clone + Send + Sync + 'static;
    /// The tasks of the family.
    type Task: Copy + PartialEq + Send + Sync + std::fmt::Debug + 'static;
    /// The environment.
    type Env: FamilyEnv;

    /// The family's public name.
    const NAME: &'static str;

    /// The names of the arrays of [`Family::scenes_to_arrays`], in order.
    const SCENE_ARRAYS: &'static [&'static str];

    /// Support examples drawn per shared condition (an obstacle layout), the default group
    /// of [`ExampleKind::Support`]; 1 where states share no condition.
    const SUPPORT_GROUP: usize;

    /// Every task, in the paper's order.
    fn tasks() -> &'static [Self::Task];

    /// A task's public name.
    fn task_name(task: Self::Task) -> &'static str;

    /// Looks a task up by its public name.
    fn task_from_name(name: &str) -> SimResult<Self::Task> {
        task_by_name(Self::tasks(), Self::task_name, name)
    }

    /// Every constant as `(name, value)`, for metadata stored with examples and fields.
    fn config_entries(config: &Self::Config, task: Self::Task) -> Vec<(&'static str, f64)>;

    /// The state layout of `task`'s states.
    fn layout(config: &Self::Config, task: Self::Task) -> StateLayout;

    /// A new environment of `task`, reset with `seed`.
    fn new_env(config: Arc<Self::Config>, task: Self::Task, seed: u64) -> SimResult<Self::Env>;

    /// `count` examples of `kind` for `task`: initial states (state `i` is where an
    /// environment reset with `seed + i` starts), target examples (states that look done),
    /// or support examples of the family (collision-free states drawn in groups of `group`
    /// that share their condition: one obstacle layout per group in Navigation; families
    /// without such a condition take `group = 1`).
    fn examples(
        config: &Self::Config,
        task: Self::Task,
        kind: ExampleKind,
        count: usize,
        seed: u64,
    ) -> SimResult<ExampleSet>;

    /// A batch of scenes as named arrays.
    fn scenes_to_arrays(scenes: &[<Self::Env as FamilyEnv>::Scene]) -> SceneArrays;

    /// A batch of `batch` scenes from named arrays (shapes checked; validity is checked by
    /// [`FamilyEnv::reset_to_scene`]).
    fn scenes_from_arrays(
        arrays: &SceneArrays,
        batch: usize,
    ) -> SimResult<Vec<<Self::Env as FamilyEnv>::Scene>>;

    /// The scene a normalised state encodes.
    fn decode(config: &Self::Config, state: &[f32]) -> <Self::Env as FamilyEnv>::Scene;
}
