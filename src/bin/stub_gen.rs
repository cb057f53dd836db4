//! Writes the type stubs of `dualgf._core` from the bindings' source (pyo3-stub-gen):
//! `cargo run --bin stub_gen` at the repository root. CI runs it and fails when the
//! committed stubs differ.

fn main() -> pyo3_stub_gen::Result<()> {
    _core::stub_info()?.generate()?;
    Ok(())
}
