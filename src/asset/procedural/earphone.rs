//! Over-ear headphones standing upright on their ear cups: two cups facing each other along
//! y (a shell and a cushion with a recessed speaker, revolved around a rounded-rectangle
//! core so their undersides are flat and the headphones cannot roll) and a headband arching
//! between their tops, its ends sunk into the cups.
//!
//! Labels: grasp = headband, listen = cushions and the inner (ear-facing) faces.

use super::math::{Frame, PI};
use super::mesh::Shape;
use super::profile::{Path2, Spacing, solid};
use super::shapes::{Core, Section, lift, revolve, sweep};
use super::{Draft, Params};
use crate::asset::label::Affordance;

const CUP: u8 = 0;
const BAND: u8 = 1;
/// Effective density of plastic shells with foam cushions.
const EFFECTIVE_DENSITY: f64 = 450.0;

pub(super) fn build(p: &mut Params) -> Draft {
    let r_shell = p.uniform("cup_corner_radius", 0.03, 0.037);
    let core_x = p.uniform("cup_flat_half_width", 0.012, 0.02);
    let core_z = p.uniform("cup_flat_half_height", 0.012, 0.025);
    let shell_depth = p.uniform("shell_depth", 0.018, 0.028);
    let cushion_t = p.uniform("cushion_thickness", 0.014, 0.022);
    let cushion_w = p.uniform("cushion_width", 0.012, 0.017);
    let gap = p.uniform("head_width", 0.13, 0.16);
    let band_rise = p.uniform("band_height", 0.06, 0.1);
    let band_w = p
        .uniform("band_width", 0.025, 0.038)
        .min(2.0 * core_x + 0.02);
    let band_t = p.uniform("band_thickness", 0.008, 0.012);
    let friction = 0.7 + 0.25 * p.unit();

    // Cup profile in its own frame: z_local from the outer face (0) to the ear side.
    let f = 0.006;
    let r_min = 0.002;
    let r_cushion = r_shell - 0.002;
    let rk = 0.45 * cushion_t.min(cushion_w);
    let r_inner = r_cushion - cushion_w;
    let depth = shell_depth + cushion_t;
    let mut path = Path2::new([r_min, 0.0]);
    path.line_to([r_shell - f, 0.0])
        .arc([r_shell - f, f], f, -PI / 2.0, 0.0)
        .line_to([r_shell, shell_depth])
        .line_to([r_cushion, shell_depth]);
    let s_cushion = path.length();
    path.line_to([r_cushion, depth - rk])
        .arc([r_cushion - rk, depth - rk], rk, 0.0, PI / 2.0)
        .line_to([r_inner + rk, depth])
        .arc([r_inner + rk, depth - rk], rk, PI / 2.0, PI)
        .line_to([r_inner, shell_depth + 0.004])
        .line_to([r_min, shell_depth + 0.004]);
    let spacing = Spacing {
        fine: 0.0025,
        coarse: 0.008,
        breaks: vec![s_cushion],
    };
    let profile = solid(&path.resample(&spacing));
    let core = Core::Rect {
        hx: core_x,
        hy: core_z,
        step: 0.02,
    };
    // Cup centres sit at the height that puts their flat undersides on z = 0.
    let z_c = core_z + r_shell;
    let mut shape = Shape::default();
    for side in [-1.0f64, 1.0] {
        // Local z (the cup axis) points at the other cup; local y is up.
        let y_outer = side * (gap / 2.0 + depth);
        let frame = Frame::axes(
            [1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, -side, 0.0],
            [0.0, y_outer, z_c],
        );
        revolve(&mut shape, CUP, &profile, core, 24, &frame, false);
    }

    // The band runs in the x = 0 plane from inside one cup's shell, up and over, into the other.
    let y_end = gap / 2.0 + depth - shell_depth / 2.0;
    let z_top = z_c + core_z + r_shell;
    let z_in = z_top - 0.012;
    let z_base = z_top + 0.004;
    let mut band = Path2::new([-y_end, z_in]);
    band.line_to([-y_end, z_base]);
    band.curve(|t| {
        let (s, c) = super::math::sincos(PI * (1.0 - t));
        [y_end * c, z_base + band_rise * s]
    });
    band.line_to([y_end, z_in]);
    let samples = band.resample(&Spacing::uniform(0.006));
    let points: Vec<[f64; 2]> = samples.iter().map(|q| q.p).collect();
    let us: Vec<f64> = samples.iter().map(|q| q.s).collect();
    let path3 = lift(&points, [0.0; 3], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
    let rho = 0.45 * band_t;
    let section = Section::RoundedRect {
        hx: band_t / 2.0 - rho,
        hy: band_w / 2.0 - rho,
        r: rho,
    };
    sweep(
        &mut shape,
        BAND,
        &path3,
        &us,
        [1.0, 0.0, 0.0],
        &|_| section,
        20,
        false,
    );

    shape.mark_parts(Affordance::Grasp, &[BAND]);
    shape.mark(Affordance::Listen, |v| v.part == CUP && v.u >= s_cushion);
    let volume = shape.part_volume(CUP) + shape.part_volume(BAND);
    Draft {
        shape,
        mass_kg: (volume * EFFECTIVE_DENSITY).clamp(0.15, 0.35),
        friction,
        part_density: None,
    }
}
