//! `_core.rooms`: Room Rearrangement's own bindings: the generated bedroom set.

use dualgf_sim::Family;
use dualgf_sim::rooms::dataset::{DEFAULT_SEED, ROOMS, TEST_ROOMS};
use dualgf_sim::rooms::generator::OBJECT_COUNTS;
use dualgf_sim::rooms::scene::check_rooms;
use dualgf_sim::rooms::{Room, RoomConfig, RoomSet, Rooms, Split, dataset, encoding};
use numpy::PyArrayDyn;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use pyo3_stub_gen::derive::*;

use crate::arrays::{ArrayDict, scenes_from_dict, scenes_to_dict, to_numpy};
use crate::errors::{CoreResult, detach_interruptible};

const _: () = assert!(DEFAULT_SEED == 0 && ROOMS == 839 && TEST_ROOMS == 83);

/// Registers the family's functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(room_set, m)?)?;
    m.add_function(wrap_pyfunction!(test_views, m)?)?;
    m.add_function(wrap_pyfunction!(shuffle, m)?)?;
    m.add_function(wrap_pyfunction!(views, m)?)?;
    m.add_function(wrap_pyfunction!(encode, m)?)?;
    Ok(())
}

/// The generated bedrooms of `seed` (`dualgf_sim::rooms`): `count` rooms, `test` of them
/// held out. Arrays, room first, objects padded to the most a room holds (8) with label
/// −1: `half_extents` `(N, 2)` (m), `counts` `(N,)`, `labels` `(N, 8)` (the class index),
/// `poses` `(N, 8, 3)` (`x, y` in m, yaw in rad), `sizes` `(N, 8, 2)` (width, depth, m),
/// `test` `(N,)` (1 for a held-out room).
#[gen_stub_pyfunction(module = "dualgf._core.rooms")]
#[pyfunction]
// Literal defaults, so that the stubs show them; they are the set's constants (checked).
#[pyo3(signature = (seed = 0, count = 839, test = 83))]
fn room_set<'py>(
    py: Python<'py>,
    seed: u64,
    count: usize,
    test: usize,
) -> CoreResult<ArrayDict<'py>> {
    let set = detach_interruptible(py, || RoomSet::generate(seed, count, test))??;
    let k = OBJECT_COUNTS.1;
    let n = set.rooms.len();
    let (mut half, mut counts, mut labels) = (vec![], vec![], vec![-1i64; n * k]);
    let (mut poses, mut sizes) = (vec![0f32; n * k * 3], vec![0f32; n * k * 2]);
    for (i, room) in set.rooms.iter().enumerate() {
        half.extend([room.half_width, room.half_depth]);
        counts.push(room.objects.len() as i64);
        for (j, o) in room.objects.iter().enumerate() {
            labels[i * k + j] = o.label.index() as i64;
            poses[(i * k + j) * 3..][..3].copy_from_slice(&[o.x, o.y, o.yaw]);
            sizes[(i * k + j) * 2..][..2].copy_from_slice(&[o.width, o.depth]);
        }
    }
    let test: Vec<i64> = set
        .splits
        .iter()
        .map(|s| i64::from(*s == Split::Test))
        .collect();
    let dict = PyDict::new(py);
    dict.set_item("half_extents", to_numpy(py, &[n, 2], half)?)?;
    dict.set_item("counts", to_numpy(py, &[n], counts)?)?;
    dict.set_item("labels", to_numpy(py, &[n, k], labels)?)?;
    dict.set_item("poses", to_numpy(py, &[n, k, 3], poses)?)?;
    dict.set_item("sizes", to_numpy(py, &[n, k, 2], sizes)?)?;
    dict.set_item("test", to_numpy(py, &[n], test)?)?;
    Ok(ArrayDict(dict))
}

/// The states `(664, d)` of the shipped set's test rooms in each of their 8 views, unshuffled,
/// in the order of the test starts (start `k`: test room `k / 8`, view `k % 8`; an
/// environment reset with seed `s` starts from start `s mod 664`, shuffled): the references
/// of the coverage score.
#[gen_stub_pyfunction(module = "dualgf._core.rooms")]
#[pyfunction]
fn test_views<'py>(py: Python<'py>) -> CoreResult<Bound<'py, PyArrayDyn<f32>>> {
    let views = RoomSet::shared().augmented(Split::Test);
    Ok(to_numpy(
        py,
        &[views.len(), encoding::dim()],
        encode_all(&views),
    )?)
}

/// Each room of `scenes` (the family's scene arrays: `half_extents`, `counts`, `labels`,
/// `poses`, `sizes`) shuffled as a test start is: 1000 Brownian sub-steps, then overlaps
/// removed by simulation; room `i` from its own stream of `seed`. Every room is checked
/// first (objects inside the walls, positive sizes, no overlaps, finite numbers).
#[gen_stub_pyfunction(module = "dualgf._core.rooms")]
#[pyfunction]
#[pyo3(signature = (scenes, seed = 0))]
fn shuffle<'py>(py: Python<'py>, scenes: ArrayDict<'py>, seed: u64) -> CoreResult<ArrayDict<'py>> {
    let rooms = rooms_from_dict(&scenes)?;
    let config = RoomConfig::default();
    let shuffled = detach_interruptible(py, || {
        dualgf_sim::rooms::env::shuffle_rooms(&config, &rooms, seed)
    })??;
    Ok(scenes_to_dict(py, Rooms::scenes_to_arrays(&shuffled))?)
}

/// Every room of `scenes` in its 8 views (mirrored or not × 4 quarter turns), room-major:
/// view `k` of room `i` at `8 i + k`; the scene arrays of `8 N` rooms.
#[gen_stub_pyfunction(module = "dualgf._core.rooms")]
#[pyfunction]
fn views<'py>(py: Python<'py>, scenes: ArrayDict<'py>) -> CoreResult<ArrayDict<'py>> {
    let rooms = rooms_from_dict(&scenes)?;
    Ok(scenes_to_dict(
        py,
        Rooms::scenes_to_arrays(&dataset::views(&rooms)),
    )?)
}

/// The states `(N, d)` of the rooms of `scenes` (the family's state layout, padded to 8
/// objects).
#[gen_stub_pyfunction(module = "dualgf._core.rooms")]
#[pyfunction]
fn encode<'py>(py: Python<'py>, scenes: ArrayDict<'py>) -> CoreResult<Bound<'py, PyArrayDyn<f32>>> {
    let rooms = rooms_from_dict(&scenes)?;
    Ok(to_numpy(
        py,
        &[rooms.len(), encoding::dim()],
        encode_all(&rooms),
    )?)
}

fn encode_all(rooms: &[Room]) -> Vec<f32> {
    let d = encoding::dim();
    let mut states = vec![0.0f32; rooms.len() * d];
    for (room, out) in rooms.iter().zip(states.chunks_exact_mut(d)) {
        encoding::encode(room, out);
    }
    states
}

/// The rooms of the family's scene arrays, each checked.
fn rooms_from_dict(scenes: &ArrayDict<'_>) -> CoreResult<Vec<Room>> {
    let arrays = scenes_from_dict(&scenes.0, Rooms::SCENE_ARRAYS)?;
    let batch = arrays.i64s("counts", &[None])?.1[0];
    let rooms = Rooms::scenes_from_arrays(&arrays, batch)?;
    check_rooms(&rooms)?;
    Ok(rooms)
}
