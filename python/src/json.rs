//! Values crossing as JSON text. graspbed's results are serde values; serialising them with
//! serde_json and reading them with Python's `json` gives exactly the numbers report.json and
//! `--json` print (f32 fields written in their shortest form), which a direct conversion of
//! each f32 to a Python float would not.

use pyo3::prelude::*;

/// `json.loads(text)`.
pub fn loads<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// `json.dumps(value)`: how Python fields reach graspbed's serde types.
pub fn dumps(value: &Bound<'_, PyAny>) -> PyResult<String> {
    value
        .py()
        .import("json")?
        .call_method1("dumps", (value,))?
        .extract()
}

/// The serde_json text of a graspbed value (what report.json holds).
pub fn to_text<T: serde::Serialize>(value: &T) -> PyResult<String> {
    serde_json::to_string(value).map_err(|e| crate::errors::panicked(e.to_string()))
}
