//! Bindings of the native score networks (`dualgf_core::networks`).

use std::sync::Arc;

use dualgf_core::FieldPair;
use dualgf_core::networks::{
    FieldMetadata, NativeFields as CoreNativeFields, NativeNetwork, NetworkError, Parameters,
};
use numpy::{PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use pyo3_stub_gen::derive::*;

use crate::arrays::{ArrayDict, F32Input, f32_array, to_numpy};
use crate::errors::{
    CoreError, CoreResult, FieldFileError, UnsupportedError, detach_interruptible,
};

/// Batches of at least this many parallel tasks (tens of milliseconds: a Navigation task
/// is 64 rows, a ball task one) run where Ctrl-C reaches them; below it the helper thread
/// that needs (about 50 µs to start) would cost more than the evaluation.
const INTERRUPTIBLE_TASKS: usize = 64;

/// Registers this module's class.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeFields>()
}

/// A target and a support score network evaluated in Rust, built from what a field file
/// holds: its JSON metadata (`network.name`, `network.options`, `t`, `layout`, ...) and its
/// weights, `{name: float32 array}` by `state_dict` name. Raises `UnsupportedError` for a
/// network the core does not implement and `FieldFileError` for a malformed description.
/// Called on `float32 (B, d)` it returns `float32 (B, 2·d_a)`, `[g_tar | g_sup]` per row;
/// the planner bindings evaluate it without calling back into Python.
#[gen_stub_pyclass]
#[pyclass(name = "NativeFields", module = "dualgf._core", frozen)]
pub struct NativeFields {
    pub(crate) target: Arc<NativeNetwork>,
    pub(crate) support: Arc<NativeNetwork>,
}

impl NativeFields {
    /// The pair as a core [`FieldPair`], with its own scratch.
    pub fn core(&self) -> CoreNativeFields {
        CoreNativeFields::new(self.target.clone(), self.support.clone())
            .expect("checked when constructed")
    }
}

#[gen_stub_pymethods]
#[pymethods]
impl NativeFields {
    #[new]
    fn new(
        py: Python<'_>,
        target_metadata: &str,
        target_parameters: ArrayDict<'_>,
        support_metadata: &str,
        support_parameters: ArrayDict<'_>,
    ) -> CoreResult<Self> {
        let target = Arc::new(network(
            py,
            "target",
            target_metadata,
            &target_parameters.0,
        )?);
        let support = Arc::new(network(
            py,
            "support",
            support_metadata,
            &support_parameters.0,
        )?);
        CoreNativeFields::new(target.clone(), support.clone())?;
        Ok(NativeFields { target, support })
    }

    /// The state width d both read, or `None` when both read any number of objects.
    #[getter]
    fn dim(&self) -> Option<usize> {
        self.target.dim().or(self.support.dim())
    }

    /// `float32[B, 2·d_a]`: each row's target and support scores side by side. A batch of
    /// [`INTERRUPTIBLE_TASKS`] parallel tasks or more hears Ctrl-C.
    fn __call__<'py>(
        &self,
        py: Python<'py>,
        states: F32Input<'py>,
    ) -> CoreResult<Bound<'py, PyArrayDyn<f32>>> {
        let view = f32_array("states", &states, &[None, self.dim()])?;
        let (batch, d) = (view.shape()[0], view.shape()[1]);
        let mut fields = self.core();
        if !fields.reads(d) {
            return Err(crate::errors::invalid_input(format!(
                "the native fields cannot read states of width {d}"
            )));
        }
        let da = fields.agent_dim(d);
        let states = view.as_slice()?.to_vec();
        let long = fields.tasks(batch) >= INTERRUPTIBLE_TASKS;
        let work = move || -> Result<Vec<f32>, NetworkError> {
            let (mut target, mut support) = (vec![0.0; batch * da], vec![0.0; batch * da]);
            fields.evaluate(&states, batch, &mut target, Some(&mut support))?;
            let mut both = Vec::with_capacity(2 * batch * da);
            for (t, s) in target.chunks_exact(da).zip(support.chunks_exact(da)) {
                both.extend_from_slice(t);
                both.extend_from_slice(s);
            }
            Ok(both)
        };
        let both = if long {
            detach_interruptible(py, work)??
        } else {
            py.detach(work)?
        };
        Ok(to_numpy(py, &[batch, 2 * da], both)?)
    }
}

/// One network from its metadata JSON and its weights.
fn network(
    py: Python<'_>,
    which: &str,
    metadata: &str,
    tensors: &Bound<'_, PyDict>,
) -> CoreResult<NativeNetwork> {
    let bad = |m: String| CoreError(FieldFileError::new_err(format!("the {which} field: {m}")));
    let meta = FieldMetadata::from_json(metadata).map_err(|e| bad(e.to_string()))?;
    let mut params = Parameters::new();
    for (name, value) in tensors.iter() {
        let name: String = name
            .extract()
            .map_err(|_| bad("parameter names must be strings".into()))?;
        let array = value
            .cast::<PyArrayDyn<f32>>()
            .map_err(|_| bad(format!("parameter {name:?} must be a float32 numpy array")))?;
        let shape = array.shape().to_vec();
        let data = array.readonly().as_array().iter().copied().collect();
        params
            .insert(name, shape, data)
            .map_err(|e| bad(e.to_string()))?;
    }
    py.detach(|| NativeNetwork::new(&meta, &params))
        .map_err(|e| match e {
            NetworkError::Unknown(_) => {
                CoreError(UnsupportedError::new_err(format!("the {which} field: {e}")))
            }
            other => bad(other.to_string()),
        })
}
