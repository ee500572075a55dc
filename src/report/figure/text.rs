//! Text drawn into pictures with a font embedded in the binary (Ubuntu Light, shipped by the
//! `epaint_default_fonts` crate), so charts and captions look the same on every machine and
//! never depend on system fonts or fontconfig. [`Painter`] places each glyph itself (with
//! ab_glyph) rather than through plotters: plotters 0.3.7's `ab_glyph` text drops each
//! glyph's side bearing and rounds every pen position, which runs letters together ("cl"
//! reads as "d").

use std::sync::OnceLock;

use ab_glyph::{Font, FontRef, ScaleFont, point};
use image::RgbImage;

/// The embedded font (TrueType bytes) for every text graspbed draws into a picture.
pub(crate) const FONT_TTF: &[u8] = epaint_default_fonts::UBUNTU_LIGHT;

/// How a line of text is turned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Turn {
    /// Reading left to right.
    Upright,
    /// A quarter turn anticlockwise: reading bottom to top, as axis titles and long tick
    /// labels are set.
    Left,
}

/// Which line of the text its anchor's vertical coordinate (before turning) is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum VAlign {
    /// The ascent line: the text hangs below the anchor.
    Top,
    /// Half the capital height above the baseline: capitals and digits are centred on it.
    Middle,
}

/// Draws text with the embedded font straight into an image: each glyph at its exact
/// sub-pixel pen position (advance and kerning) with its side bearing, its coverage blended.
pub(crate) struct Painter {
    font: FontRef<'static>,
    /// The height of a capital `H` per px of size.
    cap: f32,
}

/// The painter for the embedded font, parsed once; `None` if the font does not parse (it
/// always does: it is compiled in, and the tests draw with it).
pub(crate) fn painter() -> Option<&'static Painter> {
    static PAINTER: OnceLock<Option<Painter>> = OnceLock::new();
    PAINTER
        .get_or_init(|| {
            let font = FontRef::try_from_slice(FONT_TTF).ok()?;
            let scaled = font.as_scaled(100.0);
            let h = scaled.scaled_glyph('H');
            let cap = font
                .outline_glyph(h)
                .map_or(0.7 * scaled.ascent(), |o| -o.px_bounds().min.y)
                / 100.0;
            Some(Painter { font, cap })
        })
        .as_ref()
}

impl Painter {
    /// The advance width of `text` at `size` px.
    pub(crate) fn width(&self, text: &str, size: f32) -> f32 {
        let font = self.font.as_scaled(size);
        let mut x = 0.0;
        let mut prev = None;
        for c in text.chars() {
            let id = font.glyph_id(c);
            if let Some(p) = prev {
                x += font.kern(p, id);
            }
            x += font.h_advance(id);
            prev = Some(id);
        }
        x
    }

    /// The distance between the baselines of two lines at `size` px.
    pub(crate) fn line_height(&self, size: f32) -> f32 {
        let font = self.font.as_scaled(size);
        font.height() + font.line_gap()
    }

    /// Draws one line of `text` at `size` px in `colour`. Before turning, the anchor `at`
    /// is `h` of the way along the text's advance (0 = its start, 0.5 = centred, 1 = its end)
    /// and on its `v` line. Pixels outside the image are dropped.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn draw(
        &self,
        img: &mut RgbImage,
        text: &str,
        size: f32,
        colour: [u8; 3],
        at: [f32; 2],
        h: f32,
        v: VAlign,
        turn: Turn,
    ) {
        if !(size.is_finite() && size > 0.0 && at[0].is_finite() && at[1].is_finite()) {
            return;
        }
        let font = self.font.as_scaled(size);
        let (ax, ay) = (at[0].round() as i64, at[1].round() as i64);
        let (w, hgt) = (i64::from(img.width()), i64::from(img.height()));
        let baseline = match v {
            VAlign::Top => font.ascent(),
            VAlign::Middle => self.cap * size / 2.0,
        };
        let mut x = -h * self.width(text, size);
        let mut prev = None;
        for c in text.chars() {
            let id = font.glyph_id(c);
            if let Some(p) = prev {
                x += font.kern(p, id);
            }
            prev = Some(id);
            let glyph = id.with_scale_and_position(font.scale(), point(x, baseline));
            x += font.h_advance(id);
            let Some(outline) = font.outline_glyph(glyph) else {
                continue;
            };
            let min = outline.px_bounds().min;
            let (bx, by) = (min.x as i64, min.y as i64);
            outline.draw(|gx, gy, coverage| {
                let (tx, ty) = (bx + i64::from(gx), by + i64::from(gy));
                let (px, py) = match turn {
                    Turn::Upright => (ax + tx, ay + ty),
                    Turn::Left => (ax + ty, ay - tx),
                };
                if (0..w).contains(&px) && (0..hgt).contains(&py) {
                    let pixel = img.get_pixel_mut(px as u32, py as u32);
                    let a = coverage.clamp(0.0, 1.0);
                    for (c, &new) in pixel.0.iter_mut().zip(&colour) {
                        *c = (f32::from(*c) * (1.0 - a) + f32::from(new) * a).round() as u8;
                    }
                }
            });
        }
    }
}
