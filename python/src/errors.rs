//! graspbed's errors as Python exceptions: one class per error family of the library, all
//! subclasses of `graspbed.GraspbedError`, each carrying the library's message (which names
//! the file, the element and the line).

use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;

use graspbed::data::render::RenderCommandError;
use graspbed::testbed::compare::CompareError as LibCompareError;
use graspbed::testbed::runner::RunError;

create_exception!(
    graspbed,
    GraspbedError,
    PyException,
    "The base class of every error graspbed raises."
);
create_exception!(
    graspbed,
    AssetError,
    GraspbedError,
    "A gripper, object or mesh cannot be read or used (the message names the file and element)."
);
create_exception!(
    graspbed,
    ScenarioError,
    GraspbedError,
    "A scenario (file or fields) is wrong: the message names the file, the line and the field."
);
create_exception!(
    graspbed,
    ModelError,
    GraspbedError,
    "A model SPEC selects no model or the model cannot start."
);
create_exception!(
    graspbed,
    RenderError,
    GraspbedError,
    "A view cannot be rendered (unusable camera, object not in view)."
);
create_exception!(
    graspbed,
    CompareError,
    GraspbedError,
    "A comparison's options are unusable."
);
create_exception!(
    graspbed,
    ArgumentError,
    GraspbedError,
    "An argument of a graspbed function has an unusable value."
);
create_exception!(
    graspbed,
    InternalError,
    GraspbedError,
    "graspbed panicked: a bug, reported with the panic's message instead of ending Python."
);

/// Adds the exception classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("GraspbedError", py.get_type::<GraspbedError>())?;
    m.add("AssetError", py.get_type::<AssetError>())?;
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("RenderError", py.get_type::<RenderError>())?;
    m.add("CompareError", py.get_type::<CompareError>())?;
    m.add("ArgumentError", py.get_type::<ArgumentError>())?;
    m.add("InternalError", py.get_type::<InternalError>())?;
    Ok(())
}

/// An [`AssetError`] of the library.
pub fn asset(e: graspbed::asset::AssetError) -> PyErr {
    AssetError::new_err(e.to_string())
}

/// A [`ScenarioError`] of the library.
pub fn scenario(e: graspbed::testbed::scenario::ScenarioError) -> PyErr {
    ScenarioError::new_err(e.to_string())
}

/// A model SPEC that selects no model or cannot start.
pub fn model(message: String) -> PyErr {
    ModelError::new_err(message)
}

/// An unusable argument value.
pub fn argument(message: impl Into<String>) -> PyErr {
    ArgumentError::new_err(message.into())
}

/// A panic caught at the boundary.
pub fn panicked(message: String) -> PyErr {
    InternalError::new_err(format!("graspbed panicked (a bug): {message}"))
}

/// A failed render.
pub fn render(e: RenderCommandError) -> PyErr {
    match e {
        RenderCommandError::Asset(e) => asset(e),
        e => RenderError::new_err(e.to_string()),
    }
}

/// A run that stopped; `Cancelled` only happens after Ctrl-C, which [`crate::calls`] raises
/// as KeyboardInterrupt before this is seen.
pub fn run(e: RunError) -> PyErr {
    match e {
        RunError::Scenario(e) => scenario(e),
        RunError::Cancelled(c) => GraspbedError::new_err(c.to_string()),
    }
}

/// A comparison that stopped.
pub fn compare(e: LibCompareError) -> PyErr {
    match e {
        LibCompareError::Scenario(e) => scenario(e),
        e => CompareError::new_err(e.to_string()),
    }
}

/// A view that cannot be rendered, in words.
pub fn render_message(message: String) -> PyErr {
    RenderError::new_err(message)
}
