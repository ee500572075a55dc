//! `graspbed._graspbed`, the extension module of the graspbed Python package (python/): the
//! library's functions with numpy in and out. Each function is a thin layer over one library
//! call (docs/python.md lists them); the pure-Python package in python/graspbed/ wraps the
//! results (reports, the Gymnasium environment, the console script).

mod assets;
mod calls;
mod cli;
mod env;
mod errors;
mod json;
mod models;
mod policies;
mod run;
mod scenario;
mod single;

use pyo3::prelude::*;

/// The same allocator as the graspbed binary (src/main.rs): trials allocate and free
/// frame-sized buffers many times a second.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[pymodule]
fn _graspbed(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    m.add_class::<assets::Gripper>()?;
    m.add_class::<assets::Object>()?;
    m.add_class::<scenario::Scenario>()?;
    m.add_class::<models::Batched>()?;
    m.add_class::<env::Episodes>()?;
    m.add_function(wrap_pyfunction!(assets::load_gripper, m)?)?;
    m.add_function(wrap_pyfunction!(assets::load_object, m)?)?;
    m.add_function(wrap_pyfunction!(single::render, m)?)?;
    m.add_function(wrap_pyfunction!(single::trial, m)?)?;
    m.add_function(wrap_pyfunction!(models::batched, m)?)?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(run::compare, m)?)?;
    m.add_function(wrap_pyfunction!(cli::cli, m)?)?;
    Ok(())
}
