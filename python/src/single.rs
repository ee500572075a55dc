//! One thing at a time: `render` (one labelled view of an object, as numpy arrays) and
//! `trial` (one physical grasp, as the dict `graspbed trial --json` prints).

use graspbed::asset::pose::rotation_from_rpy;
use graspbed::data::render::{RenderOptions, object_view, partial_cloud};
use graspbed::grasp::table::trial_on_table_of;
use graspbed::grasp::{Disturbances, Grasp, TrialConfig};
use graspbed::math::{Pose, Vector};
use graspbed::sensor::DepthNoise;
use graspbed::sensor::camera::camera_matrix;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::assets::{gripper_arg, object_arg};
use crate::calls::long_call;
use crate::{errors, json};

/// An (rows, cols) array of `values`.
pub fn array2<'py, T: numpy::Element>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    values: Vec<T>,
) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyArray1::from_vec(py, values)
        .reshape([rows, cols])?
        .into_any())
}

/// Rows of fixed width as an (N, W) array.
pub fn rows<'py, const W: usize>(
    py: Python<'py>,
    rows: &[[f32; W]],
) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<f32> = rows.iter().flatten().copied().collect();
    array2(py, rows.len(), W, flat)
}

/// One view of `obj` standing in its rest pose on the table at the origin, as arrays:
/// `depth` (H x W float32, m, 0 = no return), `segmentation` (H x W int32: -1 nothing, 0 the
/// table, 1 the object), `points` and `normals` (N x 3 float32, world frame, the object's
/// pixels by farthest-point sampling), `labels` (N x 18 float32, when the object has labels),
/// `K` (3 x 3) and `camera_pose` (4 x 4 camera-to-world, OpenCV axes).
#[pyfunction]
#[pyo3(signature = (obj, eye=None, target=None, width=640, height=480, fov_y=45.0,
                    noise="none", seed=0, points=2048))]
#[allow(clippy::too_many_arguments)]
pub fn render<'py>(
    py: Python<'py>,
    obj: &Bound<'py, PyAny>,
    eye: Option<[f32; 3]>,
    target: Option<[f32; 3]>,
    width: u32,
    height: u32,
    fov_y: f32,
    noise: &str,
    seed: u64,
    points: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let asset = object_arg(py, obj)?;
    let noise = DepthNoise::preset(noise).ok_or_else(|| {
        errors::argument(format!(
            "noise `{noise}` is not a preset: use none, gaussian or kinect"
        ))
    })?;
    let options = RenderOptions {
        eye,
        target,
        width,
        height,
        fov_y_deg: fov_y,
        noise,
        points,
        label: None,
        seed,
    };
    let (frame, cloud) = long_call(py, "views", None, |_| {
        let frame = object_view(&asset, &options).map_err(errors::render)?;
        let cloud = partial_cloud(&frame, &asset, options.points, options.seed);
        Ok((frame, cloud))
    })?;
    let (h, w) = (height as usize, width as usize);
    let out = PyDict::new(py);
    out.set_item("depth", array2(py, h, w, frame.depth_image())?)?;
    out.set_item("segmentation", array2(py, h, w, frame.segmentation())?)?;
    out.set_item("points", rows(py, &cloud.points)?)?;
    out.set_item("normals", rows(py, &cloud.normals)?)?;
    if !cloud.labels.is_empty() {
        out.set_item("labels", rows(py, &cloud.labels)?)?;
    }
    let k = frame.camera.intrinsics.matrix();
    out.set_item("K", rows(py, &k)?)?;
    out.set_item("camera_pose", rows(py, &camera_matrix(&frame.camera.pose))?)?;
    Ok(out)
}

/// One grasp of `obj` standing in its rest pose on the table at the origin: the TCP at `xyz`
/// (m) turned by fixed-axis `rpy` (rad; TCP z = approach, default pointing down), opened to
/// `width` m (default: fully) before closing, then `tugs` tugs and a shake if asked. Returns
/// the outcome as `graspbed trial --json` prints it.
#[pyfunction]
#[pyo3(signature = (gripper, obj, xyz, rpy=[std::f32::consts::PI, 0.0, 0.0], width=None,
                    tugs=0, shake=false, seed=0))]
#[allow(clippy::too_many_arguments)]
pub fn trial<'py>(
    py: Python<'py>,
    gripper: &Bound<'py, PyAny>,
    obj: &Bound<'py, PyAny>,
    xyz: [f32; 3],
    rpy: [f32; 3],
    width: Option<f32>,
    tugs: usize,
    shake: bool,
    seed: u64,
) -> PyResult<Bound<'py, PyAny>> {
    if let Some(w) = width
        && !(w.is_finite() && w > 0.0)
    {
        return Err(errors::argument(format!(
            "width must be a positive number of metres, got {w}"
        )));
    }
    if !xyz.iter().chain(&rpy).all(|v| v.is_finite()) {
        return Err(errors::argument("xyz and rpy must be finite numbers"));
    }
    let gripper = gripper_arg(py, gripper)?;
    let object = object_arg(py, obj)?;
    let grasp = Grasp {
        tcp: Pose::from_parts(Vector::from(xyz), rotation_from_rpy(rpy)),
        width,
    };
    let config = TrialConfig {
        disturbances: Disturbances {
            tugs,
            shake,
            ..Disturbances::default()
        },
        ..TrialConfig::default()
    };
    let text = long_call(py, "trials", None, |_| {
        let outcome = trial_on_table_of(&gripper, &object, &grasp, &config, seed);
        json::to_text(&outcome)
    })?;
    json::loads(py, &text)
}
