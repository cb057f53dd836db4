//! `_core.navigation`: Navigation's own bindings: collision checks against a layout, the
//! exact fields (App. D.8) and the clearance of states.

use std::sync::Mutex;

use dualgf_sim::navigation::{
    BOX_ROW, ExactKind, ExactScores, NavigationConfig, NavigationTask, encoding, samplers,
};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3_stub_gen::derive::*;

use crate::arrays::{F32Input, f32_array};
use crate::errors::{CoreResult, detach_interruptible};

/// Registers the family's classes and functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<ExactScore>()?;
    m.add_function(wrap_pyfunction!(clearance, m)?)?;
    m.add_function(wrap_pyfunction!(collision_free, m)?)?;
    m.add_function(wrap_pyfunction!(straight_line_free, m)?)?;
    Ok(())
}

/// Whether the Navigation agent disc at each of `points` `(N, 2)` touches none of the
/// boxes `obstacles` `(n, 4)` (rows `[x, y, yaw, side]`) nor a wall; metres.
#[gen_stub_pyfunction(module = "dualgf._core.navigation")]
#[pyfunction]
#[gen_stub(override_return_type(type_repr = "numpy.typing.NDArray[numpy.bool_]", imports = ("numpy", "numpy.typing")))]
fn collision_free<'py>(
    py: Python<'py>,
    obstacles: F32Input<'py>,
    points: F32Input<'py>,
) -> CoreResult<Bound<'py, PyArray1<bool>>> {
    let boxes = f32_array("obstacles", &obstacles, &[None, Some(BOX_ROW)])?;
    let points = f32_array("points", &points, &[None, Some(2)])?;
    let free = dualgf_sim::navigation::collision_free(
        &NavigationConfig::default(),
        boxes.as_slice()?,
        points.as_slice()?,
    );
    Ok(free.into_pyarray(py))
}

/// For each of the `count` initial scenes of a Navigation task from `seed`, whether the disc
/// swept straight from the start to the (first) goal touches nothing.
#[gen_stub_pyfunction(module = "dualgf._core.navigation")]
#[pyfunction]
#[gen_stub(override_return_type(type_repr = "numpy.typing.NDArray[numpy.bool_]", imports = ("numpy", "numpy.typing")))]
fn straight_line_free<'py>(
    py: Python<'py>,
    task: &str,
    count: usize,
    seed: u64,
) -> CoreResult<Bound<'py, PyArray1<bool>>> {
    let task = NavigationTask::from_name(task)?;
    let free = detach_interruptible(py, || {
        samplers::straight_line_free(&NavigationConfig::default(), task, count, seed)
    })??;
    Ok(free.into_pyarray(py))
}

/// The exact smoothed `kind` score (`"target"` or `"support"`) of Navigation states at noise
/// standard deviation `noise_std` (normalised units), tabulating each layout's free space
/// on cells of `cell` metres; a callable `float32 (B, 24) -> float32 (B, 2)`.
#[gen_stub_pyclass]
#[pyclass(module = "dualgf._core.navigation", frozen)]
struct ExactScore {
    kind: ExactKind,
    noise_std: f32,
    inner: Mutex<ExactScores>,
}

#[gen_stub_pymethods]
#[pymethods]
impl ExactScore {
    #[new]
    #[pyo3(signature = (kind, noise_std, cell = 0.0005))]
    // `cell` is taken as f64 so that its default reads 0.0005 in the stubs; PyO3 reads an
    // f32 argument through f64 as well, so the value is the same.
    fn new(kind: &str, noise_std: f32, cell: f64) -> CoreResult<Self> {
        let kind = ExactKind::from_name(kind)?;
        let inner = ExactScores::new(NavigationConfig::default(), cell as f32)?;
        // Checked here so that a bad value fails at construction, not at the first call.
        inner.check_noise_std(noise_std)?;
        Ok(ExactScore {
            kind,
            noise_std,
            inner: Mutex::new(inner),
        })
    }

    fn __call__<'py>(
        &self,
        py: Python<'py>,
        states: F32Input<'py>,
    ) -> CoreResult<Bound<'py, PyArray2<f32>>> {
        let d = encoding::layout(&NavigationConfig::default()).dim();
        let states = f32_array("states", &states, &[None, Some(d)])?;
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
#[gen_stub_pyfunction(module = "dualgf._core.navigation")]
#[pyfunction]
fn clearance<'py>(py: Python<'py>, states: F32Input<'py>) -> CoreResult<Bound<'py, PyArray1<f32>>> {
    let config = NavigationConfig::default();
    let d = encoding::layout(&config).dim();
    let states = f32_array("states", &states, &[None, Some(d)])?;
    let slice = states.as_slice()?;
    let clearances = py.detach(|| dualgf_sim::navigation::state_clearances(&config, slice))?;
    Ok(clearances.into_pyarray(py))
}
