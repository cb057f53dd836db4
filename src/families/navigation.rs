//! `_core.navigation`: Navigation's own bindings: collision checks against a layout, the
//! exact fields (App. D.8) and the clearance of states.

use std::sync::{LazyLock, Mutex};

use dualgf_sim::error::check_finite;
use dualgf_sim::navigation::render::{CHANNELS, IMAGE_BYTES, IMAGE_SIZE, Picture, Renderer};
use dualgf_sim::navigation::{
    BOX_ROW, BoxObstacle, ExactKind, ExactScores, NavigationConfig, NavigationTask, Scene,
    encoding, samplers,
};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyArray4, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3_stub_gen::derive::*;

use crate::arrays::{F32Input, f32_array, u8_array};
use crate::errors::{CoreResult, detach_interruptible};

/// Registers the family's classes and functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<ExactScore>()?;
    m.add_function(wrap_pyfunction!(clearance, m)?)?;
    m.add_function(wrap_pyfunction!(collision_free, m)?)?;
    m.add_function(wrap_pyfunction!(straight_line_free, m)?)?;
    m.add_function(wrap_pyfunction!(render_states, m)?)?;
    m.add_function(wrap_pyfunction!(render_scene, m)?)?;
    m.add_function(wrap_pyfunction!(image_view, m)?)?;
    m.add_function(wrap_pyfunction!(picture_clearances, m)?)?;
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

/// The pictures' geometry: `(side in pixels, half the side they cover in metres)`; the
/// picture's centre is the arena's, row 0 its top (`+y`).
#[gen_stub_pyfunction(module = "dualgf._core.navigation")]
#[pyfunction]
fn image_view() -> (usize, f32) {
    (
        IMAGE_SIZE,
        dualgf_sim::navigation::render::view_half_extent(&NavigationConfig::default()),
    )
}

/// The renderer of the default configuration (its walls drawn once).
static RENDERER: LazyLock<Renderer> = LazyLock::new(|| Renderer::new(&NavigationConfig::default()));

/// The `64 × 64 × 3` uint8 pictures (App. D.4) of the scenes of Navigation states `(B, 24)`:
/// walls, boxes and, if `goal`, the goal; never the agent (the image fields' input;
/// `dualgf_sim::navigation::render` names every colour). Shape `(B, 64, 64, 3)`.
#[gen_stub_pyfunction(module = "dualgf._core.navigation")]
#[pyfunction]
#[gen_stub(override_return_type(type_repr = "numpy.typing.NDArray[numpy.uint8]", imports = ("numpy", "numpy.typing")))]
fn render_states<'py>(
    py: Python<'py>,
    states: F32Input<'py>,
    goal: bool,
) -> CoreResult<Bound<'py, PyArray4<u8>>> {
    let config = NavigationConfig::default();
    let d = encoding::layout(&config).dim();
    let states = f32_array("states", &states, &[None, Some(d)])?;
    let rows = states.shape()[0];
    let slice = states.as_slice()?;
    let mut out = vec![0u8; rows * IMAGE_BYTES];
    py.detach(|| RENDERER.render_states(slice, Picture::with_goal(goal), &mut out))?;
    let array =
        numpy::ndarray::Array4::from_shape_vec((rows, IMAGE_SIZE, IMAGE_SIZE, CHANNELS), out)
            .expect("rows pictures");
    Ok(array.into_pyarray(py))
}

/// The `64 × 64 × 3` uint8 picture of one scene in metres: boxes `obstacles` `(n, 4)` (rows
/// `[x, y, yaw, side]`), the goal `(2,)` drawn if `draw_goal`, the agent `(2,)` if given.
#[gen_stub_pyfunction(module = "dualgf._core.navigation")]
#[pyfunction]
#[pyo3(signature = (obstacles, goal, agent = None, draw_goal = true))]
#[gen_stub(override_return_type(type_repr = "numpy.typing.NDArray[numpy.uint8]", imports = ("numpy", "numpy.typing")))]
fn render_scene<'py>(
    py: Python<'py>,
    obstacles: F32Input<'py>,
    goal: F32Input<'py>,
    agent: Option<F32Input<'py>>,
    draw_goal: bool,
) -> CoreResult<Bound<'py, PyArray3<u8>>> {
    let boxes = f32_array("obstacles", &obstacles, &[None, Some(BOX_ROW)])?;
    let goal = f32_array("goal", &goal, &[Some(2)])?;
    let agent = match &agent {
        Some(a) => Some(f32_array("agent", a, &[Some(2)])?),
        None => None,
    };
    let boxes = boxes.as_slice()?;
    check_finite("obstacles", boxes)?;
    let goal = goal.as_slice()?;
    check_finite("goal", goal)?;
    let agent = match &agent {
        Some(a) => {
            let a = a.as_slice()?;
            check_finite("agent", a)?;
            Some([a[0], a[1]])
        }
        None => None,
    };
    let scene = Scene {
        obstacles: boxes
            .chunks_exact(BOX_ROW)
            .map(|r| BoxObstacle {
                center: [r[0], r[1]],
                yaw: r[2],
                side: r[3],
            })
            .collect(),
        agent: agent.unwrap_or([0.0, 0.0]),
        goal: [goal[0], goal[1]],
    };
    let mut out = vec![0u8; IMAGE_BYTES];
    RENDERER.render_scene(&scene, Picture::with_goal(draw_goal), agent, &mut out);
    let array = numpy::ndarray::Array3::from_shape_vec((IMAGE_SIZE, IMAGE_SIZE, CHANNELS), out)
        .expect("one picture");
    Ok(array.into_pyarray(py))
}

/// The clearance maps of pictures `(U, 64, 64, 3)` uint8: per pixel, the distance in metres
/// to the nearest pixel that is not floor (a wall, a box; the goal where drawn), less half a
/// pixel, at least 0 (`dualgf_sim::navigation::render::clearance_map`). Shape `(U, 64, 64)`.
#[gen_stub_pyfunction(module = "dualgf._core.navigation")]
#[pyfunction]
#[gen_stub(override_return_type(type_repr = "numpy.typing.NDArray[numpy.float32]", imports = ("numpy", "numpy.typing")))]
fn picture_clearances<'py>(
    py: Python<'py>,
    #[gen_stub(override_type(type_repr = "numpy.typing.NDArray[numpy.uint8]", imports = ("numpy", "numpy.typing")))]
    pictures: Bound<'py, PyAny>,
) -> CoreResult<Bound<'py, PyArray3<f32>>> {
    let side = Some(IMAGE_SIZE);
    let pictures = u8_array("pictures", &pictures, &[None, side, side, Some(CHANNELS)])?;
    let count = pictures.shape()[0];
    let pixels = pictures.as_slice()?;
    let mut out = vec![0.0f32; count * IMAGE_SIZE * IMAGE_SIZE];
    let config = NavigationConfig::default();
    py.detach(|| {
        for (image, map) in pixels
            .chunks_exact(IMAGE_BYTES)
            .zip(out.chunks_exact_mut(IMAGE_SIZE * IMAGE_SIZE))
        {
            dualgf_sim::navigation::render::clearance_map(&config, image, map);
        }
    });
    let array = numpy::ndarray::Array3::from_shape_vec((count, IMAGE_SIZE, IMAGE_SIZE), out)
        .expect("count maps");
    Ok(array.into_pyarray(py))
}
