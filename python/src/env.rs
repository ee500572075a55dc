//! The Rust half of `graspbed.env.GraspEnv`: a scenario's trials one at a time, observed by
//! the library's `view_trial` and executed by `execute_view` with a grasp chosen in Python.

use std::sync::{Arc, Mutex};

use graspbed::grasp::Grasp;
use graspbed::math::{Matrix, Pose, Rotation, Vector};
use graspbed::sensor::camera::camera_matrix;
use graspbed::testbed::episode::{ScenarioAssets, TrialView, execute_view, view_trial};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::calls::long_call;
use crate::scenario::Scenario;
use crate::single::{array2, rows};
use crate::{errors, json};

/// A scenario's trials for an agent: `observe(trial)` then `execute(...)`.
#[pyclass(module = "graspbed._graspbed", name = "Episodes", frozen)]
pub struct Episodes {
    assets: Arc<ScenarioAssets>,
    pending: Mutex<Option<TrialView>>,
}

/// A TCP pose from a 4x4 matrix (rotation columns must be orthonormal).
fn pose_of_matrix(m: [[f32; 4]; 4]) -> PyResult<Pose> {
    let col = |j: usize| Vector::new(m[0][j], m[1][j], m[2][j]);
    let (x, y, z) = (col(0), col(1), col(2));
    let orthonormal = [x, y, z].iter().all(|c| (c.length() - 1.0).abs() < 1e-3)
        && x.dot(y).abs() < 1e-3
        && y.dot(z).abs() < 1e-3
        && x.dot(z).abs() < 1e-3
        && x.cross(y).dot(z) > 0.0;
    if !orthonormal || m.iter().flatten().any(|v| !v.is_finite()) {
        return Err(errors::argument(
            "pose must be a 4x4 rigid transform (orthonormal, right-handed rotation)",
        ));
    }
    let rotation = Rotation::from_mat3(&Matrix::from_cols(x, y, z)).normalize();
    Ok(Pose::from_parts(col(3), rotation))
}

#[pymethods]
impl Episodes {
    #[new]
    #[pyo3(signature = (scenario, seed=None))]
    fn new(py: Python<'_>, scenario: &Scenario, seed: Option<u64>) -> PyResult<Episodes> {
        let mut s = scenario.inner.clone();
        if let Some(seed) = seed {
            s.seed = seed;
        }
        let assets = long_call(py, "steps", None, move |_| {
            ScenarioAssets::load(s).map_err(errors::scenario)
        })?;
        Ok(Episodes {
            assets: Arc::new(assets),
            pending: Mutex::new(None),
        })
    }

    /// The widest opening of the scenario's gripper, m.
    #[getter]
    fn max_opening(&self) -> f32 {
        self.assets.geometry.max_opening
    }

    /// Points per observation.
    #[getter]
    fn points(&self) -> usize {
        self.assets.scenario.points
    }

    /// Each camera's (height, width).
    #[getter]
    fn image_sizes(&self) -> Vec<(u32, u32)> {
        self.assets
            .scenario
            .cameras
            .iter()
            .map(|c| (c.height, c.width))
            .collect()
    }

    /// Places, settles and renders trial `index`; returns the observation.
    fn observe<'py>(&self, py: Python<'py>, index: usize) -> PyResult<Bound<'py, PyDict>> {
        let assets = self.assets.clone();
        let view = long_call(py, "trials", None, move |_| {
            view_trial(&assets, index).map_err(errors::render_message)
        })?;
        let obs = PyDict::new(py);
        obs.set_item("points", rows(py, view.points())?)?;
        obs.set_item("normals", rows(py, view.normals())?)?;
        obs.set_item("instruction", &self.assets.scenario.instruction)?;
        let (depth, k, pose) = (PyList::empty(py), PyList::empty(py), PyList::empty(py));
        for c in view.cameras() {
            let i = &c.camera.intrinsics;
            let frame = match &c.depth {
                Some(f) => f.depth_image_in(&c.camera),
                None => vec![0.0; i.pixel_count()],
            };
            depth.append(array2(py, i.height as usize, i.width as usize, frame)?)?;
            k.append(rows(py, &i.matrix())?)?;
            pose.append(rows(py, &camera_matrix(&c.camera.pose))?)?;
        }
        obs.set_item("depth", depth)?;
        obs.set_item("K", k)?;
        obs.set_item("camera_pose", pose)?;
        obs.set_item("trial", view.index())?;
        obs.set_item("seed", view.seed())?;
        *self
            .pending
            .lock()
            .map_err(|_| errors::panicked("poisoned".into()))? = Some(view);
        Ok(obs)
    }

    /// Executes a grasp in the observed trial: a 4x4 TCP `pose`, or `xyz` with `quat_wxyz`;
    /// `width` m (None: fully open). Returns the trial record (report.json's layout).
    #[pyo3(signature = (pose=None, xyz=None, quat_wxyz=None, width=None))]
    fn execute<'py>(
        &self,
        py: Python<'py>,
        pose: Option<[[f32; 4]; 4]>,
        xyz: Option<[f32; 3]>,
        quat_wxyz: Option<[f32; 4]>,
        width: Option<f32>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let tcp = match (pose, xyz, quat_wxyz) {
            (Some(m), None, None) => pose_of_matrix(m)?,
            (None, Some(p), Some([w, x, y, z])) => {
                let q = Rotation::from_xyzw(x, y, z, w);
                if !(q.length().is_finite() && (q.length() - 1.0).abs() < 1e-3) {
                    return Err(errors::argument("quat_wxyz must be a unit quaternion"));
                }
                Pose::from_parts(Vector::from(p), q.normalize())
            }
            _ => {
                return Err(errors::argument(
                    "a grasp is {\"pose\": 4x4} or {\"xyz\": [x, y, z], \"quat_wxyz\": [w, x, y, z]}",
                ));
            }
        };
        if let Some(w) = width
            && !(w.is_finite() && w > 0.0)
        {
            return Err(errors::argument(format!(
                "width must be a positive number of metres, got {w}"
            )));
        }
        let view = self
            .pending
            .lock()
            .map_err(|_| errors::panicked("poisoned".into()))?
            .take()
            .ok_or_else(|| errors::argument("call reset() before step(): no trial is observed"))?;
        let assets = self.assets.clone();
        let text = long_call(py, "trials", None, move |_| {
            json::to_text(&execute_view(&assets, view, Grasp { tcp, width }))
        })?;
        json::loads(py, &text)
    }
}
