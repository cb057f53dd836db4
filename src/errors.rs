//! Rust errors as Python exceptions.
//!
//! The exception classes are defined in Python (`dualgf.errors`), so that they can derive
//! from both `DualGFError` and the matching built-in (`ValueError`, `TypeError`, ...).

use dualgf_sim::SimError;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyType;

/// A core error on its way to Python (a newtype, for the orphan rule).
pub struct CoreError(pub SimError);

impl From<SimError> for CoreError {
    fn from(e: SimError) -> Self {
        CoreError(e)
    }
}

impl From<CoreError> for PyErr {
    fn from(CoreError(e): CoreError) -> PyErr {
        let class = match &e {
            SimError::Shape { .. } => "ShapeError",
            SimError::NonFinite { .. } => "NonFiniteError",
            SimError::OutOfRange { .. } => "InvalidInputError",
            SimError::UnknownTask { .. } => "UnknownTaskError",
            SimError::SamplingFailed(_) => "SamplingError",
            SimError::InvalidScene(_) => "InvalidSceneError",
        };
        new_error(class, e.to_string())
    }
}

/// An exception of class `dualgf.errors.<class>` with `message`.
pub fn new_error(class: &str, message: String) -> PyErr {
    Python::attach(|py| {
        let lookup = || -> PyResult<Bound<'_, PyType>> {
            Ok(py
                .import("dualgf.errors")?
                .getattr(class)?
                .cast_into::<PyType>()?)
        };
        match lookup() {
            Ok(cls) => PyErr::from_type(cls, message),
            Err(_) => PyRuntimeError::new_err(format!("{class}: {message}")),
        }
    })
}

/// Result type of the binding functions.
pub type CoreResult<T> = Result<T, CoreError>;
