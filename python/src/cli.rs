//! The command line inside the extension: the wheel's `graspbed` console script calls
//! [`cli`], which runs the library's `graspbed::cli::main`, so a pip install has the whole
//! command line without a Rust toolchain.

use std::process::ExitCode;

use pyo3::prelude::*;

/// Runs `graspbed ARGS...` (`argv[0]` is the program name) with the GIL released; returns
/// the exit status.
#[pyfunction]
pub fn cli(py: Python<'_>, argv: Vec<String>) -> i32 {
    let code = py.detach(|| {
        graspbed::panic::catch(|| graspbed::cli::main(argv)).unwrap_or_else(|message| {
            eprintln!("graspbed: error: graspbed panicked (a bug): {message}");
            ExitCode::FAILURE
        })
    });
    // `main` returns 0, 1 (an error) or 2 (bad arguments); ExitCode keeps its number private.
    if code == ExitCode::SUCCESS {
        0
    } else if code == ExitCode::from(2) {
        2
    } else {
        1
    }
}
