//! Placeholder until the analytic quality lands.
use rapier3d::math::Vector;
/// A contact.
pub struct ContactPoint {
    /// p
    pub point: Vector,
    /// n
    pub normal: Vector,
}
/// Options.
#[derive(Default)]
pub struct QualityOptions {
    /// mu
    pub friction: f32,
    /// edges
    pub cone_edges: usize,
    /// t
    pub torsional_friction: Option<f32>,
    /// r
    pub torque_scale: Option<f32>,
}
/// Quality.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct GraspQuality {
    /// s
    pub min_singular_value: f32,
    /// e
    pub epsilon: f32,
    /// fc
    pub force_closure: bool,
    /// n
    pub contacts: usize,
}
/// Quality.
pub fn grasp_quality(
    _c: &[ContactPoint],
    _com: Vector,
    _o: &QualityOptions,
) -> Option<GraspQuality> {
    None
}
