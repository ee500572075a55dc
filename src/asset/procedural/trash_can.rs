//! Trash cans: a round or rounded-rectangular bin with a real wall and an open top, and its
//! lid standing open behind it on a hinge barrel, so the cavity stays visible.
//!
//! `cross_section`: 0 round, 1 rounded rectangle.
//! Labels: contain = inside and rim, pourable = the rim band, openable = lid and hinge.

use super::math::{Frame, PI, TAU, sincos};
use super::mesh::Shape;
use super::profile::{OFFSET, RIM, Spacing, cup_outline, shell};
use super::shapes::{Core, cylinder, revolve, rounded_box};
use super::{Draft, Params};
use crate::asset::label::Affordance;

const BODY: u8 = 0;
const LID: u8 = 1;
const HINGE: u8 = 2;
const LIP: f64 = 0.012;
const PLASTIC_DENSITY: f64 = 850.0;
/// Points per rim ring, and the largest spacing along a rectangular bin's straight walls.
const RES: usize = 36;
const SIDE_STEP: f64 = 0.03;

pub(super) fn build(p: &mut Params) -> Draft {
    let rectangular = p.choice("cross_section", 2) == 1;
    let height = p.uniform("height", 0.25, 0.40);
    // For a round bin the top radius; for a rectangular one the corner radius, grown from a
    // core rectangle of half extents (core_x, core_y).
    let (core_x, core_y, r_top) = if rectangular {
        (
            p.uniform("core_half_x", 0.03, 0.07),
            p.uniform("core_half_y", 0.03, 0.07),
            p.uniform("corner_radius", 0.04, 0.07),
        )
    } else {
        (0.0, 0.0, p.uniform("top_diameter", 0.2, 0.3) / 2.0)
    };
    let taper = p.uniform("bottom_to_top_radius", 0.82, 1.0);
    let wall = p.uniform("wall", 0.003, 0.005);
    let fillet = (r_top * taper * 0.6).min(p.uniform("foot_fillet", 0.015, 0.03));
    let lid_t = p.uniform("lid_thickness", 0.006, 0.009);
    let overhang = p.uniform("lid_overhang", 0.002, 0.005);
    let lid_angle = p.uniform("lid_open_angle", 95.0 * PI / 180.0, 115.0 * PI / 180.0);
    let friction = 0.6 + 0.25 * p.unit();

    let radius = move |z: f64| r_top * (taper + (1.0 - taper) * z / height);
    // A rectangular core cannot shrink to a point, so its outline starts just off the core.
    let r_start = if rectangular { 0.002 } else { 0.0 };
    let (outline, marks) = cup_outline(r_start, fillet, height - wall / 2.0, &radius);
    let spacing = Spacing {
        fine: 0.003,
        coarse: 0.03,
        breaks: vec![marks.wall, marks.top - LIP, marks.top],
    };
    let profile = shell(&outline.resample(&spacing), wall);
    let core = if rectangular {
        Core::Rect {
            hx: core_x,
            hy: core_y,
            step: SIDE_STEP,
        }
    } else {
        Core::Axis
    };
    let mut shape = Shape::default();
    revolve(
        &mut shape,
        BODY,
        &profile,
        core,
        RES,
        &Frame::IDENTITY,
        false,
    );

    // The lid closed would rest on the rim; it is turned about a hinge line along y at its
    // back edge, past vertical, so it leans away from the opening.
    let (half_x, half_y) = (core_x + r_top + overhang, core_y + r_top + overhang);
    let z_hinge = height + wall / 2.0;
    let hinge = [-half_x, 0.0, z_hinge];
    let lid_frame = Frame::translation([0.0, 0.0, z_hinge]).then(&Frame::rot_y(-lid_angle, hinge));
    if rectangular {
        let corner = r_top + overhang;
        rounded_box(
            &mut shape,
            LID,
            half_x,
            half_y,
            corner,
            lid_t,
            lid_t * 0.45,
            32,
            &lid_frame,
        );
    } else {
        cylinder(&mut shape, LID, half_x, lid_t, lid_t * 0.45, 32, &lid_frame);
    }
    // The barrel overlaps the bin's back wall and the lid's hinge edge, joining the two.
    let barrel_r = overhang + 0.8 * wall;
    // Its ends stop 3 mm short of a column of rim vertices, which lets the openable label
    // soften onto the rim across the junction.
    let column = if rectangular {
        let pieces = (2.0 * core_y / SIDE_STEP).ceil();
        let g = 2.0 * core_y / pieces;
        (0..=pieces as usize)
            .map(|k| (core_y - k as f64 * g).abs())
            .filter(|&y| y >= 0.015)
            .fold(f64::INFINITY, f64::min)
    } else {
        (r_top - wall / 2.0) * sincos(TAU / RES as f64).0
    };
    let barrel_len = 2.0 * (column - 0.003);
    let barrel = Frame::axes(
        [1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0],
        [hinge[0], -barrel_len / 2.0, hinge[2]],
    );
    cylinder(
        &mut shape,
        HINGE,
        barrel_r,
        barrel_len,
        barrel_r * 0.3,
        16,
        &barrel,
    );

    shape.mark(Affordance::Contain, |v| {
        v.part == BODY && (v.side == OFFSET || v.side == RIM)
    });
    shape.mark(Affordance::Pourable, |v| {
        v.part == BODY && v.u >= marks.top - LIP
    });
    shape.mark_parts(Affordance::Openable, &[LID, HINGE]);
    let volume = shape.part_volume(BODY) + shape.part_volume(LID);
    Draft {
        shape,
        mass_kg: (volume * PLASTIC_DENSITY).clamp(0.5, 1.5),
        friction,
        part_density: None,
    }
}
