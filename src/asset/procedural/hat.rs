//! Hats: a felt shell of crown and brim resting on the brim, the crown opening facing down.
//! The brim may droop (resting on its edge) or turn up (resting by the crown).
//!
//! Labels: wear = the inside of the crown, grasp = the brim.

use super::math::{Frame, PI};
use super::mesh::Shape;
use super::profile::{CURVE, Path2, Spacing, shell};
use super::shapes::{Core, revolve};
use super::{Draft, Params};
use crate::asset::label::Affordance;

const SHELL: u8 = 0;
const FELT_DENSITY: f64 = 300.0;

pub(super) fn build(p: &mut Params) -> Draft {
    let r_crown = p.uniform("head_radius", 0.085, 0.098);
    let crown_h = p.uniform("crown_height", 0.07, 0.12);
    let r_top = r_crown * p.uniform("top_to_base_radius", 0.82, 1.0);
    let top_round = p.uniform("top_rounding", 0.015, 0.04);
    let brim = p.uniform("brim_width", 0.03, 0.075);
    let brim_rise = p.uniform("brim_edge_rise", -0.015, 0.012);
    let t = p.uniform("thickness", 0.003, 0.005);
    let friction = 0.7 + 0.25 * p.unit();

    // The outline is the hat's inner surface, from the crown centre outwards: material lies to
    // its left, so `shell` grows the outer surface from it.
    let z_open = 0.0;
    let rounding = top_round.min(0.45 * crown_h).min(0.9 * r_top);
    let mut path = Path2::new([0.0, crown_h]);
    path.line_to([r_top - rounding, crown_h]).arc(
        [r_top - rounding, crown_h - rounding],
        rounding,
        PI / 2.0,
        0.0,
    );
    path.line_to([r_crown, z_open]);
    let s_open = path.length();
    path.curve(|k| {
        let r = r_crown + brim * k;
        [r, z_open + brim_rise * k * k]
    });
    let s_edge = path.length();
    let spacing = Spacing {
        fine: 0.003,
        coarse: 0.011,
        breaks: vec![s_open],
    };
    let profile = shell(&path.resample(&spacing), t);
    let mut shape = Shape::default();
    revolve(
        &mut shape,
        SHELL,
        &profile,
        Core::Axis,
        48,
        &Frame::IDENTITY,
        false,
    );

    shape.mark(Affordance::Wear, |v| v.side == CURVE && v.u <= s_open);
    shape.mark(Affordance::Grasp, |v| {
        v.u >= s_open + 0.004 && v.u <= s_edge
    });
    let volume = shape.part_volume(SHELL);
    Draft {
        shape,
        mass_kg: (volume * FELT_DENSITY).clamp(0.06, 0.25),
        friction,
        part_density: None,
    }
}
