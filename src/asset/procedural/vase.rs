//! Vases: a ceramic shell through base, belly, neck and a flared lip (a smooth Hermite
//! radius curve), open at the top.
//!
//! Labels: contain = inside and rim, pourable = the lip, wrap_grasp = outer body and neck.

use super::mesh::Shape;
use super::vessel::Vessel;
use super::{Draft, Params};

const BODY: u8 = 0;
const LIP: f64 = 0.012;
const CERAMIC_DENSITY: f64 = 2300.0;

pub(super) fn build(p: &mut Params) -> Draft {
    let height = p.uniform("height", 0.15, 0.30);
    let r_belly = p.uniform("belly_diameter", 0.09, 0.16) / 2.0;
    let r_base = r_belly * p.uniform("base_to_belly_radius", 0.55, 0.85);
    let z_belly = height * p.uniform("belly_height", 0.3, 0.5);
    let r_neck = r_belly * p.uniform("neck_to_belly_radius", 0.4, 0.62);
    let z_neck = height * p.uniform("neck_height", 0.74, 0.88);
    let r_lip = r_neck * p.uniform("lip_to_neck_radius", 1.05, 1.45);
    let wall = p.uniform("wall", 0.003, 0.005);
    let fillet = p.uniform("foot_fillet", 0.006, 0.012);
    let friction = 0.6 + 0.2 * p.unit();

    // (z, r, dr/dz): zero slope at the base, the belly's maximum and the neck's minimum.
    let lip_slope = 1.5 * (r_lip - r_neck) / (height - z_neck);
    let knots = [
        (fillet, r_base, 0.0),
        (z_belly, r_belly, 0.0),
        (z_neck, r_neck, 0.0),
        (height, r_lip, lip_slope),
    ];
    let radius = move |z: f64| hermite(&knots, z);
    let vessel = Vessel {
        radius: &radius,
        height,
        wall,
        fillet,
        lip: LIP,
        coarse: 0.012,
        segments: 40,
    };
    let mut shape = Shape::default();
    let marks = vessel.add_to(&mut shape, BODY);

    vessel.mark(&mut shape, BODY, marks);
    let volume = shape.part_volume(BODY);
    Draft {
        shape,
        mass_kg: (volume * CERAMIC_DENSITY).clamp(0.3, 1.5),
        friction,
        part_density: None,
    }
}

/// Piecewise cubic Hermite interpolation through `(x, y, dy/dx)` knots, clamped at the ends.
pub(super) fn hermite(knots: &[(f64, f64, f64)], x: f64) -> f64 {
    let last = knots.len() - 1;
    if x <= knots[0].0 {
        return knots[0].1;
    }
    if x >= knots[last].0 {
        return knots[last].1;
    }
    let i = (0..last).find(|&i| x <= knots[i + 1].0).unwrap_or(last - 1);
    let ((x0, y0, m0), (x1, y1, m1)) = (knots[i], knots[i + 1]);
    let h = x1 - x0;
    let t = (x - x0) / h;
    let (t2, t3) = (t * t, t * t * t);
    (2.0 * t3 - 3.0 * t2 + 1.0) * y0
        + (t3 - 2.0 * t2 + t) * h * m0
        + (-2.0 * t3 + 3.0 * t2) * y1
        + (t3 - t2) * h * m1
}
