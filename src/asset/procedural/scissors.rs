//! Scissors lying flat and slightly open: two halves turned about a pivot screw, each a
//! bevelled blade sheet (the second stacked on the first), a shank and a finger loop (a
//! torus, round or stretched into an oval).
//!
//! `tip_shape`: 0 pointed, 1 blunt. `loop_shape`: 0 both round, 1 one round and one oval.
//! Labels: grasp = loops and shanks, cut = the inner edge band of both blades,
//! stab = the tips.

use super::math::{Frame, PI, TAU, sincos, smoothstep};
use super::mesh::Shape;
use super::profile::ProfilePoint;
use super::shapes::{Core, cylinder, revolve, sheet};
use super::{Draft, Params};
use crate::asset::density::PartDensity;
use crate::asset::label::Affordance;

const BLADE: u8 = 0;
const SHANK: u8 = 1;
const FINGER_LOOP: u8 = 2;
const PIVOT: u8 = 3;
const EDGE_BAND: f64 = 0.0025;
const TIP: f64 = 0.012;
const EDGE_THICKNESS: f64 = 0.0004;
const STEEL_DENSITY: f64 = 7800.0;
const PLASTIC_DENSITY: f64 = 1400.0;

pub(super) fn build(p: &mut Params) -> Draft {
    let length = p.uniform("length", 0.13, 0.21);
    let blade_len = length * p.uniform("blade_fraction", 0.45, 0.55);
    let blade_w = p.uniform("blade_width", 0.008, 0.014);
    let blade_t = p.uniform("blade_thickness", 0.0015, 0.0025);
    let opening = p.uniform("opening_angle", 6.0 * PI / 180.0, 22.0 * PI / 180.0);
    let tip_w = if p.choice("tip_shape", 2) == 0 {
        0.0008
    } else {
        0.3 * blade_w
    };
    let oval = p.choice("loop_shape", 2) == 1;
    let hole_r = p.uniform("loop_hole_radius", 0.009, 0.013);
    let ring_r = p.uniform("loop_ring_radius", 0.003, 0.0045);
    let oval_len = p.uniform("oval_stretch", 0.006, 0.014);
    let shank_w = p.uniform("shank_width", 0.006, 0.009);
    let shank_t = p
        .uniform("shank_thickness", 0.004, 0.006)
        .max(2.0 * blade_t + 0.001);
    let friction = 0.65 + 0.25 * p.unit();

    let pivot_r = 0.0035;
    let handle_len = length - blade_len;
    let mut shape = Shape::default();
    for half in 0..2 {
        // Half 0 lies on the table with its blade on +y; half 1 is its mirror image, its
        // blade stacked on top. Each turns by half the opening angle about the pivot.
        let mirror = if half == 0 { 1.0 } else { -1.0 };
        let place = Frame::axes(
            [1.0, 0.0, 0.0],
            [0.0, mirror, 0.0],
            [0.0, 0.0, 1.0],
            [0.0; 3],
        )
        .then(&Frame::rot_z(mirror * opening / 2.0, [0.0; 3]));
        let blade_z = half as f64 * blade_t;

        let heel = pivot_r + 0.0015;
        let edges = move |x: f64| {
            let t = (x / blade_len).clamp(0.0, 1.0);
            let taper = (1.0 - t * t) * (1.0 - 0.3 * t);
            let back = tip_w + (blade_w - tip_w) * taper;
            // Behind the pivot the blade reaches across the axis to hold the screw.
            let lo = -heel * (1.0 - smoothstep((x + 0.002) / 0.01));
            (lo, back.max(lo + tip_w))
        };
        let heights = move |_x: f64, v: f64| {
            let top = EDGE_THICKNESS + (blade_t - EDGE_THICKNESS) * smoothstep(v / 0.35);
            (blade_z, blade_z + top)
        };
        let mut xs: Vec<f64> = Vec::new();
        let mut x = -heel - 0.002;
        while x < blade_len - TIP {
            xs.push(x);
            x += 0.0025;
        }
        for k in 0..=8 {
            let x0 = blade_len - TIP;
            xs.push(x0 + TIP * k as f64 / 8.0);
        }
        let vs = [0.0, 0.08, 0.18, 0.32, 0.5, 0.75, 1.0];
        sheet(&mut shape, BLADE, &xs, &edges, &heights, &vs, &place);

        // The loop sits behind the pivot and off the axis on the side opposite the blade.
        let this_oval = oval && half == 1;
        let stretch = if this_oval { oval_len } else { 0.0 };
        let ring_mid = hole_r + ring_r;
        let outer = ring_mid + ring_r;
        let centre = [-(handle_len - outer - stretch), -(outer + 0.002), 0.0];
        let dist = (centre[0] * centre[0] + centre[1] * centre[1]).sqrt();
        let dir = [centre[0] / dist, centre[1] / dist, 0.0];
        let shank_frame = Frame::axes(dir, [-dir[1], dir[0], 0.0], [0.0, 0.0, 1.0], [0.0; 3]);
        let shank_len = dist - ring_mid - stretch + 0.0005;
        let pieces = ((shank_len + 0.004) / 0.004).ceil() as usize;
        let shank_xs: Vec<f64> = (0..=pieces)
            .map(|k| -0.004 + (shank_len + 0.004) * k as f64 / pieces as f64)
            .collect();
        sheet(
            &mut shape,
            SHANK,
            &shank_xs,
            &|x| {
                let w = shank_w * (1.25 - 0.25 * (x / shank_len).clamp(0.0, 1.0));
                (-w / 2.0, w / 2.0)
            },
            &|_, _| (0.0, shank_t),
            &[0.0, 0.5, 1.0],
            &shank_frame.then(&place),
        );
        let ring: Vec<ProfilePoint> = (0..12)
            .map(|k| {
                let (s, c) = sincos(TAU * k as f64 / 12.0);
                ProfilePoint {
                    r: ring_mid + ring_r * c,
                    z: ring_r + ring_r * s,
                    u: 0.0,
                    side: 0,
                }
            })
            .collect();
        let core = Core::Rect {
            hx: stretch,
            hy: 0.0,
            step: f64::INFINITY,
        };
        let loop_frame = Frame::axes(dir, [-dir[1], dir[0], 0.0], [0.0, 0.0, 1.0], centre);
        revolve(
            &mut shape,
            FINGER_LOOP,
            &ring,
            core,
            28,
            &loop_frame.then(&place),
            true,
        );
    }
    let pivot_h = 2.0 * blade_t + 0.001;
    cylinder(
        &mut shape,
        PIVOT,
        pivot_r,
        pivot_h,
        0.0006,
        16,
        &Frame::IDENTITY,
    );

    shape.mark_parts(Affordance::Grasp, &[SHANK, FINGER_LOOP]);
    let width = move |x: f64| {
        let t = (x / blade_len).clamp(0.0, 1.0);
        tip_w + (blade_w - tip_w) * (1.0 - t * t) * (1.0 - 0.3 * t)
    };
    shape.mark(Affordance::Cut, |v| {
        v.part == BLADE && v.u >= pivot_r + 0.003 && v.v * width(v.u) <= EDGE_BAND
    });
    shape.mark(Affordance::Stab, |v| {
        v.part == BLADE && v.u >= blade_len - TIP
    });
    let mass = shape.part_volume(BLADE) * STEEL_DENSITY
        + shape.part_volume(PIVOT) * STEEL_DENSITY
        + (shape.part_volume(SHANK) + shape.part_volume(FINGER_LOOP)) * PLASTIC_DENSITY;
    Draft {
        shape,
        mass_kg: mass.clamp(0.045, 0.15),
        friction,
        part_density: Some(PartDensity {
            parts: vec![(Affordance::Grasp, PLASTIC_DENSITY as f32)],
            rest: STEEL_DENSITY as f32,
        }),
    }
}
