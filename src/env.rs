//! Bindings of the simulation: tasks, layouts, samplers and one vector environment class
//! over every family.

use dualgf_sim::{AnyVecEnv, ExampleKind, ExampleSet, Role, StateLayout, SupportProcedure};
use numpy::PyArrayDyn;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use pyo3_stub_gen::derive::*;

use crate::arrays::{ArrayDict, F32Input, f32_array, scenes_from_dict, scenes_to_dict, to_numpy};
use crate::errors::{CoreResult, detach_interruptible, invalid_input};

/// Registers this module's classes and functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<VecEnv>()?;
    m.add_function(wrap_pyfunction!(tasks, m)?)?;
    m.add_function(wrap_pyfunction!(task_config, m)?)?;
    m.add_function(wrap_pyfunction!(task_support_group, m)?)?;
    m.add_function(wrap_pyfunction!(task_layout, m)?)?;
    m.add_function(wrap_pyfunction!(sample_examples, m)?)?;
    m.add_function(wrap_pyfunction!(decode_states, m)?)?;
    Ok(())
}

/// `(family, task)` of every task, in the paper's order.
#[gen_stub_pyfunction]
#[pyfunction]
fn tasks() -> Vec<(&'static str, &'static str)> {
    dualgf_sim::all_tasks()
}

/// A task's constants (SI units) as a dict of floats.
#[gen_stub_pyfunction]
#[pyfunction]
#[gen_stub(override_return_type(type_repr = "dict[str, float]"))]
fn task_config<'py>(py: Python<'py>, task: &str) -> CoreResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    for (name, value) in dualgf_sim::task_config(task)? {
        dict.set_item(name, value)?;
    }
    Ok(dict)
}

/// The support examples drawn per shared condition in `task`'s family (Navigation: agents
/// per obstacle layout; 1 where states share no condition).
#[gen_stub_pyfunction]
#[pyfunction]
fn task_support_group(task: &str) -> CoreResult<usize> {
    Ok(dualgf_sim::task_support_group(task)?)
}

/// A layout as Python sees it: `([(name, width, role), ...], objects)`, role `"agent"`,
/// `"condition"` or `"presence"`.
type LayoutTuple = (Vec<(String, usize, &'static str)>, usize);

/// A layout as a [`LayoutTuple`].
fn layout_tuple(layout: &StateLayout) -> LayoutTuple {
    let segments = layout
        .segments
        .iter()
        .map(|s| {
            let role = match s.role {
                Role::Agent => "agent",
                Role::Condition => "condition",
                Role::Presence => "presence",
            };
            (s.name.clone(), s.width, role)
        })
        .collect();
    (segments, layout.objects)
}

/// A task's state layout: `([(name, width, role), ...], objects)`.
#[gen_stub_pyfunction]
#[pyfunction]
fn task_layout(task: &str) -> CoreResult<LayoutTuple> {
    Ok(layout_tuple(&dualgf_sim::task_layout(task)?))
}

fn rows<'py>(py: Python<'py>, set: ExampleSet) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
    let shape = [set.count(), set.layout.dim()];
    to_numpy(py, &shape, set.states)
}

/// Examples `(count, d)` of `kind` (`target`, `support`, `initial`) for `task`; support
/// examples come in groups of `group` sharing their condition (Navigation: one layout) and
/// are drawn by `procedure` (`uniform` or `paper`). Returns the states and their layout.
#[gen_stub_pyfunction]
#[pyfunction]
#[pyo3(signature = (task, kind, count, seed, group=1, procedure="uniform"))]
fn sample_examples<'py>(
    py: Python<'py>,
    task: &str,
    kind: &str,
    count: usize,
    seed: u64,
    group: usize,
    procedure: &str,
) -> CoreResult<(Bound<'py, PyArrayDyn<f32>>, LayoutTuple)> {
    let kind = match kind {
        "target" => ExampleKind::Target,
        "support" => ExampleKind::Support {
            group,
            procedure: SupportProcedure::from_name(procedure)?,
        },
        "initial" => ExampleKind::Initial,
        other => {
            return Err(invalid_input(format!(
                "kind must be 'target', 'support' or 'initial', got {other:?}"
            )));
        }
    };
    let set = detach_interruptible(py, || dualgf_sim::sample_examples(task, kind, count, seed))??;
    let layout = layout_tuple(&set.layout);
    Ok((rows(py, set)?, layout))
}

/// Decodes normalised states `(N, d)` of `task` into scenes (dict of arrays, SI units).
#[gen_stub_pyfunction]
#[pyfunction]
fn decode_states<'py>(
    py: Python<'py>,
    task: &str,
    states: F32Input<'py>,
) -> CoreResult<ArrayDict<'py>> {
    let d = dualgf_sim::task_layout(task)?.dim();
    let view = f32_array("states", &states, &[None, Some(d)])?;
    let scenes = dualgf_sim::decode_states(task, view.as_slice()?)?;
    Ok(scenes_to_dict(py, scenes)?)
}

/// `B` environments of one task of any family, stepped together in Rust with the GIL
/// released. Environment `i` is seeded with `seed + i` (Gymnasium's convention).
#[gen_stub_pyclass]
#[pyclass(name = "VecEnv", module = "dualgf._core")]
pub struct VecEnv {
    pub(crate) inner: AnyVecEnv,
    task: String,
    /// The contact events of the last step, per environment.
    contact_events: Vec<u32>,
}

impl VecEnv {
    fn state_array<'py>(
        &self,
        py: Python<'py>,
        states: Vec<f32>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        to_numpy(
            py,
            &[self.inner.num_envs(), self.inner.layout().dim()],
            states,
        )
    }
}

#[gen_stub_pymethods]
#[pymethods]
impl VecEnv {
    #[new]
    fn new(py: Python<'_>, task: &str, num_envs: usize, seed: u64) -> CoreResult<Self> {
        let inner = detach_interruptible(py, || AnyVecEnv::new(task, num_envs, seed))??;
        let contact_events = vec![0; inner.num_envs()];
        Ok(VecEnv {
            inner,
            task: task.to_string(),
            contact_events,
        })
    }

    /// The task name.
    #[getter]
    fn task(&self) -> &str {
        &self.task
    }

    /// The family name.
    #[getter]
    fn family(&self) -> &'static str {
        self.inner.family()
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
        self.inner.layout().agent_dim()
    }

    /// Action dimension (velocities of the agent part, m/s).
    #[getter]
    fn action_dim(&self) -> usize {
        self.inner.action_dim()
    }

    /// The state layout: `([(name, width, role), ...], objects)`.
    #[getter]
    fn layout(&self) -> LayoutTuple {
        layout_tuple(self.inner.layout())
    }

    /// Steps taken in each environment's current episode, `(B,)`.
    #[getter]
    fn elapsed<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<u64>>> {
        let v: Vec<u64> = self.inner.elapsed().into_iter().map(|e| e as u64).collect();
        to_numpy(py, &[v.len()], v)
    }

    /// Contact events of the last step per environment, `(B,)`: pairs that touched during
    /// it and not during the step before (a lasting contact counts once; `step`'s
    /// `collisions` count every touching pair at every step); 0 before any step and for
    /// environments the last step left out.
    #[getter]
    fn contact_events<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<u32>>> {
        to_numpy(
            py,
            &[self.contact_events.len()],
            self.contact_events.clone(),
        )
    }

    /// Resets the environments where `mask` is true (all by default); `seeds` gives one seed
    /// per environment (`None` continues each environment's stream). Returns all states.
    #[pyo3(signature = (seeds=None, mask=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Option<Vec<u64>>,
        mask: Option<Vec<bool>>,
    ) -> CoreResult<Bound<'py, PyArrayDyn<f32>>> {
        let inner = &mut self.inner;
        let states = py.detach(|| -> CoreResult<Vec<f32>> {
            inner.reset(mask.as_deref(), seeds.as_deref())?;
            Ok(inner.states())
        })?;
        Ok(self.state_array(py, states)?)
    }

    /// Starts every environment in a given scene: a dict of arrays with the batch first
    /// (the family's names, as `scenes()` returns them; SI units). Returns all states.
    #[pyo3(signature = (scenes, seeds=None))]
    fn reset_to_scenes<'py>(
        &mut self,
        py: Python<'py>,
        scenes: ArrayDict<'py>,
        seeds: Option<Vec<u64>>,
    ) -> CoreResult<Bound<'py, PyArrayDyn<f32>>> {
        let arrays = scenes_from_dict(&scenes.0, self.inner.scene_array_names())?;
        let inner = &mut self.inner;
        let states = py.detach(|| -> CoreResult<Vec<f32>> {
            inner.reset_to_scenes(&arrays, seeds.as_deref())?;
            Ok(inner.states())
        })?;
        Ok(self.state_array(py, states)?)
    }

    /// The current states, `(B, d)` float32.
    fn states<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        let states = py.detach(|| self.inner.states());
        self.state_array(py, states)
    }

    /// The current scenes (dict of arrays, SI units).
    fn scenes<'py>(&self, py: Python<'py>) -> PyResult<ArrayDict<'py>> {
        scenes_to_dict(py, self.inner.scenes())
    }

    /// Steps all environments with velocities `actions` (`(B, a)` float32, m/s; scaled
    /// down to the family's speed limit). Where `active` is given, only those environments
    /// step; the others keep their state. Returns `(states, rewards, collisions,
    /// terminated, truncated)`.
    #[allow(clippy::type_complexity)]
    #[pyo3(signature = (actions, active=None))]
    #[gen_stub(override_return_type(
        type_repr = "tuple[numpy.typing.NDArray[numpy.float32], numpy.typing.NDArray[numpy.float32], numpy.typing.NDArray[numpy.uint32], numpy.typing.NDArray[numpy.bool_], numpy.typing.NDArray[numpy.bool_]]",
        imports = ("numpy", "numpy.typing")
    ))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: F32Input<'py>,
        active: Option<Vec<bool>>,
    ) -> CoreResult<(
        Bound<'py, PyArrayDyn<f32>>,
        Bound<'py, PyArrayDyn<f32>>,
        Bound<'py, PyArrayDyn<u32>>,
        Bound<'py, PyArrayDyn<bool>>,
        Bound<'py, PyArrayDyn<bool>>,
    )> {
        let shape = [Some(self.inner.num_envs()), Some(self.inner.action_dim())];
        let actions = f32_array("actions", &actions, &shape)?;
        let actions = actions.as_slice()?;
        let inner = &mut self.inner;
        let out = py.detach(|| inner.step_where(actions, active.as_deref()))?;
        let b = out.rewards.len();
        self.contact_events = out.contact_events;
        Ok((
            self.state_array(py, out.states)?,
            to_numpy(py, &[b], out.rewards)?,
            to_numpy(py, &[b], out.collisions)?,
            to_numpy(py, &[b], out.terminated)?,
            to_numpy(py, &[b], out.truncated)?,
        ))
    }
}
