//! `graspbed.run` and `graspbed.compare`: the library's runner and comparison on scenarios
//! given as values, with models given as SPEC strings or Python callables. The results come
//! back as the JSON text of report.json and compare.json (the Python side wraps them as
//! `graspbed.Report` and `graspbed.ComparisonReport`).

use std::time::Duration;

use graspbed::testbed::compare::{CompareOptions, Comparison, run_comparison_of};
use graspbed::testbed::runner::{Pool, RunOptions, run_scenarios_in};
use pyo3::prelude::*;
use pyo3::types::PyString;

use crate::calls::long_call;
use crate::models::ModelArg;
use crate::scenario::scenarios_arg;
use crate::{errors, json};

fn timeout(seconds: f64) -> PyResult<Duration> {
    if seconds.is_finite() && seconds > 0.0 {
        Ok(Duration::from_secs_f64(seconds))
    } else {
        Err(errors::argument(format!(
            "model_timeout must be a positive number of seconds, got {seconds}"
        )))
    }
}

/// Puts the model into the pool (a SPEC is started here, once, so a bad one is a
/// `graspbed.ModelError` before any trial); returns the name runs select it by.
fn pooled(models: &mut Pool, arg: ModelArg) -> PyResult<String> {
    match arg {
        ModelArg::Spec(s) => {
            models.get(&s).map_err(errors::model)?;
            Ok(s)
        }
        ModelArg::InProcess(name, model) => {
            // Two callables of one __name__ (two lambdas) are two models, told apart by a
            // suffix in the report, not one replacing the other in the pool.
            let mut unique = name.clone();
            let mut k = 2;
            while models.contains(&unique) {
                unique = format!("{name}#{k}");
                k += 1;
            }
            models.insert(&unique, model);
            Ok(unique)
        }
    }
}

/// Puts a `policy=` argument into the pool: a SPEC (a shipped name, `external:...`,
/// `http://...`, started here so a bad one raises before any trial) or a callable
/// `f(request) -> answer`; returns the name runs select it by.
fn pooled_policy(
    pool: &mut Pool,
    policy: &Bound<'_, PyAny>,
    timeout: Duration,
) -> PyResult<String> {
    if let Ok(spec) = policy.cast::<PyString>() {
        let spec: String = spec.extract()?;
        pool.policy(&spec).map_err(errors::argument)?;
        return Ok(spec);
    }
    if !policy.is_callable() {
        return Err(errors::argument(format!(
            "policy must be a name, a SPEC string or a callable f(request) -> answer, got {}",
            policy.get_type().name()?
        )));
    }
    let base = format!("python:{}", crate::models::callable_name(policy));
    let mut name = base.clone();
    let mut k = 2;
    while pool.contains_policy(&name) {
        name = format!("{base}#{k}");
        k += 1;
    }
    let p = crate::policies::CallablePolicy::new(policy.clone().unbind(), name.clone(), timeout);
    pool.insert_policy(&name, std::sync::Arc::new(p));
    Ok(name)
}

/// Runs scenarios; returns (report.json text, the summary table).
#[pyfunction]
#[pyo3(signature = (scenarios, model=None, policy=None, trials=None, seed=None, threads=None,
                    model_timeout=30.0))]
#[allow(clippy::too_many_arguments)]
pub fn run(
    py: Python<'_>,
    scenarios: &Bound<'_, PyAny>,
    model: Option<&Bound<'_, PyAny>>,
    policy: Option<&Bound<'_, PyAny>>,
    trials: Option<usize>,
    seed: Option<u64>,
    threads: Option<usize>,
    model_timeout: f64,
) -> PyResult<(String, String)> {
    let scenarios = scenarios_arg(scenarios)?;
    let timeout = timeout(model_timeout)?;
    let mut models = Pool::default();
    let model = model
        .map(|m| ModelArg::from_py(m, timeout))
        .transpose()?
        .map(|m| pooled(&mut models, m))
        .transpose()?;
    let policy = policy
        .map(|p| pooled_policy(&mut models, p, timeout))
        .transpose()?;
    let options = RunOptions {
        trials,
        seed,
        model,
        policy,
    };
    long_call(py, "trials", threads, move |progress| {
        let run =
            run_scenarios_in(scenarios, &options, &mut models, progress).map_err(errors::run)?;
        Ok((json::to_text(&run.report)?, run.report.table()))
    })
}

/// Compares policies x models on scenarios; returns (compare.json text, the per-trial
/// records as JSON text, the table).
#[pyfunction]
#[pyo3(signature = (scenarios, policies, models=None, trials=graspbed::testbed::compare::DEFAULT_TRIALS,
                    threads=None, model_timeout=30.0))]
pub fn compare(
    py: Python<'_>,
    scenarios: &Bound<'_, PyAny>,
    policies: Vec<Bound<'_, PyAny>>,
    models: Option<Vec<Bound<'_, PyAny>>>,
    trials: usize,
    threads: Option<usize>,
    model_timeout: f64,
) -> PyResult<(String, String, String)> {
    let scenarios = scenarios_arg(scenarios)?;
    let timeout = timeout(model_timeout)?;
    let mut pool = Pool::default();
    let mut names = Vec::new();
    for m in models.unwrap_or_default() {
        let arg = ModelArg::from_py(&m, timeout)?;
        names.push(pooled(&mut pool, arg)?);
    }
    let policies = policies
        .iter()
        .map(|p| pooled_policy(&mut pool, p, timeout))
        .collect::<PyResult<Vec<_>>>()?;
    let options = CompareOptions {
        scenarios: Vec::new(),
        policies,
        models: names,
        trials,
        shard: None,
    };
    long_call(py, "trials", threads, move |progress| {
        let part =
            run_comparison_of(scenarios, &options, &mut pool, progress).map_err(errors::compare)?;
        let comparison = Comparison::of(&part);
        Ok((
            json::to_text(&comparison)?,
            json::to_text(&part.cells)?,
            comparison.table(),
        ))
    })
}
