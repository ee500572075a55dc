//! Faucets standing on a deck plate: a column, a spout tube (straight with a down-turned
//! outlet, or a gooseneck arching from the top) and a lever on a hub, either on top of the
//! column pointing back or on its side. The plate reaches forward under the spout so the
//! faucet stands on its own.
//!
//! `spout_shape`: 0 straight, 1 gooseneck. `lever_position`: 0 top, 1 side (a gooseneck
//! always takes a side lever).
//! Labels: openable = lever and hub, grasp = lever, hub and spout.

use super::math::{Frame, PI, sincos};
use super::mesh::Shape;
use super::profile::{Path2, Spacing, filleted_polyline, solid};
use super::shapes::{Core, Section, cylinder, lift, revolve, rounded_box, sweep};
use super::{Draft, Params};
use crate::asset::label::Affordance;

const PLATE: u8 = 0;
const COLUMN: u8 = 1;
const SPOUT: u8 = 2;
const HUB: u8 = 3;
const LEVER: u8 = 4;
/// Effective density of a hollow chromed zinc casting.
const EFFECTIVE_DENSITY: f64 = 3500.0;

pub(super) fn build(p: &mut Params) -> Draft {
    let r_col = p.uniform("column_radius", 0.013, 0.02);
    let col_h = p.uniform("column_height", 0.1, 0.17);
    let col_taper = p.uniform("column_top_to_base_radius", 0.85, 1.0);
    let gooseneck = p.choice("spout_shape", 2) == 1;
    let side_lever = p.choice("lever_position", 2) == 1 || gooseneck;
    let r_spout = p
        .uniform("spout_radius", 0.008, 0.011)
        .min(0.8 * r_col * col_taper);
    let reach = p.uniform("spout_reach", 0.08, 0.13);
    let drop = p.uniform("outlet_drop", 0.015, 0.03);
    let lever_len = p.uniform("lever_length", 0.06, 0.09);
    let lever_tilt = p.uniform("lever_tilt", 0.2, 0.45);
    let lever_w = p.uniform("lever_width", 0.012, 0.018);
    let lever_t = p.uniform("lever_thickness", 0.006, 0.009);
    let plate_h = p.uniform("plate_height", 0.008, 0.014);
    let friction = 0.6 + 0.2 * p.unit();

    let mut shape = Shape::default();
    // Deck plate: a rounded slab under the column, stretched forward towards the outlet.
    let plate_back = r_col + 0.015;
    let plate_front = (0.45 * reach).max(plate_back);
    let plate_hy = r_col + 0.012;
    let plate_hx = (plate_back + plate_front) / 2.0;
    let plate_frame = Frame::translation([(plate_front - plate_back) / 2.0, 0.0, 0.0]);
    let corner = 0.85 * plate_hx.min(plate_hy);
    rounded_box(
        &mut shape,
        PLATE,
        plate_hx,
        plate_hy,
        corner,
        plate_h,
        0.4 * plate_h,
        28,
        &plate_frame,
    );

    // Column from inside the plate to a domed top.
    let r_top = r_col * col_taper;
    let z0 = plate_h / 2.0;
    let dome = 0.5 * r_top;
    let mut col = Path2::new([0.0, z0]);
    col.line_to([r_col, z0])
        .line_to([r_top, col_h - dome])
        .arc([r_top - dome, col_h - dome], dome, 0.0, PI / 2.0)
        .line_to([0.0, col_h]);
    let profile = solid(&col.resample(&Spacing::uniform(0.012)));
    revolve(
        &mut shape,
        COLUMN,
        &profile,
        Core::Axis,
        24,
        &Frame::IDENTITY,
        false,
    );

    // Spout, in the xz plane, starting on the column axis so its end is buried.
    let spout = if gooseneck {
        let arch = reach / 2.0;
        let z_start = col_h - 0.02;
        let z_arch = col_h + 0.02;
        let mut path = Path2::new([0.0, z_start]);
        path.line_to([0.0, z_arch]);
        path.curve(|t| {
            let (s, c) = sincos(PI * (1.0 - t));
            [arch + arch * c, z_arch + arch * s]
        });
        path.line_to([reach, z_arch - drop]);
        path
    } else {
        let z_s = col_h * 0.62;
        filleted_polyline(
            &[[0.0, z_s], [reach, z_s], [reach, z_s - drop - r_spout]],
            r_spout + 0.008,
        )
    };
    let samples = spout.resample(&Spacing::uniform(0.006));
    let points: Vec<[f64; 2]> = samples.iter().map(|q| q.p).collect();
    let us: Vec<f64> = samples.iter().map(|q| q.s).collect();
    let path3 = lift(&points, [0.0; 3], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]);
    let round = Section::Ellipse {
        a: r_spout,
        b: r_spout,
    };
    sweep(
        &mut shape,
        SPOUT,
        &path3,
        &us,
        [0.0, 1.0, 0.0],
        &|_| round,
        16,
        false,
    );

    // Hub and lever. The lever arm starts inside the hub and ends in a rounded tip.
    let hub_r = if side_lever {
        0.7 * r_col
    } else {
        0.95 * r_top
    };
    let hub_len = 0.022;
    let (hub_frame, arm_start, arm_dir) = if side_lever {
        let z_h = col_h * 0.8;
        let frame = Frame::axes(
            [1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.5 * r_col, z_h],
        );
        let (s, c) = sincos(lever_tilt);
        let y_arm = 0.5 * r_col + hub_len - lever_w / 2.0 - 0.001;
        (frame, [0.0, y_arm, z_h], [-s, 0.0, c])
    } else {
        let frame = Frame::translation([0.0, 0.0, col_h - 0.006]);
        let (s, c) = sincos(lever_tilt);
        (
            frame,
            [0.0, 0.0, col_h - 0.006 + 0.5 * hub_len],
            [-c, 0.0, s],
        )
    };
    cylinder(&mut shape, HUB, hub_r, hub_len, 0.003, 20, &hub_frame);
    let steps = 16;
    let arm_us: Vec<f64> = (0..=steps)
        .map(|k| lever_len * k as f64 / steps as f64)
        .collect();
    let arm: Vec<[f64; 3]> = arm_us
        .iter()
        .map(|&u| {
            [
                arm_start[0] + arm_dir[0] * u,
                arm_start[1] + arm_dir[1] * u,
                arm_start[2] + arm_dir[2] * u,
            ]
        })
        .collect();
    let tip = 0.5 * lever_t;
    let lever_section = move |u: f64| {
        let d = ((lever_len - u) / tip).min(1.0);
        let round = (1.0 - (1.0 - d) * (1.0 - d)).sqrt();
        let taper = 1.0 - 0.25 * u / lever_len;
        let (t, w) = (lever_t * round, lever_w * taper * round);
        let r = 0.45 * t;
        Section::RoundedRect {
            hx: t / 2.0 - r,
            hy: w / 2.0 - r,
            r,
        }
    };
    sweep(
        &mut shape,
        LEVER,
        &arm,
        &arm_us,
        [0.0, 1.0, 0.0],
        &lever_section,
        16,
        false,
    );

    shape.mark_parts(Affordance::Openable, &[HUB, LEVER]);
    shape.mark_parts(Affordance::Grasp, &[HUB, LEVER, SPOUT]);
    let volume: f64 = [PLATE, COLUMN, SPOUT, HUB, LEVER]
        .iter()
        .map(|&part| shape.part_volume(part))
        .sum();
    Draft {
        shape,
        mass_kg: (volume * EFFECTIVE_DENSITY).clamp(0.4, 1.0),
        friction,
        part_density: None,
    }
}
