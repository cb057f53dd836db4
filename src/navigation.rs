//! Bindings of the Navigation / Tracking simulation and samplers.

use std::sync::Arc;

use dualgf_sim::navigation::{
    BoxObstacle, NavigationConfig, NavigationEnv, NavigationTask, Scene, encoding, samplers,
};
use dualgf_sim::{Environment, ExampleSet, SimError, VecEnv};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::f32_array;
use crate::errors::{CoreError, CoreResult};

/// Registers this module's classes and functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NavigationVecEnv>()?;
    m.add_function(wrap_pyfunction!(navigation_tasks, m)?)?;
    m.add_function(wrap_pyfunction!(navigation_config, m)?)?;
    m.add_function(wrap_pyfunction!(navigation_layout, m)?)?;
    m.add_function(wrap_pyfunction!(sample_target_examples, m)?)?;
    m.add_function(wrap_pyfunction!(sample_support_examples, m)?)?;
    m.add_function(wrap_pyfunction!(sample_initial_states, m)?)?;
    m.add_function(wrap_pyfunction!(decode_states, m)?)?;
    m.add_function(wrap_pyfunction!(collision_free, m)?)?;
    Ok(())
}

fn task(name: &str) -> CoreResult<NavigationTask> {
    Ok(NavigationTask::from_name(name)?)
}

fn default_config() -> Arc<NavigationConfig> {
    Arc::new(NavigationConfig::default())
}

fn rows<'py>(py: Python<'py>, set: ExampleSet) -> Bound<'py, PyArray2<f32>> {
    let d = set.layout.dim();
    let n = set.count();
    Array2::from_shape_vec((n, d), set.states)
        .expect("an example set holds count × dim values")
        .into_pyarray(py)
}

/// The names of the navigation-world tasks.
#[pyfunction]
fn navigation_tasks() -> Vec<&'static str> {
    NavigationTask::ALL.map(|t| t.name()).to_vec()
}

/// The constants of the navigation world, as a dict of floats.
#[pyfunction]
fn navigation_config(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let dict = PyDict::new(py);
    for (name, value) in NavigationConfig::default().entries() {
        dict.set_item(name, value)?;
    }
    Ok(dict)
}

/// The state layout: `(agent_dim, [(block name, width), ...])`.
#[pyfunction]
fn navigation_layout() -> (usize, Vec<(String, usize)>) {
    let layout = encoding::layout(&NavigationConfig::default());
    (layout.agent_dim, layout.blocks)
}

/// Target examples `(count, d)`: random layouts and goals, agents near the goal.
#[pyfunction]
fn sample_target_examples(
    py: Python<'_>,
    count: usize,
    seed: u64,
) -> CoreResult<Bound<'_, PyArray2<f32>>> {
    let cfg = NavigationConfig::default();
    let set = py.detach(|| samplers::target_examples(&cfg, count, seed))?;
    Ok(rows(py, set))
}

/// Support examples `(num_layouts·per_layout, d)`: agents uniform over the free space.
#[pyfunction]
fn sample_support_examples(
    py: Python<'_>,
    num_layouts: usize,
    per_layout: usize,
    seed: u64,
) -> CoreResult<Bound<'_, PyArray2<f32>>> {
    let cfg = NavigationConfig::default();
    let set = py.detach(|| samplers::support_examples(&cfg, num_layouts, per_layout, seed))?;
    Ok(rows(py, set))
}

/// Initial states `(count, d)` of a task.
#[pyfunction]
fn sample_initial_states<'py>(
    py: Python<'py>,
    task_name: &str,
    count: usize,
    seed: u64,
) -> CoreResult<Bound<'py, PyArray2<f32>>> {
    let task = task(task_name)?;
    let cfg = NavigationConfig::default();
    let set = py.detach(|| samplers::initial_states(&cfg, task, count, seed))?;
    Ok(rows(py, set))
}

/// Scenes of a batch as arrays in metres: agents `(B, 2)`, goals `(B, 2)`, obstacles
/// `(B, n, 4)` with rows `[x, y, yaw, side]`.
fn scenes_dict<'py>(py: Python<'py>, scenes: &[Scene]) -> PyResult<Bound<'py, PyDict>> {
    let b = scenes.len();
    let n = scenes.first().map_or(0, |s| s.obstacles.len());
    let agents: Vec<f32> = scenes.iter().flat_map(|s| s.agent).collect();
    let goals: Vec<f32> = scenes.iter().flat_map(|s| s.goal).collect();
    let obstacles: Vec<f32> = scenes
        .iter()
        .flat_map(|s| s.obstacles.iter())
        .flat_map(|o| [o.center[0], o.center[1], o.yaw, o.side])
        .collect();
    let dict = PyDict::new(py);
    let shape_err = |_| pyo3::exceptions::PyRuntimeError::new_err("scene arrays have ragged sizes");
    dict.set_item(
        "agents",
        Array2::from_shape_vec((b, 2), agents)
            .map_err(shape_err)?
            .into_pyarray(py),
    )?;
    dict.set_item(
        "goals",
        Array2::from_shape_vec((b, 2), goals)
            .map_err(shape_err)?
            .into_pyarray(py),
    )?;
    dict.set_item(
        "obstacles",
        Array3::from_shape_vec((b, n, 4), obstacles)
            .map_err(shape_err)?
            .into_pyarray(py),
    )?;
    Ok(dict)
}

/// Decodes normalised states `(N, d)` into scenes in metres (see `NavigationVecEnv.scenes`).
#[pyfunction]
fn decode_states<'py>(py: Python<'py>, states: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
    let cfg = NavigationConfig::default();
    let d = encoding::layout(&cfg).dim();
    let view = f32_array("states", states, &[None, Some(d)])?;
    let flat = view.as_slice()?;
    let scenes: Vec<Scene> = flat
        .chunks_exact(d)
        .map(|row| encoding::decode(&cfg, row))
        .collect();
    scenes_dict(py, &scenes)
}

/// Whether the agent disc at each of `points` `(N, 2)` touches none of the boxes
/// `obstacles` `(n, 4)` (rows `[x, y, yaw, side]`) nor a wall; metres.
#[pyfunction]
fn collision_free<'py>(
    py: Python<'py>,
    obstacles: &Bound<'py, PyAny>,
    points: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<bool>>> {
    let cfg = NavigationConfig::default();
    let boxes = f32_array("obstacles", obstacles, &[None, Some(4)])?;
    let points = f32_array("points", points, &[None, Some(2)])?;
    let boxes: Vec<BoxObstacle> = boxes
        .as_slice()?
        .chunks_exact(4)
        .map(|o| BoxObstacle {
            center: [o[0], o[1]],
            yaw: o[2],
            side: o[3],
        })
        .collect();
    let checker = dualgf_sim::navigation::CollisionChecker::new(&cfg, &boxes);
    let free: Vec<bool> = points
        .as_slice()?
        .chunks_exact(2)
        .map(|p| checker.is_free([p[0], p[1]]))
        .collect();
    Ok(Array1::from(free).into_pyarray(py))
}

/// `B` Navigation / Tracking environments stepped together in Rust.
///
/// Environment `i` is seeded with `seed + i` (Gymnasium's convention for vector envs).
#[pyclass(name = "NavigationVecEnv", module = "dualgf._core")]
pub struct NavigationVecEnv {
    pub(crate) inner: VecEnv<NavigationEnv>,
    task: NavigationTask,
}

impl NavigationVecEnv {
    fn state_array<'py>(&self, py: Python<'py>, states: Vec<f32>) -> Bound<'py, PyArray2<f32>> {
        Array2::from_shape_vec((self.inner.num_envs(), self.inner.layout().dim()), states)
            .expect("B × d states")
            .into_pyarray(py)
    }
}

#[pymethods]
impl NavigationVecEnv {
    #[new]
    fn new(py: Python<'_>, task_name: &str, num_envs: usize, seed: u64) -> CoreResult<Self> {
        let task = task(task_name)?;
        if num_envs == 0 {
            return Err(SimError::out_of_range("num_envs", ">= 1", 0).into());
        }
        let cfg = default_config();
        let inner = py.detach(|| -> CoreResult<_> {
            let envs = (0..num_envs as u64)
                .map(|i| NavigationEnv::new(cfg.clone(), task, seed.wrapping_add(i)))
                .collect::<Result<Vec<_>, _>>()?;
            Ok(VecEnv::new(envs)?)
        })?;
        Ok(NavigationVecEnv { inner, task })
    }

    /// The task name.
    #[getter]
    fn task(&self) -> &'static str {
        self.task.name()
    }

    /// Number of environments `B`.
    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.num_envs()
    }

    /// State dimension `d`.
    #[getter]
    fn state_dim(&self) -> usize {
        self.inner.layout().dim()
    }

    /// Agent-state dimension `d_a`.
    #[getter]
    fn agent_dim(&self) -> usize {
        self.inner.layout().agent_dim
    }

    /// Action dimension (velocity, m/s).
    #[getter]
    fn action_dim(&self) -> usize {
        self.inner.action_dim()
    }

    /// Steps taken in each environment's current episode, `(B,)`.
    #[getter]
    fn elapsed<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        let v: Vec<u64> = self
            .inner
            .envs()
            .iter()
            .map(|e| e.elapsed() as u64)
            .collect();
        Array1::from(v).into_pyarray(py)
    }

    /// Resets the environments where `mask` is true (all by default); `seeds` gives one seed
    /// per environment (`None` continues each environment's stream). Returns all states.
    #[pyo3(signature = (seeds=None, mask=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Option<Vec<u64>>,
        mask: Option<Vec<bool>>,
    ) -> CoreResult<Bound<'py, PyArray2<f32>>> {
        let inner = &mut self.inner;
        let states = py.detach(|| -> CoreResult<Vec<f32>> {
            inner.reset(mask.as_deref(), seeds.as_deref())?;
            Ok(inner.states())
        })?;
        Ok(self.state_array(py, states))
    }

    /// Starts every environment in a given scene (metres): agents `(B, 2)`, goals `(B, 2)`,
    /// obstacles `(B, n, 4)` rows `[x, y, yaw, side]`. Returns all states.
    #[pyo3(signature = (agents, goals, obstacles, seeds=None))]
    fn reset_to_scenes<'py>(
        &mut self,
        py: Python<'py>,
        agents: &Bound<'py, PyAny>,
        goals: &Bound<'py, PyAny>,
        obstacles: &Bound<'py, PyAny>,
        seeds: Option<Vec<u64>>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let b = self.inner.num_envs();
        let agents = f32_array("agents", agents, &[Some(b), Some(2)])?;
        let goals = f32_array("goals", goals, &[Some(b), Some(2)])?;
        let obstacles = f32_array("obstacles", obstacles, &[Some(b), None, Some(4)])?;
        if let Some(s) = &seeds
            && s.len() != b
        {
            return Err(CoreError(SimError::shape("seeds", format!("({b},)"), s.len())).into());
        }
        let (agents, goals, obstacles) =
            (agents.as_slice()?, goals.as_slice()?, obstacles.as_slice()?);
        let n = obstacles.len() / (4 * b);
        let inner = &mut self.inner;
        let states = py.detach(|| -> CoreResult<Vec<f32>> {
            for (i, env) in inner.envs_mut().iter_mut().enumerate() {
                let scene = Scene {
                    agent: [agents[2 * i], agents[2 * i + 1]],
                    goal: [goals[2 * i], goals[2 * i + 1]],
                    obstacles: obstacles[4 * n * i..4 * n * (i + 1)]
                        .chunks_exact(4)
                        .map(|o| BoxObstacle {
                            center: [o[0], o[1]],
                            yaw: o[2],
                            side: o[3],
                        })
                        .collect(),
                };
                env.reset_to_scene(scene, seeds.as_ref().map(|s| s[i]))
                    .map_err(|e| match e {
                        SimError::InvalidScene(msg) => {
                            SimError::InvalidScene(format!("scene {i}: {msg}"))
                        }
                        other => other,
                    })?;
            }
            Ok(inner.states())
        })?;
        Ok(self.state_array(py, states))
    }

    /// The current states, `(B, d)` float32.
    fn states<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        let states = py.detach(|| self.inner.states());
        self.state_array(py, states)
    }

    /// The current scenes in metres (dict of `agents`, `goals`, `obstacles`).
    fn scenes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let scenes: Vec<Scene> = self.inner.envs().iter().map(|e| e.scene()).collect();
        scenes_dict(py, &scenes)
    }

    /// Steps all environments with velocities `actions` (`(B, 2)` float32, m/s; scaled
    /// down to `‖v‖ ≤ v_max`). Where `active` is given, only those environments step; the
    /// others keep their state. Returns `(states, rewards, collisions, terminated, truncated)`.
    #[allow(clippy::type_complexity)]
    #[pyo3(signature = (actions, active=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        active: Option<Vec<bool>>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f32>>,
        Bound<'py, PyArray1<f32>>,
        Bound<'py, PyArray1<u32>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
    )> {
        let shape = [Some(self.inner.num_envs()), Some(self.inner.action_dim())];
        let actions = f32_array("actions", actions, &shape)?;
        let actions = actions.as_slice()?;
        let inner = &mut self.inner;
        let out = py
            .detach(|| inner.step_where(actions, active.as_deref()))
            .map_err(CoreError)?;
        Ok((
            self.state_array(py, out.states),
            Array1::from(out.rewards).into_pyarray(py),
            Array1::from(out.collisions).into_pyarray(py),
            Array1::from(out.terminated).into_pyarray(py),
            Array1::from(out.truncated).into_pyarray(py),
        ))
    }
}
