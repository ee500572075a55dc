//! Python callables as grasp planners, called in-process: `policy=f` where
//! `f(request: dict) -> dict` takes the request of docs/policy-protocol.md (its arrays as
//! float32 numpy arrays) and returns an answer of that protocol (numpy arrays allowed). The
//! answer is read and validated by the library's own protocol code, so a callable and an
//! `external:` planner are judged alike: a bad answer, an exception or a call past the
//! timeout is that trial's `PlannerError`.

use std::sync::Arc;
use std::time::Duration;

use graspbed::affordance::model::ModelError;
use graspbed::grasp::policy::wire::{self, PlannerInfo};
use graspbed::grasp::{GraspPolicy, GripperGeometry, Observation, PlannedGrasp, PolicyError};
use pyo3::prelude::*;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::models::{failure, with_timeout};

/// A Python callable planning grasps.
pub struct CallablePolicy {
    f: Arc<Py<PyAny>>,
    info: PlannerInfo,
    timeout: Duration,
}

impl CallablePolicy {
    /// `f` under `name`, each call given at most `timeout`.
    pub fn new(f: Py<PyAny>, name: String, timeout: Duration) -> CallablePolicy {
        CallablePolicy {
            f: Arc::new(f),
            info: PlannerInfo {
                name,
                version: "python".into(),
                binary: false,
                depth: false,
                batch: false,
            },
            timeout,
        }
    }
}

impl GraspPolicy for CallablePolicy {
    fn name(&self) -> &str {
        &self.info.name
    }

    fn plan(
        &self,
        observation: &Observation,
        gripper: &GripperGeometry,
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<PlannedGrasp>, PolicyError> {
        let request = wire::request(observation, gripper, &self.info, rng.next_u64());
        let text = serde_json::Value::Object(request).to_string();
        let f = self.f.clone();
        // The JSON text crosses to Python and back: graspbed._policy turns it into the dict
        // a planner gets and its answer into JSON, so the answer is parsed by the same code
        // as an external planner's.
        let answer = with_timeout(self.timeout, move || {
            Python::attach(|py| {
                let call = || -> PyResult<String> {
                    py.import("graspbed._policy")?
                        .call_method1("call", (f.bind(py), text))?
                        .extract()
                };
                call().map_err(|e| failure(py, &e))
            })
        })
        .map_err(|e| match e {
            ModelError::Failed(m) => PolicyError::Planner(m),
            other => PolicyError::Planner(other.to_string()),
        })?;
        let value: serde_json::Value = serde_json::from_str(&answer)
            .map_err(|e| PolicyError::Planner(format!("the answer is not JSON: {e}")))?;
        wire::parse_answer(&value, observation)
    }
}
