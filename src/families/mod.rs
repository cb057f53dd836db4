//! The bindings each family adds of its own, one submodule per family (`_core.navigation`,
//! `_core.balls`, `_core.rooms`): what the shared bindings (`VecEnv`, the samplers, the planner loops)
//! cannot express for every family at once.

use pyo3::prelude::*;

pub mod balls;
pub mod navigation;
pub mod rooms;

/// Adds each family's submodule to `_core` and to `sys.modules`, so that both
/// `from dualgf._core import navigation` and `import dualgf._core.navigation` work.
pub fn register(core: &Bound<'_, PyModule>) -> PyResult<()> {
    add_family(core, "navigation", navigation::register)?;
    add_family(core, "balls", balls::register)?;
    add_family(core, "rooms", rooms::register)?;
    Ok(())
}

fn add_family(
    core: &Bound<'_, PyModule>,
    name: &str,
    register: fn(&Bound<'_, PyModule>) -> PyResult<()>,
) -> PyResult<()> {
    let py = core.py();
    let module = PyModule::new(py, name)?;
    register(&module)?;
    core.add_submodule(&module)?;
    let qualified = format!("dualgf._core.{name}");
    module.setattr("__name__", &qualified)?;
    py.import("sys")?
        .getattr("modules")?
        .set_item(qualified, &module)?;
    Ok(())
}
