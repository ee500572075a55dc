//! Pictures for scenario reports: the camera's view of the scene with the model's predicted
//! heat map painted on the target object, the executed grasp drawn as the familiar U glyph
//! (green when it held, red when it did not), the contact points, and a caption.
//!
//! Everything is drawn on the CPU from the [`DepthFrame`] alone (no re-render), with a fixed
//! order of operations and no threads, so the same input always gives the same pixels.

use std::path::Path;

use image::RgbImage;
use rapier3d::math::{Pose, Vector};

use super::raster::{blend_rect, draw_disc, draw_segment, to_byte};
use super::text::{Turn, VAlign, painter};
use crate::sensor::camera::Camera;
use crate::sensor::frame::{DepthFrame, HitTarget, PixelHit};
use crate::sensor::images::{ImageError, heat_colour};

/// How far (m) from the nearest scored point a pixel of the target still takes that point's
/// colour. A model scores a sampled cloud: pixels farther than this from every sample (parts
/// the cloud missed, or that the model was never asked about) are grey rather than painted
/// with a colour the model never gave them.
pub const SCORE_RADIUS: f32 = 0.015;

/// The glyph's colour for a grasp that held.
pub const HELD_COLOUR: [u8; 3] = [40, 210, 70];

/// The glyph's colour for a grasp that did not hold.
pub const FAILED_COLOUR: [u8; 3] = [235, 45, 40];

/// Objects that are not the target, and target pixels no scored point is near.
const OBJECT_GREY: [f32; 3] = [170.0; 3];
/// The table and the gripper, as in [`crate::sensor::images::write_heatmap_png`].
const TABLE_COLOUR: [f32; 3] = [120.0, 110.0, 100.0];
const GRIPPER_COLOUR: [f32; 3] = [200.0, 200.0, 210.0];

/// The executed grasp as drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GraspGlyph {
    /// TCP pose in the world: z = approach, y = closing axis, origin midway between the
    /// fingertips.
    pub tcp: Pose,
    /// Opening, pad to pad, m.
    pub width: f32,
    /// Finger length along the approach, m.
    pub finger_length: f32,
    /// Whether the grasp held (green) or not (red).
    pub held: bool,
}

/// What one grasp picture shows.
#[derive(Clone, Copy, Debug)]
pub struct PictureInput<'a> {
    /// The rendered view the picture is drawn over.
    pub frame: &'a DepthFrame,
    /// The target: the object index in the frame's [`HitTarget::Object`].
    pub target: usize,
    /// World points with the model's predicted scores in [0, 1] (scores outside are clamped;
    /// points or scores that are not finite are ignored).
    pub scored_points: &'a [([f32; 3], f32)],
    /// The executed grasp, if any.
    pub grasp: Option<GraspGlyph>,
    /// World contact points of the fingers on the object.
    pub contacts: &'a [[f32; 3]],
    /// Text for the top-left corner (`\n` starts a new line); empty for none.
    pub caption: &'a str,
}

/// Draws the picture: the frame's pixels (the target painted with the heat colour of its
/// nearest scored point within [`SCORE_RADIUS`], everything else in the greys of
/// [`crate::sensor::images::write_heatmap_png`], all shaded by incidence), then the grasp
/// glyph, the contacts and the caption. Never panics: geometry behind the camera or outside
/// the image is clipped away, and a frame whose pixel list is shorter than its camera says is
/// drawn black where pixels are missing.
pub fn grasp_picture(input: &PictureInput) -> RgbImage {
    let camera = &input.frame.camera;
    let k = camera.intrinsics;
    let grid = ScoreGrid::new(input.scored_points, SCORE_RADIUS);
    let eye = camera.eye();
    let n = k.width as usize * k.height as usize;
    let mut rgb = vec![0u8; n * 3];
    for (out, pixel) in rgb.chunks_exact_mut(3).zip(&input.frame.pixels) {
        if let Some(hit) = pixel {
            let base = match hit.target {
                HitTarget::Object(o) if o == input.target => grid
                    .nearest(hit.point)
                    .map_or(OBJECT_GREY, |s| heat_colour(s).map(f32::from)),
                HitTarget::Object(_) => OBJECT_GREY,
                HitTarget::Table => TABLE_COLOUR,
                HitTarget::Gripper { .. } => GRIPPER_COLOUR,
            };
            let shade = shade(hit, eye);
            for (o, c) in out.iter_mut().zip(base) {
                *o = to_byte(c * shade);
            }
        }
    }
    let Some(mut img) = RgbImage::from_raw(k.width, k.height, rgb) else {
        return RgbImage::new(k.width, k.height);
    };
    // Line widths and dot sizes grow with the picture so a large one still reads at a glance;
    // 240 rows is the smallest view graspbed renders.
    let scale = (k.height.min(k.width) as f32 / 240.0).max(1.0);
    if let Some(glyph) = &input.grasp {
        draw_glyph(&mut img, camera, glyph, scale);
    }
    for c in input.contacts {
        if let Some(uv) = camera.project(Vector::from(*c)) {
            draw_disc(&mut img, uv, 3.5 * scale, [255, 255, 255]);
            draw_disc(&mut img, uv, 2.0 * scale, [0, 0, 0]);
        }
    }
    draw_caption(&mut img, input.caption, scale);
    img
}

/// [`grasp_picture`] written as a PNG (encoded in memory, then written atomically).
pub fn write_grasp_picture(path: &Path, input: &PictureInput) -> Result<(), ImageError> {
    let img = grasp_picture(input);
    let err = |message: String| ImageError::Write {
        path: path.to_path_buf(),
        message,
    };
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(|e| err(e.to_string()))?;
    crate::io::write_atomic(path, &bytes).map_err(|e| err(e.to_string()))
}

/// The incidence shading of write_heatmap_png, computed here from the hit itself so a
/// hand-built frame with a short pixel list cannot make it index out of bounds.
fn shade(hit: &PixelHit, eye: Vector) -> f32 {
    let to_camera = eye - hit.point;
    let cos = hit.normal.dot(to_camera) / to_camera.length();
    if cos.is_finite() {
        0.35 + 0.65 * cos.clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// The scored points bucketed in a uniform 3-D grid of cells the search radius wide, so the
/// ball around a query overlaps at most 2x2x2 cells. A lookup searches the query's own cell
/// first, then only those of the others that could still hold a nearer point: with a model's
/// dense samples, a few dozen distance tests instead of one per point.
struct ScoreGrid {
    radius: f32,
    origin: Vector,
    cell: f32,
    dims: [usize; 3],
    /// `items[starts[c]..starts[c + 1]]` are the points of cell `c`, in input order.
    starts: Vec<u32>,
    items: Vec<u32>,
    points: Vec<Vector>,
    scores: Vec<f32>,
}

impl ScoreGrid {
    /// Caps the cell count: scored points spread over kilometres (bad input) must not
    /// allocate a grid the size of the spread; the cells grow instead, which keeps lookups
    /// correct and only makes them slower.
    const MAX_CELLS: usize = 1 << 18;

    fn new(scored: &[([f32; 3], f32)], radius: f32) -> ScoreGrid {
        let (points, scores): (Vec<Vector>, Vec<f32>) = scored
            .iter()
            .map(|&(p, s)| (Vector::from(p), s))
            .filter(|(p, s)| p.is_finite() && s.is_finite())
            .unzip();
        let (lo, hi) = points.iter().fold(
            (
                Vector::splat(f32::INFINITY),
                Vector::splat(f32::NEG_INFINITY),
            ),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let extent = if points.is_empty() {
            Vector::ZERO
        } else {
            hi - lo
        };
        let mut cell = radius;
        let dims = loop {
            // f32 -> usize saturates, so a huge extent gives a huge count and another doubling.
            let dims = extent.to_array().map(|e| (e / cell) as usize + 1);
            let total = dims.iter().try_fold(1usize, |acc, &d| acc.checked_mul(d));
            if total.is_some_and(|t| t <= Self::MAX_CELLS) {
                break dims;
            }
            cell *= 2.0;
        };
        let origin = if points.is_empty() { Vector::ZERO } else { lo };
        let cell_of = |p: Vector| {
            let c = ((p - origin) / cell).to_array();
            let idx = [0, 1, 2].map(|a| (c[a] as usize).min(dims[a] - 1));
            (idx[2] * dims[1] + idx[1]) * dims[0] + idx[0]
        };
        // A counting sort keeps each cell's points in input order: ties between equidistant
        // points then always resolve the same way.
        let mut starts = vec![0u32; dims[0] * dims[1] * dims[2] + 1];
        for p in &points {
            starts[cell_of(*p) + 1] += 1;
        }
        for c in 1..starts.len() {
            starts[c] += starts[c - 1];
        }
        let mut fill = starts.clone();
        let mut items = vec![0u32; points.len()];
        for (i, p) in points.iter().enumerate() {
            let c = cell_of(*p);
            items[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        ScoreGrid {
            radius,
            origin,
            cell,
            dims,
            starts,
            items,
            points,
            scores,
        }
    }

    /// The score of the point nearest to `p` within the radius (the earliest in input order
    /// among equally near ones), if any: exactly what a search of every point would give.
    fn nearest(&self, p: Vector) -> Option<f32> {
        if self.points.is_empty() || !p.is_finite() {
            return None;
        }
        // Positions in cell units, computed as when the points were bucketed.
        let t = ((p - self.origin) / self.cell).to_array();
        let reach = self.radius / self.cell;
        let mut range = [(0usize, 0usize); 3];
        let mut own = [0usize; 3];
        for a in 0..3 {
            let (l, h) = ((t[a] - reach).floor(), (t[a] + reach).floor());
            if h < 0.0 || l >= self.dims[a] as f32 {
                return None;
            }
            let last = self.dims[a] - 1;
            range[a] = (l.max(0.0) as usize, (h as usize).min(last));
            own[a] = (t[a].max(0.0) as usize).min(last);
        }
        let r2 = self.radius * self.radius;
        let mut best: Option<(f32, u32)> = None;
        let search = |cell: [usize; 3], best: &mut Option<(f32, u32)>| {
            let c = (cell[2] * self.dims[1] + cell[1]) * self.dims[0] + cell[0];
            let items = &self.items[self.starts[c] as usize..self.starts[c + 1] as usize];
            for &i in items {
                let d2 = self.points[i as usize].distance_squared(p);
                let better = match *best {
                    None => d2 <= r2,
                    Some((bd, bi)) => d2 < bd || (d2 == bd && i < bi),
                };
                if better {
                    *best = Some((d2, i));
                }
            }
        };
        search(own, &mut best);
        for z in range[2].0..=range[2].1 {
            for y in range[1].0..=range[1].1 {
                for x in range[0].0..=range[0].1 {
                    let cell = [x, y, z];
                    if cell == own {
                        continue;
                    }
                    // The distance from `p` to the cell's box, less a hair so rounding in
                    // the bucketing can never skip a point on a cell's edge; a cell farther
                    // than the best so far cannot hold a nearer (or equally near) point.
                    let gap2: f32 = (0..3)
                        .map(|a| {
                            let gap = (cell[a] as f32 - t[a]).max(t[a] - (cell[a] + 1) as f32);
                            let gap = (gap.max(0.0) - 1e-3).max(0.0) * self.cell;
                            gap * gap
                        })
                        .sum();
                    if gap2 > best.map_or(r2, |b| b.0) {
                        continue;
                    }
                    search(cell, &mut best);
                }
            }
        }
        best.map(|(_, i)| self.scores[i as usize])
    }
}

/// The U glyph: two fingers along the approach at +/- width / 2 on the closing axis, the palm
/// bar joining their backs and the approach stem behind the palm. Drawn twice, a dark outline
/// under the coloured core, so it reads on the bright and the dark ends of the heat ramp.
fn draw_glyph(img: &mut RgbImage, camera: &Camera, glyph: &GraspGlyph, scale: f32) {
    if !(glyph.width.is_finite() && glyph.finger_length.is_finite()) {
        return;
    }
    let o = glyph.tcp.translation;
    let closing = glyph.tcp.rotation * Vector::Y;
    let approach = glyph.tcp.rotation * Vector::Z;
    let half = closing * (glyph.width.max(0.0) / 2.0);
    let back = approach * glyph.finger_length.max(0.0);
    let segments = [
        (o + half, o + half - back),
        (o - half, o - half - back),
        (o + half - back, o - half - back),
        (o - back, o - back * 2.0),
    ];
    let projected: Vec<([f32; 2], [f32; 2])> = segments
        .iter()
        .filter_map(|&(a, b)| project_segment(camera, a, b))
        .collect();
    let colour = if glyph.held {
        HELD_COLOUR
    } else {
        FAILED_COLOUR
    };
    for &(a, b) in &projected {
        draw_segment(img, a, b, 2.5 * scale, [20, 20, 20]);
    }
    for &(a, b) in &projected {
        draw_segment(img, a, b, 1.4 * scale, colour);
    }
}

/// A world segment in pixel coordinates, cut at the near plane: the part behind the camera
/// (or nearer than near) would project to garbage, or to infinity at the camera plane.
fn project_segment(camera: &Camera, a: Vector, b: Vector) -> Option<([f32; 2], [f32; 2])> {
    let near = camera.near;
    let mut a = camera.pose.inverse_transform_point(a);
    let mut b = camera.pose.inverse_transform_point(b);
    if !(a.is_finite() && b.is_finite()) || (a.z < near && b.z < near) {
        return None;
    }
    if a.z < near {
        a = a + (b - a) * ((near - a.z) / (b.z - a.z));
    } else if b.z < near {
        b = b + (a - b) * ((near - b.z) / (a.z - b.z));
    }
    let k = &camera.intrinsics;
    // Clamp to the near plane against rounding in the cut above.
    let to_px = |p: Vector| {
        let z = p.z.max(near);
        [k.fx * p.x / z + k.cx, k.fy * p.y / z + k.cy]
    };
    let (pa, pb) = (to_px(a), to_px(b));
    (pa.iter().chain(&pb).all(|c| c.is_finite())).then_some((pa, pb))
}

/// The caption in white on a translucent dark band in the top-left corner, in the font the
/// charts use (embedded, so no system font is needed).
fn draw_caption(img: &mut RgbImage, caption: &str, scale: f32) {
    let lines: Vec<&str> = caption.lines().collect();
    if lines.iter().all(|l| l.trim().is_empty()) {
        return;
    }
    let Some(painter) = painter() else {
        return;
    };
    let size = 13.0 * scale;
    let pad = (4.0 * scale).round();
    let line_height = painter.line_height(size).ceil();
    let widest = lines
        .iter()
        .map(|l| painter.width(l, size))
        .fold(0.0f32, f32::max);
    let band_w = ((widest + 2.0 * pad).ceil() as u32).min(img.width());
    let band_h = ((line_height * lines.len() as f32 + 2.0 * pad) as u32).min(img.height());
    blend_rect(img, band_w, band_h, [0, 0, 0], 0.65);
    for (i, line) in lines.iter().enumerate() {
        let at = [pad, pad + line_height * i as f32];
        painter.draw(
            img,
            line,
            size,
            [255; 3],
            at,
            0.0,
            VAlign::Top,
            Turn::Upright,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensor::camera::CameraBuilder;
    use rapier3d::math::{Matrix, Rotation};

    /// A 64x48 camera 1 m above the table plane looking straight down: the left half of the
    /// image sees object 0 (the target), the right quarter object 1, the rest the table,
    /// every surface facing the camera (so shading is 1 and colours are exact).
    fn synthetic_frame() -> DepthFrame {
        let camera = CameraBuilder::new(64, 48)
            .look_at(Vector::new(0.0, 0.0, 1.0), Vector::ZERO, Vector::Y)
            .build()
            .unwrap();
        let mut pixels = Vec::new();
        for y in 0..48 {
            for x in 0..64 {
                let point = camera.unproject(x as f32 + 0.5, y as f32 + 0.5, 1.0);
                let target = match x {
                    0..32 => HitTarget::Object(0),
                    48.. => HitTarget::Object(1),
                    _ => HitTarget::Table,
                };
                pixels.push(Some(PixelHit {
                    depth: 1.0,
                    point,
                    normal: (camera.eye() - point).normalize(),
                    target,
                    triangle: 0,
                    barycentric: [1.0, 0.0, 0.0],
                }));
            }
        }
        DepthFrame { camera, pixels }
    }

    /// Scored points every 5 mm over the target's pixels of rows 8..40: score 1 left of the
    /// image's x = 16 column, 0 right of it.
    fn scored(frame: &DepthFrame) -> Vec<([f32; 3], f32)> {
        let cam = &frame.camera;
        let (a, b) = (cam.unproject(0.0, 8.0, 1.0), cam.unproject(32.0, 40.0, 1.0));
        let split = cam.unproject(16.0, 0.0, 1.0).x;
        let (lo, hi) = (a.min(b), a.max(b));
        let mut out = Vec::new();
        let mut x = lo.x;
        while x <= hi.x {
            let mut y = lo.y;
            while y <= hi.y {
                out.push(([x, y, 0.0], if x < split { 1.0 } else { 0.0 }));
                y += 0.005;
            }
            x += 0.005;
        }
        out
    }

    fn input<'a>(
        frame: &'a DepthFrame,
        points: &'a [([f32; 3], f32)],
        grasp: Option<GraspGlyph>,
    ) -> PictureInput<'a> {
        PictureInput {
            frame,
            target: 0,
            scored_points: points,
            grasp,
            contacts: &[],
            caption: "",
        }
    }

    /// Which side of the image the projection of world +x falls on depends on the look-at;
    /// this finds the pixel column of a world x so tests don't assume it.
    fn px(frame: &DepthFrame, world: [f32; 3]) -> (u32, u32) {
        let [u, v] = frame.camera.project(Vector::from(world)).unwrap();
        (u as u32, v as u32)
    }

    #[test]
    fn target_pixels_take_the_colour_of_their_nearest_scored_point() {
        let frame = synthetic_frame();
        let points = scored(&frame);
        let img = grasp_picture(&input(&frame, &points, None));
        let high = img.get_pixel(6, 24).0;
        let low = img.get_pixel(26, 24).0;
        assert_eq!(high, heat_colour(1.0), "score 1: yellow");
        assert_eq!(low, heat_colour(0.0), "score 0: purple");
        assert!(high[0] > 200 && high[1] > 180 && high[2] < 100, "{high:?}");
        assert!(low[2] > low[1] + 40 && low[0] > low[1], "{low:?}");
        // Rows 2 and 45 of the target are more than 1.5 cm (about a pixel) from the scored
        // band: grey, like the other object; the table keeps its colour.
        assert_eq!(img.get_pixel(10, 2).0, [170; 3]);
        assert_eq!(img.get_pixel(10, 45).0, [170; 3]);
        assert_eq!(img.get_pixel(56, 24).0, [170; 3]);
        assert_eq!(img.get_pixel(40, 24).0, [120, 110, 100]);
    }

    #[test]
    fn the_grid_finds_the_same_nearest_point_as_brute_force() {
        let mut points = Vec::new();
        // A deterministic scatter with duplicates, a NaN and a far outlier.
        for i in 0..500u32 {
            let h = i.wrapping_mul(2_654_435_761);
            let f = |s: u32| ((h >> s) & 0xff) as f32 / 255.0 * 0.1;
            points.push(([f(0), f(8), f(16)], (i % 7) as f32 / 6.0));
        }
        points.push(([0.05; 3], 0.5));
        points.push(([0.05; 3], 0.25));
        points.push(([f32::NAN, 0.0, 0.0], 1.0));
        points.push(([1.0e6, 0.0, 0.0], 1.0));
        let grid = ScoreGrid::new(&points, SCORE_RADIUS);
        for i in 0..400u32 {
            let h = i.wrapping_mul(40_503).wrapping_add(12_345);
            let f = |s: u32| ((h >> s) & 0x3f) as f32 / 63.0 * 0.14 - 0.02;
            let q = Vector::new(f(0), f(6), f(12));
            let brute = points
                .iter()
                .filter(|(p, _)| Vector::from(*p).is_finite())
                .map(|(p, s)| (Vector::from(*p).distance_squared(q), *s))
                .filter(|(d, _)| *d <= SCORE_RADIUS * SCORE_RADIUS)
                .fold(None, |best: Option<(f32, f32)>, (d, s)| match best {
                    Some((bd, _)) if bd <= d => best,
                    _ => Some((d, s)),
                })
                .map(|(_, s)| s);
            assert_eq!(grid.nearest(q), brute, "query {q:?}");
        }
        // Of two equally near points the earlier wins.
        assert_eq!(grid.nearest(Vector::splat(0.05)), Some(0.5));
    }

    /// A grasp approaching along world +x, closing along world y, over the target.
    fn sideways_grasp(held: bool) -> GraspGlyph {
        let rotation = Rotation::from_mat3(&Matrix::from_cols(-Vector::Z, Vector::Y, Vector::X));
        GraspGlyph {
            tcp: Pose::from_parts(Vector::new(-0.05, 0.0, 0.3), rotation),
            width: 0.08,
            finger_length: 0.05,
            held,
        }
    }

    #[test]
    fn the_glyph_is_green_when_held_and_red_when_not() {
        let frame = synthetic_frame();
        let points = scored(&frame);
        let plain = grasp_picture(&input(&frame, &points, None));
        // The middle of a finger: halfway back from the fingertip, on the closing axis.
        let g = sideways_grasp(true);
        let finger_mid = g.tcp.translation + Vector::Y * 0.04 - Vector::X * 0.025;
        let (fx, fy) = px(&frame, finger_mid.to_array());
        for (held, colour) in [(true, HELD_COLOUR), (false, FAILED_COLOUR)] {
            let img = grasp_picture(&input(&frame, &points, Some(sideways_grasp(held))));
            assert_eq!(img.get_pixel(fx, fy).0, colour, "held = {held}");
            let (mut green, mut red, mut changed) = (0, 0, 0);
            for (a, b) in img.pixels().zip(plain.pixels()) {
                if a != b {
                    changed += 1;
                }
                green += usize::from(a.0 == HELD_COLOUR);
                red += usize::from(a.0 == FAILED_COLOUR);
            }
            // Four segments a few pixels long each, at least 2 px wide.
            assert!(changed > 60, "{changed}");
            if held {
                assert!(green > 20 && red == 0, "{green} {red}");
            } else {
                assert!(red > 20 && green == 0, "{green} {red}");
            }
        }
    }

    #[test]
    fn a_grasp_behind_the_camera_draws_nothing_and_one_across_it_is_clipped() {
        let frame = synthetic_frame();
        let points = scored(&frame);
        let plain = grasp_picture(&input(&frame, &points, None));
        let mut behind = sideways_grasp(false);
        behind.tcp.translation.z = 2.0;
        assert_eq!(grasp_picture(&input(&frame, &points, Some(behind))), plain);

        // Approaching straight down from above the camera: the fingers cross the camera
        // plane, the palm and stem are behind it.
        let down = Rotation::from_mat3(&Matrix::from_cols(-Vector::X, Vector::Y, -Vector::Z));
        let across = GraspGlyph {
            tcp: Pose::from_parts(Vector::new(0.0, 0.0, 0.7), down),
            width: 0.1,
            finger_length: 0.5,
            held: true,
        };
        let img = grasp_picture(&input(&frame, &points, Some(across)));
        assert_ne!(img, plain, "the parts in front are drawn");

        // Garbage poses and sizes draw nothing.
        for (t, w) in [(f32::NAN, 0.08), (0.0, f32::INFINITY), (1.0e30, 0.08)] {
            let mut g = sideways_grasp(true);
            g.tcp.translation.x = t;
            g.width = w;
            let img = grasp_picture(&input(&frame, &points, Some(g)));
            assert_eq!(img.dimensions(), (64, 48));
        }
    }

    #[test]
    fn contacts_and_caption_are_drawn_and_a_short_pixel_list_does_not_panic() {
        let mut frame = synthetic_frame();
        let points = scored(&frame);
        let contact = frame.camera.unproject(40.5, 36.5, 1.0).to_array();
        let behind = [0.0, 0.0, 3.0];
        let pic = PictureInput {
            contacts: &[contact, behind],
            caption: "held",
            ..input(&frame, &points, None)
        };
        let img = grasp_picture(&pic);
        assert_eq!(img.get_pixel(40, 36).0, [0, 0, 0], "the dot's centre");
        assert_eq!(img.get_pixel(40, 33).0, [255; 3], "its ring");
        // White text on the dark band, top left; the band darkens what it covers.
        let band = img.get_pixel(2, 2).0;
        assert!(band.iter().all(|&c| c < 80), "{band:?}");
        let white = (0..20)
            .flat_map(|y| (0..64).map(move |x| (x, y)))
            .filter(|&(x, y)| img.get_pixel(x, y).0.iter().all(|&c| c > 150))
            .count();
        assert!(white > 10, "{white}");
        // A second line makes the band taller.
        let plain = grasp_picture(&input(&frame, &points, None));
        let band_rows = |caption: &str| {
            let img = grasp_picture(&PictureInput {
                caption,
                ..input(&frame, &points, None)
            });
            (0..48)
                .filter(|&y| img.get_pixel(1, y) != plain.get_pixel(1, y))
                .count()
        };
        let (one, two) = (band_rows("held"), band_rows("held\nby the handle"));
        assert!(one > 10 && two > one + 10, "{one} {two}");
        assert_eq!(band_rows(""), 0);

        frame.pixels.truncate(100);
        let points = scored(&frame);
        let img = grasp_picture(&input(&frame, &points, Some(sideways_grasp(true))));
        assert_eq!(img.get_pixel(63, 47).0, [0, 0, 0]);
    }

    #[test]
    fn the_same_input_gives_the_same_png_bytes() {
        let frame = synthetic_frame();
        let points = scored(&frame);
        let dir = std::env::temp_dir().join(format!("graspbed-picture-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let pic = PictureInput {
            caption: "bottle: 0.82",
            contacts: &[[0.0, 0.0, 0.0]],
            ..input(&frame, &points, Some(sideways_grasp(true)))
        };
        let (a, b) = (dir.join("a.png"), dir.join("b.png"));
        write_grasp_picture(&a, &pic).unwrap();
        write_grasp_picture(&b, &pic).unwrap();
        let bytes = std::fs::read(&a).unwrap();
        assert_eq!(bytes, std::fs::read(&b).unwrap());
        let decoded = image::load_from_memory(&bytes).unwrap();
        assert_eq!((decoded.width(), decoded.height()), (64, 48));
        assert!(write_grasp_picture(&dir.join("missing/x.png"), &pic).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
