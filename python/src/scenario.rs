//! `graspbed.Scenario`: a scenario file, or the same fields given as keyword arguments
//! (checked by the file's parser through `ScenarioBuilder::from_fields`, so both take the
//! same defaults and the same checks).

use std::path::PathBuf;

use graspbed::testbed::scenario::{Scenario as LibScenario, ScenarioBuilder, scenario_files};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyType};

use crate::{errors, json};

/// A validated scenario.
#[pyclass(module = "graspbed", name = "Scenario", frozen)]
#[derive(Clone)]
pub struct Scenario {
    pub inner: LibScenario,
}

#[pymethods]
impl Scenario {
    /// A scenario from the fields of a scenario file (scenarios/README.md): `name`,
    /// `gripper`, `instruction`, `object=[{"path": ...}]`, `camera=[...]`,
    /// `sensor={"noise": "kinect"}`, `trials`, `seed`, `model`, `policy`, `expect={...}`, ...
    /// Relative paths are looked up from `base_dir` (default: the working folder), then
    /// `$GRASPBED_HOME`, then the embedded assets.
    #[new]
    #[pyo3(signature = (base_dir=None, **fields))]
    fn new(base_dir: Option<PathBuf>, fields: Option<&Bound<'_, PyDict>>) -> PyResult<Scenario> {
        let table = match fields {
            Some(f) => {
                let text = json::dumps(f.as_any())?;
                let value: serde_json::Value = serde_json::from_str(&text)
                    .map_err(|e| errors::argument(format!("scenario fields: {e}")))?;
                match toml::Value::try_from(value) {
                    Ok(toml::Value::Table(t)) => t,
                    Ok(_) => toml::Table::new(),
                    Err(e) => {
                        return Err(errors::argument(format!(
                            "scenario fields must be TOML values (no None): {e}"
                        )));
                    }
                }
            }
            None => toml::Table::new(),
        };
        let mut builder = ScenarioBuilder::from_fields(table);
        if let Some(dir) = base_dir {
            builder = builder.base_dir(dir);
        }
        builder
            .build()
            .map(|inner| Scenario { inner })
            .map_err(errors::scenario)
    }

    /// Reads and checks a scenario file (`scenarios/mug_handle.toml` is found among the
    /// embedded assets from any folder).
    #[classmethod]
    fn load(_cls: &Bound<'_, PyType>, path: PathBuf) -> PyResult<Scenario> {
        let files = scenario_files(std::slice::from_ref(&path)).map_err(errors::scenario)?;
        match files.as_slice() {
            [file] => LibScenario::load(file)
                .map(|inner| Scenario { inner })
                .map_err(errors::scenario),
            _ => Err(errors::argument(format!(
                "{} is a folder of {} scenarios: load one file (graspbed.run takes folders)",
                path.display(),
                files.len()
            ))),
        }
    }

    /// Its name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }
    /// Trials per run.
    #[getter]
    fn trials(&self) -> usize {
        self.inner.trials
    }
    /// The seed every trial derives from.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }
    /// The instruction given to the model.
    #[getter]
    fn instruction(&self) -> &str {
        &self.inner.instruction
    }
    /// The model SPEC.
    #[getter]
    fn model(&self) -> &str {
        &self.inner.model.value
    }
    /// The policy name.
    #[getter]
    fn policy(&self) -> &str {
        &self.inner.policy.value
    }
    /// The file it came from (for built scenarios, `NAME.toml` in `base_dir`).
    #[getter]
    fn file(&self) -> PathBuf {
        self.inner.file.clone()
    }
    /// The gripper folder (resolved).
    #[getter]
    fn gripper(&self) -> PathBuf {
        self.inner.gripper.clone()
    }
    /// Number of cameras.
    #[getter]
    fn cameras(&self) -> usize {
        self.inner.cameras.len()
    }

    /// Everything graspbed read, as a dict (resolved paths, defaults filled in).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json::loads(py, &json::to_text(&self.inner)?)
    }

    fn __repr__(&self) -> String {
        format!(
            "<graspbed.Scenario {} ({} trials, policy {}, model {})>",
            self.inner.name, self.inner.trials, self.inner.policy.value, self.inner.model.value
        )
    }
}

/// The scenarios of a `run`/`compare` argument: a Scenario, a path (file or folder), or a
/// list of them.
pub fn scenarios_arg(arg: &Bound<'_, PyAny>) -> PyResult<Vec<LibScenario>> {
    let one = |item: &Bound<'_, PyAny>| -> PyResult<Vec<LibScenario>> {
        if let Ok(s) = item.cast::<Scenario>() {
            return Ok(vec![s.get().inner.clone()]);
        }
        let path: PathBuf = item.extract().map_err(|_| {
            errors::argument(
                "expected a graspbed.Scenario, a scenario file or folder, or a list of them",
            )
        })?;
        scenario_files(&[path])
            .map_err(errors::scenario)?
            .iter()
            .map(|f| LibScenario::load(f).map_err(errors::scenario))
            .collect()
    };
    if arg.cast::<pyo3::types::PyList>().is_ok() || arg.cast::<pyo3::types::PyTuple>().is_ok() {
        let mut out = Vec::new();
        for item in arg.try_iter()? {
            out.extend(one(&item?)?);
        }
        return Ok(out);
    }
    one(arg)
}
