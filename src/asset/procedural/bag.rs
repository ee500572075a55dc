//! Bags: an open tote with a rounded-rectangle cross-section and stiff walls, and two flat
//! strap handles whose ends run down inside the long walls.
//!
//! `strap_shape`: 0 round arch, 1 trapezoid.
//! Labels: grasp and lift = straps, contain = inside, openable = the top opening.

use super::math::Frame;
use super::mesh::Shape;
use super::profile::{OFFSET, Path2, RIM, Spacing, cup_outline, filleted_polyline, shell};
use super::shapes::{Core, Section, lift, revolve, sweep};
use super::{Draft, Params};
use crate::asset::label::Affordance;

const BODY: u8 = 0;
const STRAP: u8 = 1;
/// Depth of the opening band below the rim.
const OPENING: f64 = 0.015;
/// Effective density of a canvas or leather wall.
const WALL_DENSITY: f64 = 600.0;

pub(super) fn build(p: &mut Params) -> Draft {
    let core_x = p.uniform("core_half_width", 0.09, 0.14);
    let core_y = p.uniform("core_half_depth", 0.015, 0.05);
    let r = p.uniform("corner_radius", 0.02, 0.035);
    let height = p.uniform("height", 0.2, 0.32);
    let wall = p.uniform("wall", 0.0045, 0.006);
    let fillet = p.uniform("bottom_fillet", 0.01, 0.016).min(0.6 * r);
    let strap_shape = p.choice("strap_shape", 2);
    let strap_target = p.uniform("strap_width", 0.02, 0.03);
    let strap_t = wall - p.uniform("strap_clearance", 0.0012, 0.0018);
    let spread_target = p.uniform("strap_spread", 0.045, 0.075);
    let rise_ratio = p.uniform("strap_rise_to_spread", 0.9, 1.4);
    let friction = 0.7 + 0.25 * p.unit();

    // The long walls are divided into equal cells and each strap is centred in one, 3 mm
    // clear of its edges, so the wall has vertices right beside each strap for the label
    // falloff to reach across the junction.
    let pieces = (2.0 * core_x / (strap_target + 0.006)).round().max(4.0);
    let cell = 2.0 * core_x / pieces;
    let strap_w = cell - 0.006;
    let min_cell = ((0.045 + core_x) / cell - 0.5).ceil();
    let k = ((spread_target + core_x) / cell - 0.5)
        .round()
        .max(min_cell)
        .min(pieces - 1.0);
    let spread = -core_x + cell * (k + 0.5);
    let rise = spread * rise_ratio;
    let (outline, marks) = cup_outline(0.002, fillet, height - wall / 2.0, &|_| r);
    let spacing = Spacing {
        fine: 0.003,
        coarse: 0.03,
        breaks: vec![marks.wall, marks.top - OPENING, marks.top],
    };
    let profile = shell(&outline.resample(&spacing), wall);
    let mut shape = Shape::default();
    let core = Core::Rect {
        hx: core_x,
        hy: core_y,
        step: cell * 1.0001,
    };
    revolve(
        &mut shape,
        BODY,
        &profile,
        core,
        20,
        &Frame::IDENTITY,
        false,
    );

    // Each strap lies in the mid-plane of a long wall and dives 2 cm into it, so its ends are
    // hidden in the wall and never reach the cavity.
    let z_in = height - 0.02;
    let z_base = height + 0.006;
    let path = if strap_shape == 0 {
        let mut path = Path2::new([-spread, z_in]);
        path.line_to([-spread, z_base]);
        path.curve(|t| {
            let (s, c) = super::math::sincos(super::math::PI * (1.0 - t));
            [spread * c, z_base + rise * s]
        });
        path.line_to([spread, z_in]);
        path
    } else {
        let top = 0.45 * spread;
        filleted_polyline(
            &[
                [-spread, z_in],
                [-spread, z_base],
                [-top, z_base + rise],
                [top, z_base + rise],
                [spread, z_base],
                [spread, z_in],
            ],
            0.6 * strap_w,
        )
    };
    let samples = path.resample(&Spacing::uniform(0.007));
    let points: Vec<[f64; 2]> = samples.iter().map(|q| q.p).collect();
    let us: Vec<f64> = samples.iter().map(|q| q.s).collect();
    let rho = 0.45 * strap_t;
    let section = Section::RoundedRect {
        hx: strap_w / 2.0 - rho,
        hy: strap_t / 2.0 - rho,
        r: rho,
    };
    let y_mid = core_y + r - wall / 2.0;
    for y in [-y_mid, y_mid] {
        let path3 = lift(&points, [0.0, y, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]);
        sweep(
            &mut shape,
            STRAP,
            &path3,
            &us,
            [0.0, 1.0, 0.0],
            &|_| section,
            12,
            false,
        );
    }

    shape.mark_parts(Affordance::Grasp, &[STRAP]);
    shape.mark_parts(Affordance::Lift, &[STRAP]);
    shape.mark(Affordance::Contain, |v| v.part == BODY && v.side == OFFSET);
    shape.mark(Affordance::Openable, |v| {
        v.part == BODY && (v.side == RIM || v.u >= marks.top - OPENING)
    });
    let volume = shape.part_volume(BODY) + shape.part_volume(STRAP);
    Draft {
        shape,
        mass_kg: (volume * WALL_DENSITY).clamp(0.3, 0.9),
        friction,
        part_density: None,
    }
}
