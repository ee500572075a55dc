//! Bowls: a flat-footed ceramic shell whose wall blends a cone (`roundness` 0) with a quarter
//! ellipse (`roundness` 1), open at the top.
//!
//! Labels: contain = inside and rim, pourable = the lip, wrap_grasp = outer wall.

use super::math::lerp;
use super::mesh::Shape;
use super::vessel::Vessel;
use super::{Draft, Params};

const BODY: u8 = 0;
const LIP: f64 = 0.01;
const CERAMIC_DENSITY: f64 = 2300.0;

pub(super) fn build(p: &mut Params) -> Draft {
    let r_rim = p.uniform("rim_diameter", 0.12, 0.18) / 2.0;
    let height = p.uniform("height", 0.05, 0.085);
    let r_foot = r_rim * p.uniform("foot_to_rim_radius", 0.38, 0.55);
    let roundness = p.uniform("roundness", 0.0, 1.0);
    let wall = p.uniform("wall", 0.003, 0.006);
    let fillet = p.uniform("foot_fillet", 0.008, 0.014);
    let friction = 0.6 + 0.2 * p.unit();

    let radius = move |z: f64| {
        let t = (z / height).clamp(0.0, 1.0);
        let cone = t;
        let ellipse = (1.0 - (1.0 - t) * (1.0 - t)).sqrt();
        r_foot + (r_rim - r_foot) * lerp(cone, ellipse, roundness)
    };
    let vessel = Vessel {
        radius: &radius,
        height,
        wall,
        fillet,
        lip: LIP,
        coarse: 0.008,
        segments: 48,
    };
    let mut shape = Shape::default();
    let marks = vessel.add_to(&mut shape, BODY);

    vessel.mark(&mut shape, BODY, marks);
    let volume = shape.part_volume(BODY);
    Draft {
        shape,
        mass_kg: (volume * CERAMIC_DENSITY).clamp(0.15, 0.6),
        friction,
        part_density: None,
    }
}
