//! Conversions between numpy arrays and the crates' flat slices and scene arrays.

use dualgf_sim::{ArrayValues, NamedArray, SceneArrays};
use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use pyo3_stub_gen::{PyStubType, TypeInfo};

use crate::errors::{CoreError, CoreResult, DTypeError, InvalidInputError, ShapeError};

/// The stub type of the float arrays the bindings read.
const F32_ARRAY: &str = "numpy.typing.NDArray[numpy.float32]";

/// A float32 array argument, taken as any object so that [`f32_array`] can name what is
/// wrong with it (a wrong dtype, shape or layout) instead of PyO3's generic message.
#[derive(FromPyObject)]
#[pyo3(transparent)]
pub struct F32Input<'py>(pub Bound<'py, PyAny>);

impl<'py> std::ops::Deref for F32Input<'py> {
    type Target = Bound<'py, PyAny>;
    fn deref(&self) -> &Self::Target {
        &self.0
    }
}

impl PyStubType for F32Input<'_> {
    fn type_output() -> TypeInfo {
        stub_type(F32_ARRAY.to_string(), &["numpy", "numpy.typing"])
    }
}

/// A score field from Python: `f(states: float32[B, d]) -> float32[B, d_a]` (or both
/// fields side by side, when fused).
#[derive(FromPyObject)]
#[pyo3(transparent)]
pub struct FieldCallable(pub Py<PyAny>);

impl PyStubType for FieldCallable {
    fn type_output() -> TypeInfo {
        stub_type(
            format!("collections.abc.Callable[[{F32_ARRAY}], {F32_ARRAY}]"),
            &["collections.abc", "numpy", "numpy.typing"],
        )
    }
}

/// A dict of numpy arrays by name: scenes (float32 or int64) and network weights.
#[derive(FromPyObject, IntoPyObject)]
#[pyo3(transparent)]
pub struct ArrayDict<'py>(pub Bound<'py, PyDict>);

impl PyStubType for ArrayDict<'_> {
    fn type_output() -> TypeInfo {
        stub_type(
            "dict[str, numpy.typing.NDArray[typing.Any]]".into(),
            &["numpy", "numpy.typing", "typing"],
        )
    }
}

/// A stub type written out in full (`name`), with the modules it needs imported.
/// (`TypeInfo::with_module` would prefix the name with the module's last component.)
pub fn stub_type(name: String, modules: &[&str]) -> TypeInfo {
    TypeInfo {
        name,
        source_module: None,
        import: modules.iter().map(|&m| m.into()).collect(),
        type_refs: Default::default(),
    }
}

/// A read-only view of a C-contiguous `f32` array of shape `shape` (`None` = any size on
/// that axis), or an exception naming `what` and the expected shape and dtype.
pub fn f32_array<'py>(
    what: &str,
    obj: &Bound<'py, PyAny>,
    shape: &[Option<usize>],
) -> PyResult<PyReadonlyArrayDyn<'py, f32>> {
    typed_array(what, obj, shape, "float32")
}

/// A read-only view of a C-contiguous `u8` array of shape `shape` (pictures), or an exception
/// naming `what` and the expected shape and dtype.
pub fn u8_array<'py>(
    what: &str,
    obj: &Bound<'py, PyAny>,
    shape: &[Option<usize>],
) -> PyResult<PyReadonlyArrayDyn<'py, u8>> {
    typed_array(what, obj, shape, "uint8")
}

fn typed_array<'py, T: numpy::Element>(
    what: &str,
    obj: &Bound<'py, PyAny>,
    shape: &[Option<usize>],
    dtype: &str,
) -> PyResult<PyReadonlyArrayDyn<'py, T>> {
    let expected = describe(shape);
    let array = obj.cast::<PyArrayDyn<T>>().map_err(|_| {
        let got = obj
            .getattr("dtype")
            .map(|d| d.to_string())
            .unwrap_or_else(|_| obj.get_type().to_string());
        DTypeError::new_err(format!(
            "{what}: expected a {dtype} numpy array of shape {expected}, got {got}"
        ))
    })?;
    check_layout(what, array.shape(), array.is_c_contiguous(), shape)?;
    Ok(array.readonly())
}

fn check_layout(
    what: &str,
    dims: &[usize],
    contiguous: bool,
    shape: &[Option<usize>],
) -> PyResult<()> {
    let fits = dims.len() == shape.len()
        && dims
            .iter()
            .zip(shape)
            .all(|(d, s)| s.is_none_or(|s| s == *d));
    if !fits {
        return Err(ShapeError::new_err(format!(
            "{what}: expected shape {}, got {dims:?}",
            describe(shape)
        )));
    }
    if !contiguous {
        return Err(InvalidInputError::new_err(format!(
            "{what}: the array must be C-contiguous (use numpy.ascontiguousarray)"
        )));
    }
    Ok(())
}

fn describe(shape: &[Option<usize>]) -> String {
    let parts: Vec<String> = shape
        .iter()
        .map(|s| s.map_or("N".to_string(), |n| n.to_string()))
        .collect();
    if parts.len() == 1 {
        format!("({},)", parts[0])
    } else {
        format!("({})", parts.join(", "))
    }
}

/// `values` as a new numpy array of `shape`.
pub fn to_numpy<'py, T: numpy::Element>(
    py: Python<'py>,
    shape: &[usize],
    values: Vec<T>,
) -> PyResult<Bound<'py, PyArrayDyn<T>>> {
    ArrayD::from_shape_vec(IxDyn(shape), values)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| {
            pyo3::exceptions::PyRuntimeError::new_err(format!("array of shape {shape:?}: {e}"))
        })
}

/// Scene arrays as a dict of numpy arrays (float32 or int64).
pub fn scenes_to_dict<'py>(py: Python<'py>, scenes: SceneArrays) -> PyResult<ArrayDict<'py>> {
    let dict = PyDict::new(py);
    for a in scenes.arrays {
        match a.values {
            ArrayValues::F32(v) => dict.set_item(a.name, to_numpy(py, &a.shape, v)?)?,
            ArrayValues::I64(v) => dict.set_item(a.name, to_numpy(py, &a.shape, v)?)?,
        }
    }
    Ok(ArrayDict(dict))
}

/// A dict of numpy arrays as scene arrays: float32 arrays stay real, int64 arrays are
/// labels; `names` are the entries the family reads (others are refused).
pub fn scenes_from_dict(
    dict: &Bound<'_, PyDict>,
    names: &[&'static str],
) -> CoreResult<SceneArrays> {
    let mut arrays = Vec::new();
    for (key, value) in dict.iter() {
        let key: String = key.extract()?;
        let Some(name) = names.iter().copied().find(|n| *n == key) else {
            return Err(CoreError(InvalidInputError::new_err(format!(
                "unknown scene array {key:?}; this family takes {names:?}"
            ))));
        };
        if let Ok(a) = value.cast::<PyArrayDyn<f32>>() {
            check_layout(name, a.shape(), a.is_c_contiguous(), &vec![None; a.ndim()])?;
            let shape = a.shape().to_vec();
            arrays.push(NamedArray {
                name,
                shape,
                values: ArrayValues::F32(a.readonly().as_slice()?.to_vec()),
            });
        } else if let Ok(a) = value.cast::<PyArrayDyn<i64>>() {
            check_layout(name, a.shape(), a.is_c_contiguous(), &vec![None; a.ndim()])?;
            let shape = a.shape().to_vec();
            arrays.push(NamedArray {
                name,
                shape,
                values: ArrayValues::I64(a.readonly().as_slice()?.to_vec()),
            });
        } else {
            return Err(CoreError(DTypeError::new_err(format!(
                "scene array {name:?} must be a float32 or int64 numpy array"
            ))));
        }
    }
    Ok(SceneArrays { arrays })
}
