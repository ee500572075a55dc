//! Knives lying flat: a swept handle with a rounded butt, and a steel blade sheet, bevelled
//! towards its cutting edge (on the -y side), lying on the table beside the handle's flat
//! underside. The tang runs up into the middle of the handle, out of sight.
//!
//! `blade_shape`: 0 chef (curved belly), 1 utility (straight edge, dropped point),
//! 2 santoku (flat edge, spine curving down to the tip).
//! Labels: grasp = handle, cut = the edge band, stab = the tip.

use super::math::{Frame, PI, lerp, sincos, smoothstep};
use super::mesh::Shape;
use super::shapes::{Section, sheet, sweep};
use super::{Draft, Params};
use crate::asset::density::PartDensity;
use crate::asset::label::Affordance;

const HANDLE: u8 = 0;
const BLADE: u8 = 1;
/// Length over which the blade widens from the tang to its full height.
const CHOIL: f64 = 0.008;
/// Width of the cutting-edge band.
const EDGE_BAND: f64 = 0.004;
/// Length of the stabbing tip region.
const TIP: f64 = 0.015;
/// The narrowest the blade gets at its tip (a true point would give degenerate triangles).
const TIP_WIDTH: f64 = 0.0008;
const EDGE_THICKNESS: f64 = 0.00035;
const STEEL_DENSITY: f64 = 7800.0;
const HANDLE_DENSITY: f64 = 1100.0;

pub(super) fn build(p: &mut Params) -> Draft {
    let length = p.uniform("length", 0.18, 0.28);
    let handle_len = (length * p.uniform("handle_fraction", 0.38, 0.45)).clamp(0.085, 0.12);
    let handle_w = p.uniform("handle_width", 0.015, 0.025);
    let handle_t = p.uniform("handle_thickness", 0.010, 0.020).min(handle_w);
    let shape_kind = p.choice("blade_shape", 3);
    let blade_h = p.uniform("blade_height", 0.018, 0.045);
    let spine_t = p.uniform("spine_thickness", 0.0015, 0.0025);
    let bevel = p.uniform("bevel_width", 0.3, 0.5);
    let friction = 0.75 + 0.2 * p.unit();

    let blade_len = length - handle_len;
    // Where the edge starts curving up, where the spine starts dropping, and the tip height,
    // all as fractions (of blade length, and of blade height above the heel's edge).
    let (edge_from, spine_from, tip_height) = match shape_kind {
        0 => (0.4, 0.65, 0.35),
        1 => (0.75, 0.55, 0.5),
        _ => (0.85, 0.45, 0.06),
    };
    let y_spine0 = 0.35 * handle_w;
    let y_edge0 = y_spine0 - blade_h;
    let y_tip = y_edge0 + tip_height * blade_h;
    let ramp = |x: f64, from: f64| ((x / blade_len - from) / (1.0 - from)).clamp(0.0, 1.0);
    let edge = move |x: f64| {
        let t = ramp(x, edge_from);
        y_edge0 + (y_tip - y_edge0) * t * t
    };
    let spine = move |x: f64| {
        let t = ramp(x, spine_from);
        y_spine0 + (y_tip - y_spine0) * t * t
    };
    // The tang is lifted to the handle's mid-plane, and where it comes down to the table at the
    // bolster it stays within the flat part of the handle's underside.
    let front_r = 0.35 * (0.92 * handle_w).min(0.9 * handle_t);
    let tang_half = (0.3 * handle_w).min(0.46 * handle_w - front_r - 0.0005);
    let tang = (-tang_half, tang_half);
    let edges = move |x: f64| {
        let full = (edge(x), spine(x));
        let h = smoothstep(x / CHOIL);
        let (mut lo, mut hi) = (lerp(tang.0, full.0, h), lerp(tang.1, full.1, h));
        if hi - lo < TIP_WIDTH {
            let mid = (hi + lo) / 2.0;
            (lo, hi) = (mid - TIP_WIDTH / 2.0, mid + TIP_WIDTH / 2.0);
        }
        (lo, hi)
    };
    let lift_z = handle_t / 2.0 - spine_t / 2.0;
    let heights = move |x: f64, v: f64| {
        let base = lift_z * smoothstep(-x / 0.006);
        let tip = ((x / blade_len - 0.6) / 0.4).clamp(0.0, 1.0);
        let spine_here = spine_t * (1.0 - 0.65 * tip * tip);
        let top = EDGE_THICKNESS + (spine_here - EDGE_THICKNESS) * smoothstep(v / bevel);
        (base, base + top)
    };
    let tang_len = 0.5 * handle_len;
    let mut xs: Vec<f64> = Vec::new();
    let mut x = -tang_len;
    while x < blade_len - TIP - 0.002 {
        xs.push(x);
        x += if x < -0.006 {
            0.005
        } else if x < CHOIL {
            0.002
        } else {
            0.003
        };
    }
    let tip_steps = 10;
    let x_tip0 = blade_len - TIP - 0.002;
    for k in 0..=tip_steps {
        xs.push(x_tip0 + (blade_len - x_tip0) * k as f64 / tip_steps as f64);
    }
    let vs = [0.0, 0.05, 0.11, 0.19, 0.3, 0.45, 0.62, 0.8, 1.0];
    let mut shape = Shape::default();
    sheet(
        &mut shape,
        BLADE,
        &xs,
        &edges,
        &heights,
        &vs,
        &Frame::IDENTITY,
    );

    // Handle: a straight sweep from the butt (u = 0) to the bolster face at x = 0, swelling
    // slightly in the middle and closing in a rounded dome at the butt.
    let dome = 0.4 * handle_t;
    let mut us: Vec<f64> = (0..=6)
        .map(|k| {
            let (_, c) = sincos(PI / 2.0 * k as f64 / 6.0);
            dome * (1.0 - c)
        })
        .collect();
    let mut u = dome + 0.004;
    while u < handle_len - 0.002 {
        us.push(u);
        u += 0.004;
    }
    us.push(handle_len);
    let path: Vec<[f64; 3]> = us
        .iter()
        .map(|&u| [u - handle_len, 0.0, handle_t / 2.0])
        .collect();
    let section = move |u: f64| {
        let (swell, _) = sincos(PI * u / handle_len);
        let d = (u / dome).min(1.0);
        let round = (1.0 - (1.0 - d) * (1.0 - d)).sqrt();
        let w = handle_w * (0.92 + 0.08 * swell) * round;
        let t = handle_t * (0.9 + 0.1 * swell) * round;
        let r = 0.35 * w.min(t);
        Section::RoundedRect {
            hx: w / 2.0 - r,
            hy: t / 2.0 - r,
            r,
        }
    };
    sweep(
        &mut shape,
        HANDLE,
        &path,
        &us,
        [0.0, 0.0, 1.0],
        &section,
        24,
        false,
    );

    let width = move |x: f64| {
        let (lo, hi) = edges(x);
        hi - lo
    };
    shape.mark_parts(Affordance::Grasp, &[HANDLE]);
    shape.mark(Affordance::Cut, |v| {
        v.part == BLADE && v.u >= CHOIL + 0.004 && v.v * width(v.u) <= EDGE_BAND
    });
    shape.mark(Affordance::Stab, |v| {
        v.part == BLADE && v.u >= blade_len - TIP
    });
    let mass =
        shape.part_volume(BLADE) * STEEL_DENSITY + shape.part_volume(HANDLE) * HANDLE_DENSITY;
    Draft {
        shape,
        mass_kg: mass.clamp(0.06, 0.15),
        friction,
        part_density: Some(PartDensity {
            parts: vec![(Affordance::Grasp, HANDLE_DENSITY as f32)],
            rest: STEEL_DENSITY as f32,
        }),
    }
}
