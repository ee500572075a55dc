//! Grippers and objects loaded once and handed to `render` and `trial`, with their metadata
//! as attributes.

use std::path::PathBuf;
use std::sync::Arc;

use graspbed::asset::{GripperAsset, ObjectAsset, Want, arg_path};
use pyo3::prelude::*;

use crate::calls::long_call;
use crate::errors;

/// A gripper (a folder with gripper.toml and its URDF), from `graspbed.load_gripper`.
#[pyclass(module = "graspbed", name = "Gripper", frozen)]
pub struct Gripper {
    pub asset: Arc<GripperAsset>,
}

#[pymethods]
impl Gripper {
    /// The folder name.
    #[getter]
    fn name(&self) -> &str {
        &self.asset.name
    }
    /// gripper.toml.
    #[getter]
    fn source(&self) -> PathBuf {
        self.asset.source.clone()
    }
    /// The URDF.
    #[getter]
    fn urdf(&self) -> PathBuf {
        self.asset.urdf.clone()
    }
    /// Friction coefficient of the fingers.
    #[getter]
    fn friction(&self) -> f32 {
        self.asset.friction
    }
    /// Pad-to-pad opening, m, at closure fractions 0 (closed) ..= 1 (open).
    #[getter]
    fn opening_table(&self) -> Vec<f32> {
        self.asset.opening_table.clone()
    }
    /// The widest opening, m.
    #[getter]
    fn max_opening(&self) -> f32 {
        self.asset.opening_table.iter().copied().fold(0.0, f32::max)
    }
    /// Rigid bodies of the hand.
    #[getter]
    fn bodies(&self) -> usize {
        self.asset.bodies.len()
    }
    /// Actuated joints.
    #[getter]
    fn actuators(&self) -> usize {
        self.asset.actuators.len()
    }
    /// What loaded but deserves attention.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.asset.warnings.clone()
    }
    fn __repr__(&self) -> String {
        format!(
            "<graspbed.Gripper {} ({} bodies, opening {:.3} m)>",
            self.asset.name,
            self.asset.bodies.len(),
            self.max_opening()
        )
    }
}

/// An object (a folder with object.toml, or a bare mesh), from `graspbed.load_object`.
#[pyclass(module = "graspbed", name = "Object", frozen)]
pub struct Object {
    pub asset: Arc<ObjectAsset>,
}

#[pymethods]
impl Object {
    /// Its name.
    #[getter]
    fn name(&self) -> &str {
        &self.asset.name
    }
    /// Its category (`mug`, `knife`, ...), None when unknown.
    #[getter]
    fn category(&self) -> Option<&'static str> {
        self.asset.category.map(|c| c.name())
    }
    /// The file or folder it came from.
    #[getter]
    fn source(&self) -> PathBuf {
        self.asset.source.clone()
    }
    /// The affordance labels it carries (the 18's names in the benchmark's order, then its
    /// free labels in file order); None without labels.
    #[getter]
    fn labels(&self) -> Option<Vec<String>> {
        self.asset.labels.as_ref().map(|l| l.carried_names())
    }
    /// Mass, kg.
    #[getter]
    fn mass(&self) -> f32 {
        self.asset.mass()
    }
    /// Friction coefficient.
    #[getter]
    fn friction(&self) -> f32 {
        self.asset.friction
    }
    /// Convex pieces of its collision shape.
    #[getter]
    fn hull_count(&self) -> usize {
        self.asset.hull_count
    }
    /// Mesh vertices.
    #[getter]
    fn vertices(&self) -> usize {
        self.asset.stats.vertices
    }
    /// Mesh triangles.
    #[getter]
    fn triangles(&self) -> usize {
        self.asset.stats.triangles
    }
    /// The mesh's bounding box, m: ((xmin, ymin, zmin), (xmax, ymax, zmax)).
    #[getter]
    fn aabb(&self) -> ([f32; 3], [f32; 3]) {
        (self.asset.stats.aabb_min, self.asset.stats.aabb_max)
    }
    /// Whether the mesh is closed.
    #[getter]
    fn watertight(&self) -> bool {
        self.asset.stats.watertight
    }
    /// What loaded but deserves attention.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.asset.warnings.clone()
    }
    fn __repr__(&self) -> String {
        format!(
            "<graspbed.Object {} ({}, {:.3} kg, labels: {})>",
            self.asset.name,
            self.category().unwrap_or("unknown"),
            self.asset.mass(),
            self.labels().map_or("none".into(), |l| l.join(", "))
        )
    }
}

/// Loads a gripper folder (looked up as the command line does: as given, then in
/// `$GRASPBED_HOME`, then among the embedded assets, e.g. `robots/franka_like`).
#[pyfunction]
pub fn load_gripper(py: Python<'_>, path: PathBuf) -> PyResult<Gripper> {
    long_call(py, "steps", None, move |_| {
        let path = arg_path(&path, Want::FolderWith("gripper.toml"));
        GripperAsset::load(&path)
            .map(|a| Gripper { asset: Arc::new(a) })
            .map_err(errors::asset)
    })
}

/// Loads an object folder or a bare mesh (looked up as `load_gripper` does).
#[pyfunction]
pub fn load_object(py: Python<'_>, path: PathBuf) -> PyResult<Object> {
    long_call(py, "steps", None, move |_| {
        let path = arg_path(&path, Want::FolderWithOrFile("object.toml"));
        ObjectAsset::load(&path)
            .map(|a| Object { asset: Arc::new(a) })
            .map_err(errors::asset)
    })
}

/// An `Object` argument, or a path to load one from.
pub fn object_arg(py: Python<'_>, obj: &Bound<'_, PyAny>) -> PyResult<Arc<ObjectAsset>> {
    if let Ok(o) = obj.cast::<Object>() {
        return Ok(o.get().asset.clone());
    }
    let path: PathBuf = obj.extract().map_err(|_| {
        errors::argument("expected a graspbed.Object or the path of an object folder or mesh")
    })?;
    Ok(load_object(py, path)?.asset)
}

/// A `Gripper` argument, or a path to load one from.
pub fn gripper_arg(py: Python<'_>, g: &Bound<'_, PyAny>) -> PyResult<Arc<GripperAsset>> {
    if let Ok(g) = g.cast::<Gripper>() {
        return Ok(g.get().asset.clone());
    }
    let path: PathBuf = g.extract().map_err(|_| {
        errors::argument("expected a graspbed.Gripper or the path of a gripper folder")
    })?;
    Ok(load_gripper(py, path)?.asset)
}
