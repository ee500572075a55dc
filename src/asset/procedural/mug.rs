//! Mugs: a ceramic cup with a real wall and an open top, and a handle tube whose ends sit
//! inside the wall (so nothing pokes into the cavity).
//!
//! `handle_shape`: 0 ring (elliptic C), 1 D-shape, 2 angular (slanted trapezoid).
//! Labels: contain = inner cavity and rim, pourable = the lip, wrap_grasp = outer wall,
//! grasp = handle.

use super::math::{PI, sincos};
use super::mesh::Shape;
use super::profile::{Path2, Spacing, filleted_polyline};
use super::shapes::{Section, lift, sweep};
use super::vessel::Vessel;
use super::{Draft, Params};
use crate::asset::label::Affordance;

const BODY: u8 = 0;
const HANDLE: u8 = 1;
/// Depth of the lip (pourable band) below the rim on both faces.
const LIP: f64 = 0.007;
const CERAMIC_DENSITY: f64 = 2300.0;

pub(super) fn build(p: &mut Params) -> Draft {
    let height = p.uniform("height", 0.08, 0.11);
    let r_top = p.uniform("body_diameter", 0.065, 0.085) / 2.0;
    let taper = p.uniform("bottom_to_top_radius", 0.86, 1.0);
    let belly = p.uniform("belly", -0.04, 0.06);
    let wall = p.uniform("wall", 0.003, 0.005);
    let fillet = p.uniform("foot_fillet", 0.007, 0.012);
    let handle_shape = p.choice("handle_shape", 3);
    let bar = p.uniform("handle_thickness", 0.010, 0.016);
    let bar_width = bar * p.uniform("handle_width_ratio", 1.0, 1.3);
    let z_top = height * p.uniform("handle_top", 0.72, 0.84);
    let z_bottom = height * p.uniform("handle_bottom", 0.18, 0.3);
    let reach = p.uniform("handle_reach", 0.026, 0.036);
    let friction = 0.6 + 0.2 * p.unit();

    let radius = move |z: f64| {
        let t = z / height;
        let (bulge, _) = sincos(PI * t);
        r_top * (taper + (1.0 - taper) * t) + belly * r_top * bulge
    };
    let vessel = Vessel {
        radius: &radius,
        height,
        wall,
        fillet,
        lip: LIP,
        coarse: 0.006,
        segments: 40,
    };
    let mut shape = Shape::default();
    let marks = vessel.add_to(&mut shape, BODY);

    // Handle ends stop just inside the outer face, leaving 45% of the wall between them and
    // the cavity.
    let x_in = |z: f64| radius(z) - 0.55 * wall;
    let x_wall = radius(z_top).max(radius(z_bottom));
    let path = match handle_shape {
        0 => {
            let (zc, b) = ((z_top + z_bottom) / 2.0, (z_top - z_bottom) / 2.0);
            let mut path = Path2::new([x_in(z_top), z_top]);
            path.line_to([x_wall, z_top]);
            path.curve(|t| {
                let (s, c) = sincos(PI / 2.0 - PI * t);
                [x_wall + reach * c, zc + b * s]
            });
            path.line_to([x_in(z_bottom), z_bottom]);
            path
        }
        1 => {
            let corner = bar / 2.0 + 0.003;
            let x_far = x_wall + reach;
            filleted_polyline(
                &[
                    [x_in(z_top), z_top],
                    [x_far, z_top],
                    [x_far, z_bottom],
                    [x_in(z_bottom), z_bottom],
                ],
                corner,
            )
        }
        _ => {
            let corner = bar / 2.0 + 0.0015;
            let slant = 0.35 * reach;
            filleted_polyline(
                &[
                    [x_in(z_top), z_top],
                    [x_wall + reach, z_top],
                    [x_wall + reach - slant, z_bottom],
                    [x_in(z_bottom), z_bottom],
                ],
                corner,
            )
        }
    };
    let samples = path.resample(&Spacing::uniform(0.004));
    let points: Vec<[f64; 2]> = samples.iter().map(|q| q.p).collect();
    let us: Vec<f64> = samples.iter().map(|q| q.s).collect();
    let path3 = lift(&points, [0.0; 3], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]);
    let section = Section::Ellipse {
        a: bar / 2.0,
        b: bar_width / 2.0,
    };
    sweep(
        &mut shape,
        HANDLE,
        &path3,
        &us,
        [0.0, 1.0, 0.0],
        &|_| section,
        16,
        false,
    );

    vessel.mark(&mut shape, BODY, marks);
    shape.mark_parts(Affordance::Grasp, &[HANDLE]);

    let volume = shape.part_volume(BODY) + shape.part_volume(HANDLE);
    Draft {
        shape,
        mass_kg: (volume * CERAMIC_DENSITY).clamp(0.25, 0.4),
        friction,
        part_density: None,
    }
}
