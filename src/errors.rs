//! Every Rust error as a Python exception, in one place.
//!
//! The exception classes are defined in Python (`dualgf.errors`), so that they derive from
//! both `DualGFError` and the matching built-in (`ValueError`, `TypeError`, ...); they are
//! imported here once, by name, with `import_exception!`.

use dualgf_core::PlanError;
use dualgf_core::baselines::ConfigError;
use dualgf_core::networks::NetworkError;
use dualgf_sim::SimError;
use pyo3::prelude::*;

pyo3::import_exception!(dualgf.errors, ShapeError);
pyo3::import_exception!(dualgf.errors, DTypeError);
pyo3::import_exception!(dualgf.errors, NonFiniteError);
pyo3::import_exception!(dualgf.errors, InvalidInputError);
pyo3::import_exception!(dualgf.errors, UnknownTaskError);
pyo3::import_exception!(dualgf.errors, SamplingError);
pyo3::import_exception!(dualgf.errors, InvalidSceneError);
pyo3::import_exception!(dualgf.errors, FieldOutputError);
pyo3::import_exception!(dualgf.errors, UnsupportedError);
pyo3::import_exception!(dualgf.errors, FieldFileError);

/// A core error on its way to Python (a newtype, for the orphan rule).
pub struct CoreError(pub PyErr);

/// Result type of the binding functions.
pub type CoreResult<T> = Result<T, CoreError>;

impl From<CoreError> for PyErr {
    fn from(CoreError(e): CoreError) -> PyErr {
        e
    }
}

impl From<PyErr> for CoreError {
    fn from(e: PyErr) -> Self {
        CoreError(e)
    }
}

impl From<numpy::AsSliceError> for CoreError {
    fn from(e: numpy::AsSliceError) -> Self {
        CoreError(InvalidInputError::new_err(format!(
            "the array must be C-contiguous (use numpy.ascontiguousarray): {e}"
        )))
    }
}

impl From<SimError> for CoreError {
    fn from(e: SimError) -> Self {
        let message = e.to_string();
        CoreError(match e {
            SimError::Shape { .. } => ShapeError::new_err(message),
            SimError::NonFinite { .. } => NonFiniteError::new_err(message),
            SimError::OutOfRange { .. } => InvalidInputError::new_err(message),
            SimError::UnknownTask { .. } => UnknownTaskError::new_err(message),
            SimError::SamplingFailed(_) => SamplingError::new_err(message),
            SimError::InvalidScene(_) => InvalidSceneError::new_err(message),
            SimError::Interrupted => interrupted(),
        })
    }
}

thread_local! {
    /// The exception a signal handler raised while Rust work polled for signals.
    static PENDING_SIGNAL: std::cell::RefCell<Option<PyErr>> = const { std::cell::RefCell::new(None) };
}

/// The exception the signal's handler raised (KeyboardInterrupt for Ctrl-C), or a
/// KeyboardInterrupt where this thread did not see the signal (another thread's work was
/// interrupted: a signal stops all of it).
fn interrupted() -> PyErr {
    PENDING_SIGNAL
        .with(|pending| pending.borrow_mut().take())
        .unwrap_or_else(|| pyo3::exceptions::PyKeyboardInterrupt::new_err("interrupted"))
}

/// Runs `work` with the GIL released and Ctrl-C heard meanwhile
/// ([`dualgf_sim::interrupt::run_interruptible`]): the signal handler's exception when a
/// signal arrived before `work` returned (its result is then dropped).
pub fn detach_interruptible<T: Send>(
    py: Python<'_>,
    work: impl FnOnce() -> T + Send,
) -> CoreResult<T> {
    py.detach(|| dualgf_sim::interrupt::run_interruptible(work))
        .map_err(CoreError::from)
}

/// The hook of `dualgf_sim::interrupt`: runs Python's signal handlers (on the main thread;
/// elsewhere Python runs none) and keeps the exception one raised, for the binding to raise.
pub fn python_signal_pending() -> bool {
    Python::attach(|py| match py.check_signals() {
        Ok(()) => false,
        Err(err) => {
            PENDING_SIGNAL.with(|pending| *pending.borrow_mut() = Some(err));
            true
        }
    })
}

impl From<ConfigError> for CoreError {
    fn from(e: ConfigError) -> Self {
        CoreError(InvalidInputError::new_err(e.to_string()))
    }
}

impl From<NetworkError> for CoreError {
    fn from(e: NetworkError) -> Self {
        let message = e.to_string();
        CoreError(match e {
            NetworkError::Missing(_)
            | NetworkError::Shape { .. }
            | NetworkError::File(_)
            | NetworkError::Invalid(_) => FieldFileError::new_err(message),
            NetworkError::Unknown(_) => UnsupportedError::new_err(message),
            // A state the network cannot read (a ball class out of range).
            NetworkError::State(_) => InvalidInputError::new_err(message),
            NetworkError::Interrupted => interrupted(),
        })
    }
}

impl From<PlanError<PyErr>> for CoreError {
    fn from(e: PlanError<PyErr>) -> Self {
        match e {
            // The callback's own exception, unchanged.
            PlanError::Field { source, .. } => CoreError(source),
            PlanError::BadFieldOutput { .. } => CoreError(FieldOutputError::new_err(e.to_string())),
            PlanError::Sim(sim) => sim.into(),
            PlanError::Config(msg) => CoreError(InvalidInputError::new_err(msg)),
        }
    }
}

/// An `InvalidInputError` with `message`.
pub fn invalid_input(message: impl Into<String>) -> CoreError {
    CoreError(InvalidInputError::new_err(message.into()))
}

/// An `UnsupportedError`: a planner asked of a family it does not serve.
pub fn unsupported(message: impl Into<String>) -> CoreError {
    CoreError(UnsupportedError::new_err(message.into()))
}
