//! Bindings of the exact Navigation fields (App. D.8) and the clearance of states.

use std::sync::Mutex;

use dualgf_sim::navigation::{ExactKind, ExactScores, NavigationConfig, encoding};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::arrays::f32_array;
use crate::errors::CoreResult;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<ExactNavigationScore>()?;
    m.add_function(wrap_pyfunction!(navigation_clearance, m)?)?;
    Ok(())
}

/// The exact smoothed `kind` score (`"target"` or `"support"`) of Navigation states at noise
/// standard deviation `noise_std` (normalised units), tabulating each layout's free space
/// on cells of `cell` metres; a callable `float32 (B, 24) -> float32 (B, 2)`.
#[pyclass(module = "dualgf._core", frozen)]
struct ExactNavigationScore {
    kind: ExactKind,
    noise_std: f32,
    inner: Mutex<ExactScores>,
}

#[pymethods]
impl ExactNavigationScore {
    #[new]
    #[pyo3(signature = (kind, noise_std, cell = 0.0005))]
    fn new(kind: &str, noise_std: f32, cell: f32) -> CoreResult<Self> {
        let kind = ExactKind::from_name(kind)?;
        let inner = ExactScores::new(NavigationConfig::default(), cell)?;
        // Checked here so that a bad value fails at construction, not at the first call.
        inner.check_noise_std(noise_std)?;
        Ok(ExactNavigationScore {
            kind,
            noise_std,
            inner: Mutex::new(inner),
        })
    }

    fn __call__<'py>(
        &self,
        py: Python<'py>,
        states: &Bound<'py, PyAny>,
    ) -> CoreResult<Bound<'py, PyArray2<f32>>> {
        let d = encoding::layout(&NavigationConfig::default()).dim();
        let states = f32_array("states", states, &[None, Some(d)])?;
        let rows = states.shape()[0];
        let mut out = vec![0.0f32; rows * encoding::AGENT_DIM];
        let slice = states.as_slice()?;
        py.detach(|| {
            let mut inner = self.inner.lock().unwrap_or_else(|e| e.into_inner());
            inner.scores(self.kind, self.noise_std, slice, &mut out)
        })?;
        let array = numpy::ndarray::Array2::from_shape_vec((rows, encoding::AGENT_DIM), out)
            .expect("rows × 2 values");
        Ok(array.into_pyarray(py))
    }
}

/// The clearance (metres) between the agent disc and the nearest box or wall in each
/// Navigation state `(B, 24)`; negative where they overlap.
#[pyfunction]
fn navigation_clearance<'py>(
    py: Python<'py>,
    states: &Bound<'py, PyAny>,
) -> CoreResult<Bound<'py, PyArray1<f32>>> {
    let config = NavigationConfig::default();
    let d = encoding::layout(&config).dim();
    let states = f32_array("states", states, &[None, Some(d)])?;
    let slice = states.as_slice()?;
    let clearances = py.detach(|| dualgf_sim::navigation::state_clearances(&config, slice))?;
    Ok(clearances.into_pyarray(py))
}
