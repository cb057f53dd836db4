//! `dualgf._core`: the thin PyO3 layer over `dualgf-sim` and `dualgf-core`.
//!
//! Only conversions live here: numpy arrays in and out without copies where the layout
//! allows, the GIL released during pure Rust work, and Rust errors mapped onto the Python
//! exception hierarchy of `dualgf.errors`.

use pyo3::prelude::*;

mod arrays;
mod env;
mod errors;
mod families;
pub mod networks;
pub mod planning;

/// The compiled core of dualgf.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // Long Rust loops poll for Ctrl-C through this (dualgf_sim::interrupt).
    dualgf_sim::interrupt::set_hook(errors::python_signal_pending);
    env::register(m)?;
    planning::register(m)?;
    families::register(m)?;
    networks::register(m)?;
    Ok(())
}
// The type stubs: `cargo run --bin stub_gen` writes python/dualgf/_core/ from these.
pyo3_stub_gen::define_stub_info_gatherer!(stub_info);
pyo3_stub_gen::module_variable!("dualgf._core", "__version__", &str);
