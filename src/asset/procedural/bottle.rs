//! Bottles: a solid body of revolution with an optional waist, a shoulder easing into the
//! neck, and a screw cap slightly wider than the neck.
//!
//! Labels: openable = cap, pourable = neck and cap, contain = body and shoulder,
//! wrap_grasp = main body, grasp = upper body, shoulder and neck.

use super::math::{Frame, PI, sincos};
use super::mesh::Shape;
use super::profile::{Path2, Spacing, solid};
use super::shapes::{Core, revolve};
use super::vase::hermite;
use super::{Draft, Params};
use crate::asset::label::Affordance;

const BODY: u8 = 0;
/// Effective density of a part-filled plastic bottle modelled as a solid.
const EFFECTIVE_DENSITY: f64 = 550.0;

pub(super) fn build(p: &mut Params) -> Draft {
    let height = p.uniform("height", 0.18, 0.28);
    let r = p.uniform("diameter", 0.055, 0.075) / 2.0;
    let r_neck = p.uniform("neck_radius", 0.011, 0.015);
    let neck_len = p.uniform("neck_length", 0.015, 0.035);
    let cap_h = p.uniform("cap_height", 0.012, 0.022);
    let r_cap = r_neck + p.uniform("cap_overhang", 0.0015, 0.003);
    let shoulder = p.uniform("shoulder_height", 0.55, 0.7);
    let waist = p.uniform("waist_depth", 0.0, 0.06);
    let fillet = p.uniform("foot_fillet", 0.004, 0.008);
    let friction = 0.65 + 0.25 * p.unit();

    let z_cap = height - cap_h;
    let z_neck = z_cap - neck_len;
    let z_shoulder = (shoulder * height).min(z_neck - 0.03);
    let (w0, w1) = (0.3 * z_shoulder, 0.8 * z_shoulder);
    let body = move |z: f64| {
        if z <= w0 || z >= w1 {
            return r;
        }
        let (s, _) = sincos(PI * (z - w0) / (w1 - w0));
        r * (1.0 - waist * s * s)
    };

    let mut path = Path2::new([0.0, 0.0]);
    path.line_to([r - fillet, 0.0])
        .arc([r - fillet, fillet], fillet, -PI / 2.0, 0.0);
    let s_wall = path.length();
    path.curve(|t| {
        let z = fillet + (z_shoulder - fillet) * t;
        [body(z), z]
    });
    let s_shoulder = path.length();
    let knots = [(z_shoulder, r, 0.0), (z_neck, r_neck, 0.0)];
    path.curve(|t| {
        let z = z_shoulder + (z_neck - z_shoulder) * t;
        [hermite(&knots, z), z]
    });
    let s_neck = path.length();
    path.line_to([r_neck, z_cap]);
    let s_cap = path.length();
    let cap_fillet = 0.3 * cap_h.min(r_cap);
    path.line_to([r_cap, z_cap])
        .line_to([r_cap, height - cap_fillet])
        .arc(
            [r_cap - cap_fillet, height - cap_fillet],
            cap_fillet,
            0.0,
            PI / 2.0,
        )
        .line_to([0.0, height]);
    let s_grasp = s_wall + 0.5 * (s_shoulder - s_wall);

    let spacing = Spacing {
        fine: 0.0025,
        coarse: 0.009,
        breaks: vec![s_wall, s_grasp, s_shoulder, s_neck, s_cap],
    };
    let profile = solid(&path.resample(&spacing));
    let mut shape = Shape::default();
    revolve(
        &mut shape,
        BODY,
        &profile,
        Core::Axis,
        40,
        &Frame::IDENTITY,
        false,
    );

    shape.mark(Affordance::Openable, |v| v.u >= s_cap);
    shape.mark(Affordance::Pourable, |v| v.u >= s_neck);
    shape.mark(Affordance::Contain, |v| v.u >= s_wall && v.u < s_neck);
    shape.mark(Affordance::WrapGrasp, |v| v.u >= s_wall && v.u < s_shoulder);
    shape.mark(Affordance::Grasp, |v| v.u >= s_grasp && v.u < s_cap);
    let volume = shape.part_volume(BODY);
    Draft {
        shape,
        mass_kg: (volume * EFFECTIVE_DENSITY).clamp(0.2, 0.5),
        friction,
        part_density: None,
    }
}
