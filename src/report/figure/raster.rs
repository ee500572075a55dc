//! Raster primitives on an [`RgbImage`]: anti-aliased lines and discs, translucent
//! rectangles and per-pixel blending, all clipped to the image so off-screen geometry costs
//! nothing and never panics.

use image::RgbImage;

/// A channel value rounded to a byte. `+ 0.5` and truncation instead of `f32::round`, which
/// is a libm call on baseline x86-64 and was most of the time of a picture.
pub(crate) fn to_byte(c: f32) -> u8 {
    (c.clamp(0.0, 255.0) + 0.5) as u8
}

/// Blends `colour` into pixel `(x, y)` with weight `alpha` in [0, 1].
fn blend(img: &mut RgbImage, x: u32, y: u32, colour: [u8; 3], alpha: f32) {
    if alpha <= 0.0 {
        return;
    }
    let a = alpha.min(1.0);
    let px = img.get_pixel_mut(x, y);
    for (c, &new) in px.0.iter_mut().zip(&colour) {
        *c = to_byte(f32::from(*c) * (1.0 - a) + f32::from(new) * a);
    }
}

/// An anti-aliased line of half-width `half` px with round caps, drawn as the coverage of
/// each pixel centre by the capsule around the segment. The segment is first clipped to the
/// image (plus the line's width) so a segment reaching far off-screen costs no more than one
/// across the image, and huge coordinates never reach the pixel loop.
pub(crate) fn draw_segment(
    img: &mut RgbImage,
    a: [f32; 2],
    b: [f32; 2],
    half: f32,
    colour: [u8; 3],
) {
    let (w, h) = (img.width() as f32, img.height() as f32);
    let pad = half + 1.0;
    let Some((a, b)) = clip_to_rect(a, b, [-pad, -pad], [w + pad, h + pad]) else {
        return;
    };
    let x0 = (a[0].min(b[0]) - pad).floor().max(0.0) as u32;
    let x1 = ((a[0].max(b[0]) + pad).ceil().min(w) as u32).min(img.width());
    let y0 = (a[1].min(b[1]) - pad).floor().max(0.0) as u32;
    let y1 = ((a[1].max(b[1]) + pad).ceil().min(h) as u32).min(img.height());
    let d = [b[0] - a[0], b[1] - a[1]];
    let len2 = d[0] * d[0] + d[1] * d[1];
    for y in y0..y1 {
        for x in x0..x1 {
            let p = [x as f32 + 0.5 - a[0], y as f32 + 0.5 - a[1]];
            let t = if len2 > 0.0 {
                ((p[0] * d[0] + p[1] * d[1]) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let dist = ((p[0] - t * d[0]).powi(2) + (p[1] - t * d[1]).powi(2)).sqrt();
            blend(img, x, y, colour, half + 0.5 - dist);
        }
    }
}

/// Liang-Barsky: the part of segment `a`-`b` inside the rectangle `lo`..`hi`, if any.
fn clip_to_rect(
    a: [f32; 2],
    b: [f32; 2],
    lo: [f32; 2],
    hi: [f32; 2],
) -> Option<([f32; 2], [f32; 2])> {
    let d = [b[0] - a[0], b[1] - a[1]];
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for axis in 0..2 {
        for (p, q) in [
            (-d[axis], a[axis] - lo[axis]),
            (d[axis], hi[axis] - a[axis]),
        ] {
            if p == 0.0 {
                if q < 0.0 {
                    return None;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
            }
        }
    }
    // NaN (from a non-finite endpoint) compares as neither: no segment either way.
    if t0.partial_cmp(&t1).is_none_or(|o| o.is_gt()) {
        return None;
    }
    let at = |t: f32| [a[0] + d[0] * t, a[1] + d[1] * t];
    Some((at(t0), at(t1)))
}

/// An anti-aliased filled disc.
pub(crate) fn draw_disc(img: &mut RgbImage, c: [f32; 2], r: f32, colour: [u8; 3]) {
    let (w, h) = (img.width() as f32, img.height() as f32);
    if !(c[0] > -r - 1.0 && c[0] < w + r + 1.0 && c[1] > -r - 1.0 && c[1] < h + r + 1.0) {
        return;
    }
    let x0 = (c[0] - r - 1.0).floor().max(0.0) as u32;
    let x1 = ((c[0] + r + 1.0).ceil().min(w)) as u32;
    let y0 = (c[1] - r - 1.0).floor().max(0.0) as u32;
    let y1 = ((c[1] + r + 1.0).ceil().min(h)) as u32;
    for y in y0..y1 {
        for x in x0..x1 {
            let dist = ((x as f32 + 0.5 - c[0]).powi(2) + (y as f32 + 0.5 - c[1]).powi(2)).sqrt();
            blend(img, x, y, colour, r + 0.5 - dist);
        }
    }
}

/// Blends `colour` with weight `alpha` into every pixel of the rectangle with corners (0, 0)
/// and `(width, height)` (exclusive), cut to the image.
pub(crate) fn blend_rect(img: &mut RgbImage, width: u32, height: u32, colour: [u8; 3], alpha: f32) {
    for y in 0..height.min(img.height()) {
        for x in 0..width.min(img.width()) {
            blend(img, x, y, colour, alpha);
        }
    }
}
