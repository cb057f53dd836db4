//! `_core.balls`: Ball Rearrangement's metrics (App. B).

use numpy::PyArrayDyn;
use pyo3::prelude::*;
use pyo3_stub_gen::derive::*;

use crate::arrays::{F32Input, f32_array, to_numpy};
use crate::errors::{CoreResult, invalid_input};

/// Registers the family's functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(likelihoods, m)?)?;
    m.add_function(wrap_pyfunction!(coverage, m)?)?;
    Ok(())
}

/// The pseudo-likelihood of ball task `task` (App. B.1) of each state of `states` `(N, d)`.
#[gen_stub_pyfunction(module = "dualgf._core.balls")]
#[pyfunction]
fn likelihoods<'py>(
    py: Python<'py>,
    task: &str,
    states: F32Input<'py>,
) -> CoreResult<Bound<'py, PyArrayDyn<f64>>> {
    let task_id = dualgf_sim::balls::BallTask::from_name(task)?;
    let d = dualgf_sim::task_layout(task)?.dim();
    let view = f32_array("states", &states, &[None, Some(d)])?;
    let rows = view.as_slice()?;
    let values = py.detach(|| dualgf_core::metrics::task_likelihoods(task_id, rows, d));
    Ok(to_numpy(py, &[values.len()], values)?)
}

/// The coverage score of ball task `task` (App. B.2) between terminal states
/// `final_states` `(B, d)` and fixed target examples `reference` `(M, d)`.
#[gen_stub_pyfunction(module = "dualgf._core.balls")]
#[pyfunction]
fn coverage<'py>(
    py: Python<'py>,
    task: &str,
    final_states: F32Input<'py>,
    reference: F32Input<'py>,
) -> CoreResult<f64> {
    let task_id = dualgf_sim::balls::BallTask::from_name(task)?;
    let d = dualgf_sim::task_layout(task)?.dim();
    let finals = f32_array("final_states", &final_states, &[None, Some(d)])?;
    let refs = f32_array("reference", &reference, &[None, Some(d)])?;
    let (finals, refs) = (finals.as_slice()?, refs.as_slice()?);
    if finals.is_empty() || refs.is_empty() {
        return Err(invalid_input(
            "coverage needs at least one final and one reference state",
        ));
    }
    Ok(py.detach(|| dualgf_core::metrics::task_coverage(task_id, finals, refs, d)))
}
