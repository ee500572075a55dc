//! Python callables as graspbed affordance models, called in-process.
//!
//! A callable `f(points, instruction) -> scores` becomes a [`CallableModel`]; one wrapped by
//! `graspbed.batched` a [`BatchedModel`] that gathers the requests of concurrent trials into
//! one call of `f(list_of_points, list_of_instructions)`. Both implement the library's
//! [`AffordanceModel`], so their answers are validated as any model's (length, finite, in
//! [0, 1]) by `Model::predict`, and a failure is that trial's `ModelError`, never the run's.
//!
//! Each call runs on a thread of its own that takes the GIL for the call only; the trial's
//! thread waits for it at most the model timeout, as for an external model. A call past the
//! timeout is abandoned (Python cannot stop a running function): its thread finishes in the
//! background and its answer is dropped.

use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use graspbed::affordance::model::{AffordanceModel, Model, ModelError, ModelInput, ModelMetadata};
use numpy::{PyArray2, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyList, PyString};

use crate::errors;

/// `graspbed.batched(f, max_batch=16, max_wait_ms=5)`: a batch model, passed as `model=`.
#[pyclass(module = "graspbed", name = "Batched", frozen)]
pub struct Batched {
    f: Py<PyAny>,
    max_batch: usize,
    max_wait: Duration,
}

#[pymethods]
impl Batched {
    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "graspbed.batched({}, max_batch={}, max_wait_ms={})",
            callable_name(self.f.bind(py)),
            self.max_batch,
            self.max_wait.as_secs_f64() * 1e3
        )
    }
}

/// Wraps a batch callable `f(list_of_points, list_of_instructions) -> list of scores` as a
/// model: concurrent trials' requests are gathered until `max_batch` are waiting or the
/// first has waited `max_wait_ms`, then sent in one call. Each cloud's scores depend only on
/// that cloud, so results do not depend on how the batches formed.
#[pyfunction]
#[pyo3(signature = (f, max_batch = 16, max_wait_ms = 5.0))]
pub fn batched(f: Bound<'_, PyAny>, max_batch: usize, max_wait_ms: f64) -> PyResult<Batched> {
    if !f.is_callable() {
        return Err(errors::argument("batched() needs a callable"));
    }
    if max_batch == 0 {
        return Err(errors::argument("max_batch must be at least 1"));
    }
    if !(max_wait_ms.is_finite() && max_wait_ms >= 0.0) {
        return Err(errors::argument(format!(
            "max_wait_ms must be a non-negative number, got {max_wait_ms}"
        )));
    }
    Ok(Batched {
        f: f.unbind(),
        max_batch,
        max_wait: Duration::from_secs_f64(max_wait_ms / 1e3),
    })
}

/// What `model=` names: a SPEC string the library parses, or an in-process model with the
/// name it runs under in reports.
pub enum ModelArg {
    /// A SPEC (`oracle`, `learned`, `http://...`).
    Spec(String),
    /// A Python model.
    InProcess(String, Model),
}

impl ModelArg {
    /// Reads a `model=` argument: a str, a callable or a `graspbed.batched(...)`.
    pub fn from_py(model: &Bound<'_, PyAny>, timeout: Duration) -> PyResult<ModelArg> {
        if let Ok(spec) = model.cast::<PyString>() {
            return Ok(ModelArg::Spec(spec.extract()?));
        }
        if let Ok(b) = model.cast::<Batched>() {
            let b = b.get();
            let name = format!("python:{}", callable_name(b.f.bind(model.py())));
            let m = BatchedModel::start(
                b.f.clone_ref(model.py()),
                name.clone(),
                b.max_batch,
                b.max_wait,
                timeout,
            );
            return Ok(ModelArg::InProcess(name, Model::Blind(Arc::new(m))));
        }
        if model.is_callable() {
            let name = format!("python:{}", callable_name(model));
            let m = CallableModel {
                f: Arc::new(model.clone().unbind()),
                name: name.clone(),
                timeout,
            };
            return Ok(ModelArg::InProcess(name, Model::Blind(Arc::new(m))));
        }
        Err(errors::argument(format!(
            "model must be a SPEC string, a callable f(points, instruction) or graspbed.batched(f), got {}",
            model.get_type().name()?
        )))
    }
}

/// `__name__` of a callable (or of its type).
pub(crate) fn callable_name(f: &Bound<'_, PyAny>) -> String {
    f.getattr("__name__")
        .and_then(|n| n.extract::<String>())
        .or_else(|_| f.get_type().name().map(|n| n.to_string()))
        .unwrap_or_else(|_| "callable".into())
}

fn metadata(name: &str) -> ModelMetadata {
    ModelMetadata {
        name: name.to_string(),
        version: "python".into(),
    }
}

/// A Python exception as a model failure: its type and message.
pub(crate) fn failure(py: Python<'_>, e: &PyErr) -> ModelError {
    let kind = e
        .get_type(py)
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "Exception".into());
    let message = e.value(py).str().map(|s| s.to_string()).unwrap_or_default();
    ModelError::Failed(format!("{kind}: {message}"))
}

/// The points as an (N, 3) float32 array.
fn points_array<'py>(py: Python<'py>, points: &[[f32; 3]]) -> Bound<'py, PyArray2<f32>> {
    let flat: Vec<f32> = points.iter().flatten().copied().collect();
    numpy::PyArray1::from_vec(py, flat)
        .reshape([points.len(), 3])
        .expect("N x 3 values reshape to (N, 3)")
}

/// A model's answer as scores: anything `numpy.asarray(x, dtype=float32)` makes a 1-D array
/// of (validation then checks length and values).
fn scores(py: Python<'_>, answer: &Bound<'_, PyAny>) -> Result<Vec<f32>, ModelError> {
    let convert = || -> PyResult<Result<Vec<f32>, ModelError>> {
        let numpy = py.import("numpy")?;
        let kwargs = pyo3::types::PyDict::new(py);
        kwargs.set_item("dtype", numpy.getattr("float32")?)?;
        let array = numpy.getattr("asarray")?.call((answer,), Some(&kwargs))?;
        let array = match array.cast::<numpy::PyArray1<f32>>() {
            Ok(a) => a.clone(),
            Err(_) => {
                let shape: Vec<usize> = array.getattr("shape")?.extract()?;
                return Ok(Err(ModelError::Failed(format!(
                    "the model returned an array of shape {shape:?}: expected one score per point (shape (N,))"
                ))));
            }
        };
        let read: PyReadonlyArray1<'_, f32> = array.readonly();
        Ok(Ok(read.as_array().to_vec()))
    };
    convert().unwrap_or_else(|e| Err(failure(py, &e)))
}

/// Runs `call` on a thread of its own and waits at most `timeout` for its answer.
pub(crate) fn with_timeout<T: Send + 'static>(
    timeout: Duration,
    call: impl FnOnce() -> Result<T, ModelError> + Send + 'static,
) -> Result<T, ModelError> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(call());
    });
    wait(&rx, timeout)
}

fn wait<T>(rx: &Receiver<Result<T, ModelError>>, timeout: Duration) -> Result<T, ModelError> {
    match rx.recv_timeout(timeout) {
        Ok(result) => result,
        Err(RecvTimeoutError::Timeout) => Err(ModelError::Failed(format!(
            "no answer within {:.1} s (the timeout)",
            timeout.as_secs_f32()
        ))),
        Err(RecvTimeoutError::Disconnected) => Err(ModelError::Failed(
            "the model's call ended without an answer".into(),
        )),
    }
}

/// A Python callable `f(points, instruction) -> scores`.
pub struct CallableModel {
    f: Arc<Py<PyAny>>,
    name: String,
    timeout: Duration,
}

impl AffordanceModel for CallableModel {
    fn metadata(&self) -> ModelMetadata {
        metadata(&self.name)
    }

    fn predict(&self, input: &ModelInput) -> Result<Vec<f32>, ModelError> {
        let f = self.f.clone();
        let points = input.points.to_vec();
        let instruction = input.instruction.to_string();
        with_timeout(self.timeout, move || {
            Python::attach(|py| {
                let array = points_array(py, &points);
                match f.bind(py).call1((array, instruction)) {
                    Ok(answer) => scores(py, &answer),
                    Err(e) => Err(failure(py, &e)),
                }
            })
        })
    }
}

/// One cloud waiting for a batch.
struct Request {
    points: Vec<[f32; 3]>,
    instruction: String,
    reply: Sender<Result<Vec<f32>, ModelError>>,
}

/// A batch callable behind a queue: a collector thread forms batches and starts one call per
/// batch; each trial waits for its own cloud's answer.
pub struct BatchedModel {
    queue: Mutex<Sender<Request>>,
    name: String,
    timeout: Duration,
}

impl BatchedModel {
    /// Starts the collector; it ends when the model is dropped.
    fn start(
        f: Py<PyAny>,
        name: String,
        max_batch: usize,
        max_wait: Duration,
        timeout: Duration,
    ) -> BatchedModel {
        let (queue, requests) = mpsc::channel::<Request>();
        let f = Arc::new(f);
        std::thread::spawn(move || {
            while let Ok(first) = requests.recv() {
                let deadline = Instant::now() + max_wait;
                let mut batch = vec![first];
                while batch.len() < max_batch {
                    let left = deadline.saturating_duration_since(Instant::now());
                    match requests.recv_timeout(left) {
                        Ok(r) => batch.push(r),
                        Err(_) => break,
                    }
                }
                let f = f.clone();
                std::thread::spawn(move || call_batch(&f, batch));
            }
        });
        BatchedModel {
            queue: Mutex::new(queue),
            name,
            timeout,
        }
    }
}

/// One call of the batch callable; every request of the batch gets its answer (or the
/// batch's failure).
fn call_batch(f: &Py<PyAny>, batch: Vec<Request>) {
    let answers: Vec<Result<Vec<f32>, ModelError>> = Python::attach(|py| {
        let call = || -> PyResult<Vec<Result<Vec<f32>, ModelError>>> {
            let clouds = PyList::empty(py);
            let instructions = PyList::empty(py);
            for r in &batch {
                clouds.append(points_array(py, &r.points))?;
                instructions.append(&r.instruction)?;
            }
            let answer = f.bind(py).call1((clouds, instructions))?;
            let answers: Vec<Bound<'_, PyAny>> = answer.try_iter()?.collect::<PyResult<_>>()?;
            if answers.len() != batch.len() {
                let message = format!(
                    "the batch model returned {} results for {} clouds",
                    answers.len(),
                    batch.len()
                );
                return Ok(batch
                    .iter()
                    .map(|_| Err(ModelError::Failed(message.clone())))
                    .collect());
            }
            Ok(answers.iter().map(|a| scores(py, a)).collect())
        };
        call().unwrap_or_else(|e| {
            let failed = failure(py, &e);
            batch.iter().map(|_| Err(failed.clone())).collect()
        })
    });
    for (r, a) in batch.into_iter().zip(answers) {
        let _ = r.reply.send(a);
    }
}

impl AffordanceModel for BatchedModel {
    fn metadata(&self) -> ModelMetadata {
        metadata(&self.name)
    }

    fn predict(&self, input: &ModelInput) -> Result<Vec<f32>, ModelError> {
        let (reply, answer) = mpsc::channel();
        let request = Request {
            points: input.points.to_vec(),
            instruction: input.instruction.to_string(),
            reply,
        };
        self.queue
            .lock()
            .map_err(|_| ModelError::Failed("the batch queue is poisoned".into()))?
            .send(request)
            .map_err(|_| ModelError::Failed("the batch collector has stopped".into()))?;
        wait(&answer, self.timeout)
    }
}
