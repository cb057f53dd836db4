//! Bindings of the native score networks (`dualgf_core::networks`).

use std::sync::Arc;

use dualgf_core::FieldPair;
use dualgf_core::networks::{
    NativeFields as CoreNativeFields, NavigationMlp, NavigationMlpSpec, Parameters,
};
use numpy::{PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{f32_array, to_numpy};
use crate::errors::{CoreResult, FieldFileError};

/// Registers this module's class.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeFields>()
}

/// A target and a support `NavigationScoreNet` evaluated in Rust. Each network is a dict
/// `{"spec": {agent_dim, goal_dim, num_obstacles, obstacle_dim, goal_relative,
/// obstacle_frame, box_half_side (None or (base, slope)), boundary_gate (None or (agent_radius,
/// free_half_extent, width)), goal_skip, target_variance (None or σ_tar², the posterior
/// gate), posterior_inputs, t, sigma, std_eps},
/// "parameters": {name: float32 array}}`. Called on `float32 (B, d)` it returns
/// `float32 (B, 2·d_a)`, `[g_tar | g_sup]` per row, like a fused field; the planner bindings evaluate it without calling back into Python.
#[pyclass(name = "NativeFields", module = "dualgf._core", frozen)]
pub struct NativeFields {
    pub(crate) target: Arc<NavigationMlp>,
    pub(crate) support: Arc<NavigationMlp>,
}

impl NativeFields {
    /// The pair from the two networks' description dicts (as the constructor takes them).
    pub fn from_descriptions(
        target: &Bound<'_, PyDict>,
        support: &Bound<'_, PyDict>,
    ) -> CoreResult<Self> {
        let target = Arc::new(network("target", target)?);
        let support = Arc::new(network("support", support)?);
        CoreNativeFields::new(target.clone(), support.clone())?;
        Ok(NativeFields { target, support })
    }

    /// The pair as a core [`FieldPair`], with its own scratch.
    pub fn core(&self) -> CoreNativeFields {
        CoreNativeFields::new(self.target.clone(), self.support.clone())
            .expect("checked when constructed")
    }
}

#[pymethods]
impl NativeFields {
    #[new]
    fn new(target: &Bound<'_, PyDict>, support: &Bound<'_, PyDict>) -> CoreResult<Self> {
        Self::from_descriptions(target, support)
    }

    /// The state width d.
    #[getter]
    fn dim(&self) -> usize {
        self.target.dim()
    }

    /// The agent part's width d_a.
    #[getter]
    fn agent_dim(&self) -> usize {
        self.target.agent_dim()
    }

    fn __call__<'py>(
        &self,
        py: Python<'py>,
        states: &Bound<'py, PyAny>,
    ) -> CoreResult<Bound<'py, PyArrayDyn<f32>>> {
        let (d, da) = (self.target.dim(), self.target.agent_dim());
        let view = f32_array("states", states, &[None, Some(d)])?;
        let batch = view.shape()[0];
        let states = view.as_slice()?.to_vec();
        let mut fields = self.core();
        let both = py.detach(|| {
            let (mut target, mut support) = (vec![0.0; batch * da], vec![0.0; batch * da]);
            let Ok(()) = fields.evaluate(&states, batch, &mut target, Some(&mut support));
            let mut both = Vec::with_capacity(2 * batch * da);
            for (t, s) in target.chunks_exact(da).zip(support.chunks_exact(da)) {
                both.extend_from_slice(t);
                both.extend_from_slice(s);
            }
            both
        });
        Ok(to_numpy(py, &[batch, 2 * da], both)?)
    }
}

/// One network from its `{"spec": ..., "parameters": ...}` dict.
fn network(which: &str, description: &Bound<'_, PyDict>) -> CoreResult<NavigationMlp> {
    let bad = |m: String| FieldFileError::new_err(format!("the native {which} network: {m}"));
    fn entry<'py>(
        d: &Bound<'py, PyDict>,
        key: &str,
        bad: &impl Fn(String) -> PyErr,
    ) -> PyResult<Bound<'py, PyAny>> {
        d.get_item(key)?
            .ok_or_else(|| bad(format!("missing {key:?}")))
    }
    let spec_dict = entry(description, "spec", &bad)?;
    let spec_dict = spec_dict
        .cast::<PyDict>()
        .map_err(|_| bad("\"spec\" must be a dict".into()))?;
    fn field<'py, T: FromPyObjectOwned<'py>>(
        spec: &Bound<'py, PyDict>,
        key: &str,
        bad: &impl Fn(String) -> PyErr,
    ) -> PyResult<T> {
        entry(spec, key, bad)?.extract().map_err(|e| {
            bad(format!(
                "spec[{key:?}] has the wrong type ({})",
                Into::<PyErr>::into(e)
            ))
        })
    }
    let spec = NavigationMlpSpec {
        agent_dim: field(spec_dict, "agent_dim", &bad)?,
        goal_dim: field(spec_dict, "goal_dim", &bad)?,
        num_obstacles: field(spec_dict, "num_obstacles", &bad)?,
        obstacle_dim: field(spec_dict, "obstacle_dim", &bad)?,
        goal_relative: field(spec_dict, "goal_relative", &bad)?,
        obstacle_frame: field(spec_dict, "obstacle_frame", &bad)?,
        box_half_side: field::<Option<(f32, f32)>>(spec_dict, "box_half_side", &bad)?
            .map(|(base, slope)| [base, slope]),
        boundary_gate: field::<Option<(f32, f32, f32)>>(spec_dict, "boundary_gate", &bad)?
            .map(|(radius, extent, width)| [radius, extent, width]),
        goal_skip: field(spec_dict, "goal_skip", &bad)?,
        target_variance: field(spec_dict, "target_variance", &bad)?,
        posterior_inputs: field(spec_dict, "posterior_inputs", &bad)?,
        t: field(spec_dict, "t", &bad)?,
        sigma: field(spec_dict, "sigma", &bad)?,
        std_eps: field(spec_dict, "std_eps", &bad)?,
    };
    let tensors = entry(description, "parameters", &bad)?;
    let tensors = tensors
        .cast::<PyDict>()
        .map_err(|_| bad("\"parameters\" must be a dict".into()))?;
    let mut params = Parameters::new();
    for (name, value) in tensors.iter() {
        let name: String = name.extract()?;
        let array = value
            .cast::<PyArrayDyn<f32>>()
            .map_err(|_| bad(format!("parameter {name:?} must be a float32 numpy array")))?;
        let shape = array.shape().to_vec();
        let data = array.readonly().as_array().iter().copied().collect();
        params
            .insert(name, shape, data)
            .map_err(|e| bad(e.to_string()))?;
    }
    NavigationMlp::new(spec, &params).map_err(|e| bad(e.to_string()).into())
}
