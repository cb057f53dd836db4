//! Lets `cargo test` / `cargo bench` binaries of the bindings crate find libpython at run
//! time (maturin builds of the extension module do not link it).
fn main() {
    pyo3_build_config::add_libpython_rpath_link_args();
}
