//! Checked views of numpy arrays.

use numpy::{PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors::new_error;

/// A read-only view of a C-contiguous `f32` array of shape `shape` (`None` = any size on
/// that axis), or an exception naming `what` and the expected shape and dtype.
pub fn f32_array<'py>(
    what: &str,
    obj: &Bound<'py, PyAny>,
    shape: &[Option<usize>],
) -> PyResult<PyReadonlyArrayDyn<'py, f32>> {
    let expected = describe(shape);
    let array = obj.cast::<PyArrayDyn<f32>>().map_err(|_| {
        let got = obj
            .getattr("dtype")
            .map(|d| d.to_string())
            .unwrap_or_else(|_| obj.get_type().to_string());
        new_error(
            "DTypeError",
            format!("{what}: expected a float32 numpy array of shape {expected}, got {got}"),
        )
    })?;
    let dims = array.shape().to_vec();
    let fits = dims.len() == shape.len()
        && dims
            .iter()
            .zip(shape)
            .all(|(d, s)| s.is_none_or(|s| s == *d));
    if !fits {
        return Err(new_error(
            "ShapeError",
            format!("{what}: expected shape {expected}, got {dims:?}"),
        ));
    }
    if !array.is_c_contiguous() {
        return Err(new_error(
            "InvalidInputError",
            format!("{what}: the array must be C-contiguous (use numpy.ascontiguousarray)"),
        ));
    }
    Ok(array.readonly())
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
