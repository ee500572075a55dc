//! Grouped bar charts of rates for reports: one group per scenario, one bar per series
//! (model / grasp source), each with its 95% interval, drawn with plotters into memory and
//! written as a PNG atomically.
//!
//! plotters lays the chart out with the embedded font (`figure::text`) registered for its
//! `ab_glyph` backend, but the letters themselves are drawn by that module's `Painter` once
//! plotters is done.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use image::RgbImage;
use plotters::backend::BitMapBackend;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::text::{FONT_TTF, Turn, VAlign, painter};

/// The name the embedded font is registered under with plotters.
const FONT_FAMILY: &str = "graspbed-sans";

/// Series colours in order of first appearance: the Tableau 10 palette, distinct for the
/// colour-blind in its first entries and standard in plotting tools. More series than
/// colours reuse them in order.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// One bar: a series' rate in a group, with its interval.
#[derive(Clone, Debug, PartialEq)]
pub struct Bar {
    /// The series the bar belongs to (e.g. "affordance / oracle"): bars of one series share
    /// a colour and a legend entry.
    pub series: String,
    /// The rate, in [0, 1] (values outside are clamped to the axis).
    pub value: f64,
    /// Lower end of the 95% interval.
    pub lo: f64,
    /// Upper end of the 95% interval.
    pub hi: f64,
}

/// The bars above one label (e.g. a scenario name).
#[derive(Clone, Debug, PartialEq)]
pub struct BarGroup {
    /// The label under the axis.
    pub label: String,
    /// The bars, one per series; a series missing from a group leaves its slot empty.
    pub bars: Vec<Bar>,
}

/// Why a chart could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ChartError {
    /// There was nothing to draw.
    #[error("{}: nothing to chart: no groups, or no group has a bar", path.display())]
    Empty {
        /// The chart file.
        path: PathBuf,
    },
    /// A value, or an end of an interval, is NaN or infinite.
    #[error(
        "{}: group `{group}`, series `{series}`: {what} is {value}, not a finite number",
        path.display()
    )]
    NotFinite {
        /// The chart file.
        path: PathBuf,
        /// The group's label.
        group: String,
        /// The bar's series.
        series: String,
        /// Which number: `value`, `lo` or `hi`.
        what: &'static str,
        /// The number.
        value: f64,
    },
    /// Drawing failed (the embedded font could not be loaded, or plotters failed).
    #[error("{}: drawing the chart failed: {message}", path.display())]
    Draw {
        /// The chart file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// Encoding the PNG or writing the file failed.
    #[error("{}: {message}", path.display())]
    Write {
        /// The chart file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
}

/// Registers the embedded font with plotters once per process: plotters looks fonts up by
/// name in a global table to lay out its mesh, even where it draws no letters.
fn font_registered() -> bool {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT_TTF).is_ok()
    })
}

fn font(size: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FONT_FAMILY), size, FontStyle::Normal)
}

/// The advance width of `text` at `size` px (0 without a font: then nothing is drawn).
fn text_width(text: &str, size: f64) -> f64 {
    painter().map_or(0.0, |p| f64::from(p.width(text, size as f32)))
}

/// Text sizes, px.
const TITLE_SIZE: f64 = 24.0;
const LEGEND_SIZE: f64 = 16.0;
const LABEL_SIZE: f64 = 15.0;
const AXIS_SIZE: f64 = 15.0;
/// Room left of the plotting area for the y tick labels and the y label, and right of it.
const LEFT: u32 = 80;
const RIGHT: u32 = 30;
/// The plotting area's height, px.
const PLOT_HEIGHT: u32 = 430;
/// Per series within a group, and around each cluster, px; beyond `MAX_WIDTH` the bars get
/// thinner instead, since a wider PNG is no longer viewable.
const BAR_SLOT: u32 = 26;
const CLUSTER_GAP: u32 = 40;
const MIN_WIDTH: u32 = 1000;
const MAX_WIDTH: u32 = 6000;
/// The widest a bar gets, px: with few groups, slabs would read as areas.
const MAX_BAR: f64 = 60.0;
/// Labels longer than this many characters are cut short: a label is a name, and a turned
/// label as long as a paragraph would make the picture mostly label.
const MAX_LABEL_CHARS: usize = 48;
/// Wrapped labels use at most this many lines before they are turned vertical instead.
const MAX_LABEL_LINES: usize = 3;
const INK: [u8; 3] = [40, 40, 40];

/// How the group labels are set under the axis.
enum Labels {
    /// Horizontally, each as one or more lines.
    Lines(Vec<Vec<String>>),
    /// Turned to read bottom to top, each on one line.
    Turned(Vec<String>),
}

impl Labels {
    /// Wraps each label to the group's slot (`slot` px wide) at spaces and after `_`, `-`
    /// and `/` (scenario and model names are often one long identifier); if some label
    /// still does not fit in a few lines, all are turned so the chart stays uniform.
    fn fit(groups: &[BarGroup], slot: f64) -> Labels {
        let room = (slot - 8.0).max(1.0);
        let cut: Vec<String> = groups.iter().map(|g| shorten(&g.label)).collect();
        let mut wrapped = Vec::with_capacity(cut.len());
        for label in &cut {
            match wrap(label, room) {
                Some(lines) if lines.len() <= MAX_LABEL_LINES => wrapped.push(lines),
                _ => return Labels::Turned(cut),
            }
        }
        Labels::Lines(wrapped)
    }

    /// The height the labels need under the axis, px.
    fn height(&self) -> u32 {
        let h = match self {
            Labels::Lines(l) => {
                l.iter().map(Vec::len).max().unwrap_or(1) as f64 * label_line_height() + 10.0
            }
            Labels::Turned(l) => {
                l.iter()
                    .map(|t| text_width(t, LABEL_SIZE))
                    .fold(0.0, f64::max)
                    + 14.0
            }
        };
        h.ceil() as u32
    }
}

fn label_line_height() -> f64 {
    painter().map_or(LABEL_SIZE * 1.25, |p| {
        f64::from(p.line_height(LABEL_SIZE as f32))
    })
}
/// `label` cut to [`MAX_LABEL_CHARS`] characters with an ellipsis.
fn shorten(label: &str) -> String {
    let label = label.trim();
    if label.chars().count() <= MAX_LABEL_CHARS {
        return label.to_string();
    }
    let mut s: String = label.chars().take(MAX_LABEL_CHARS - 3).collect();
    s.push_str("...");
    s
}

/// Greedy word wrap of `text` into lines at most `room` px wide; `None` if one piece alone
/// is wider.
fn wrap(text: &str, room: f64) -> Option<Vec<String>> {
    // Pieces end after a separator; a space separator is dropped at a line break.
    let mut pieces: Vec<&str> = Vec::new();
    let mut start = 0;
    for (i, c) in text.char_indices() {
        if matches!(c, ' ' | '_' | '-' | '/') {
            pieces.push(&text[start..i + c.len_utf8()]);
            start = i + c.len_utf8();
        }
    }
    if start < text.len() {
        pieces.push(&text[start..]);
    }
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for piece in pieces {
        let candidate = format!("{line}{piece}");
        if text_width(candidate.trim_end(), LABEL_SIZE) <= room {
            line = candidate;
            continue;
        }
        if text_width(piece.trim_end(), LABEL_SIZE) > room {
            return None;
        }
        lines.push(line.trim_end().to_string());
        line = piece.to_string();
    }
    if !line.trim().is_empty() || lines.is_empty() {
        lines.push(line.trim_end().to_string());
    }
    Some(lines)
}

/// Legend rows that fit `room` px: per row, the series indices on it.
fn legend_rows(series: &[&str], room: f64) -> Vec<Vec<usize>> {
    let mut rows: Vec<Vec<usize>> = Vec::new();
    let mut used = 0.0;
    for (i, s) in series.iter().enumerate() {
        let w = legend_item_width(s);
        match rows.last_mut() {
            Some(row) if used + w <= room => {
                row.push(i);
                used += w;
            }
            _ => {
                rows.push(vec![i]);
                used = w;
            }
        }
    }
    rows
}

/// A legend entry's width: swatch, gap, name, space before the next entry.
fn legend_item_width(name: &str) -> f64 {
    LEGEND_SIZE + 6.0 + text_width(name, LEGEND_SIZE) + 24.0
}

/// Writes a grouped bar chart: one cluster of bars per group, coloured per series (in order
/// of first appearance, with a legend under the title), each with an error bar from `lo` to
/// `hi`, on a y axis from 0 to 1 (values and intervals outside are clamped to it; an interval
/// given upside down is put right). Group labels go under the axis, wrapped when they do not
/// fit their slot and turned vertical when even wrapped they do not. The picture is 1000 px
/// wide, wider when the groups need it, and about 560 px high, more when labels are turned
/// or the legend needs more rows. The PNG is encoded in memory and written atomically.
/// A group without bars leaves its slot empty; with no bar at all the chart is an error.
pub fn write_bar_chart(
    path: &Path,
    title: &str,
    y_label: &str,
    groups: &[BarGroup],
) -> Result<(), ChartError> {
    let bytes = bar_chart_png(path, title, y_label, groups)?;
    crate::io::write_atomic(path, &bytes).map_err(|e| ChartError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// The chart as PNG bytes (`path` only names the chart in errors).
fn bar_chart_png(
    path: &Path,
    title: &str,
    y_label: &str,
    groups: &[BarGroup],
) -> Result<Vec<u8>, ChartError> {
    if groups.iter().all(|g| g.bars.is_empty()) {
        return Err(ChartError::Empty {
            path: path.to_path_buf(),
        });
    }
    for g in groups {
        for b in &g.bars {
            for (what, value) in [("value", b.value), ("lo", b.lo), ("hi", b.hi)] {
                if !value.is_finite() {
                    return Err(ChartError::NotFinite {
                        path: path.to_path_buf(),
                        group: g.label.clone(),
                        series: b.series.clone(),
                        what,
                        value,
                    });
                }
            }
        }
    }
    let draw_err = |message: String| ChartError::Draw {
        path: path.to_path_buf(),
        message,
    };
    let Some(painter) = painter().filter(|_| font_registered()) else {
        return Err(draw_err("the embedded font could not be loaded".into()));
    };
    let mut series: Vec<&str> = Vec::new();
    for b in groups.iter().flat_map(|g| &g.bars) {
        if !series.contains(&b.series.as_str()) {
            series.push(&b.series);
        }
    }

    let per_group = (series.len() as u32)
        .saturating_mul(BAR_SLOT)
        .saturating_add(CLUSTER_GAP);
    let width = (groups.len() as u32)
        .saturating_mul(per_group)
        .saturating_add(LEFT + RIGHT)
        .clamp(MIN_WIDTH, MAX_WIDTH);
    let plot_width = f64::from(width - LEFT - RIGHT);
    let rows = legend_rows(&series, plot_width);
    let title_height = if title.trim().is_empty() { 0 } else { 38 };
    let top = 14 + title_height + rows.len() as u32 * 24 + 10;
    let labels = Labels::fit(groups, plot_width / groups.len() as f64);
    let label_height = labels.height();
    let height = top + PLOT_HEIGHT + label_height + 10;

    let frame = Frame {
        title,
        y_label,
        groups,
        series: &series,
        rows: &rows,
        labels: &labels,
        width,
        top,
        label_height,
    };
    let mut buf = vec![0u8; width as usize * height as usize * 3];
    let texts = {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        let texts = frame.draw(&root).map_err(|e| draw_err(e.to_string()))?;
        root.present().map_err(|e| draw_err(e.to_string()))?;
        texts
    };
    let mut img = RgbImage::from_raw(width, height, buf)
        .ok_or_else(|| draw_err("the pixel buffer has the wrong size".into()))?;
    for t in &texts {
        painter.draw(
            &mut img,
            &t.text,
            t.size as f32,
            INK,
            [t.at.0 as f32, t.at.1 as f32],
            t.h,
            t.v,
            t.turn,
        );
    }
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(|e| ChartError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    Ok(bytes)
}

/// Everything laid out, ready to draw.
struct Frame<'a> {
    title: &'a str,
    y_label: &'a str,
    groups: &'a [BarGroup],
    series: &'a [&'a str],
    rows: &'a [Vec<usize>],
    labels: &'a Labels,
    width: u32,
    top: u32,
    label_height: u32,
}

/// A line of text to paint once plotters is done, where plotters' layout put it.
struct TextItem {
    text: String,
    size: f64,
    at: (f64, f64),
    h: f32,
    v: VAlign,
    turn: Turn,
}

type DrawResult<T> = Result<T, Box<dyn std::error::Error>>;

impl Frame<'_> {
    /// Draws all but the text with plotters, and says where the text goes.
    fn draw(&self, root: &DrawingArea<BitMapBackend<'_>, Shift>) -> DrawResult<Vec<TextItem>> {
        let mut texts = Vec::new();
        let mut text = |text: &str, size, at: (f64, f64), h, v, turn| {
            texts.push(TextItem {
                text: text.to_string(),
                size,
                at,
                h,
                v,
                turn,
            })
        };
        root.fill(&WHITE)?;
        let ink = RGBColor(INK[0], INK[1], INK[2]);
        let mut y = 14.0;
        if !self.title.trim().is_empty() {
            let at = (f64::from(self.width) / 2.0, y);
            text(self.title, TITLE_SIZE, at, 0.5, VAlign::Top, Turn::Upright);
            y += 38.0;
        }
        for row in self.rows {
            let row_width: f64 = row
                .iter()
                .map(|&i| legend_item_width(self.series[i]))
                .sum::<f64>()
                - 24.0;
            let mut x = (f64::from(self.width) - row_width) / 2.0;
            for &i in row {
                let swatch = LEGEND_SIZE - 2.0;
                let (sx, sy) = (x, y + 3.0);
                root.draw(&Rectangle::new(
                    [
                        (sx as i32, sy as i32),
                        ((sx + swatch) as i32, (sy + swatch) as i32),
                    ],
                    PALETTE[i % PALETTE.len()].filled(),
                ))?;
                let at = (sx + swatch + 6.0, sy + swatch / 2.0);
                text(
                    self.series[i],
                    LEGEND_SIZE,
                    at,
                    0.0,
                    VAlign::Middle,
                    Turn::Upright,
                );
                x += legend_item_width(self.series[i]);
            }
            y += 24.0;
        }

        let n = self.groups.len();
        let mut chart = ChartBuilder::on(root)
            .margin_top(self.top)
            .margin_right(RIGHT)
            .margin_bottom(10)
            .y_label_area_size(LEFT)
            .x_label_area_size(self.label_height)
            .build_cartesian_2d(0f64..n as f64, 0f64..1f64)?;
        // Ticks and grid lines at 0, 0.2, ..., 1; their labels are painted below.
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .y_labels(6)
            .y_label_formatter(&|_| String::new())
            .label_style(font(AXIS_SIZE))
            .axis_style(ink)
            .bold_line_style(RGBColor(225, 225, 225))
            .light_line_style(TRANSPARENT)
            .draw()?;
        let px = |x: f64, y: f64| {
            let (u, v) = chart.backend_coord(&(x, y));
            (f64::from(u), f64::from(v))
        };
        for k in 0..=5 {
            let v = f64::from(k) / 5.0;
            let (x, y) = px(0.0, v);
            let label = format!("{v:.1}");
            text(
                &label,
                AXIS_SIZE,
                (x - 9.0, y),
                1.0,
                VAlign::Middle,
                Turn::Upright,
            );
        }
        let (_, bottom) = px(0.0, 0.0);
        let (_, top) = px(0.0, 1.0);
        let at = (8.0, (top + bottom) / 2.0);
        text(
            self.y_label,
            AXIS_SIZE + 1.0,
            at,
            0.5,
            VAlign::Top,
            Turn::Left,
        );

        let below = bottom + 8.0;
        for g in 0..n {
            let (cx, _) = px(g as f64 + 0.5, 0.0);
            match self.labels {
                Labels::Lines(lines) => {
                    for (i, line) in lines[g].iter().enumerate() {
                        let at = (cx, below + i as f64 * label_line_height());
                        text(line, LABEL_SIZE, at, 0.5, VAlign::Top, Turn::Upright);
                    }
                }
                // Ending at the axis, the way plotting tools turn long tick labels.
                Labels::Turned(labels) => {
                    let at = (cx, below);
                    text(&labels[g], LABEL_SIZE, at, 1.0, VAlign::Middle, Turn::Left);
                }
            }
        }
        // Each cluster spans the middle of its group's slot (80% at most), one sub-slot per
        // series.
        let slot_px = px(1.0, 0.0).0 - px(0.0, 0.0).0;
        let cluster = (self.series.len() as f64 * MAX_BAR / slot_px).min(0.8);
        let sub = cluster / self.series.len() as f64;
        let mut rects = Vec::new();
        let mut whiskers = Vec::new();
        for (g, group) in self.groups.iter().enumerate() {
            for (s, name) in self.series.iter().enumerate() {
                let Some(bar) = group.bars.iter().find(|b| b.series == *name) else {
                    continue;
                };
                let x0 = g as f64 + 0.5 - cluster / 2.0 + s as f64 * sub;
                let (l, r) = (x0 + sub * 0.08, x0 + sub * 0.92);
                let value = bar.value.clamp(0.0, 1.0);
                rects.push(Rectangle::new(
                    [(l, 0.0), (r, value)],
                    PALETTE[s % PALETTE.len()].filled(),
                ));
                let (lo, hi) = (
                    bar.lo.min(bar.hi).clamp(0.0, 1.0),
                    bar.lo.max(bar.hi).clamp(0.0, 1.0),
                );
                let (c, cap) = ((l + r) / 2.0, (r - l) * 0.25);
                whiskers.push(vec![(c, lo), (c, hi)]);
                whiskers.push(vec![(c - cap, lo), (c + cap, lo)]);
                whiskers.push(vec![(c - cap, hi), (c + cap, hi)]);
            }
        }
        chart.draw_series(rects)?;
        let whisker_style = ink.stroke_width(2);
        chart.draw_series(
            whiskers
                .into_iter()
                .map(|points| PathElement::new(points, whisker_style)),
        )?;

        Ok(texts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bar(series: &str, value: f64) -> Bar {
        Bar {
            series: series.into(),
            value,
            lo: (value - 0.1).max(0.0),
            hi: (value + 0.1).min(1.0),
        }
    }

    fn groups() -> Vec<BarGroup> {
        vec![
            BarGroup {
                label: "mug handle".into(),
                bars: vec![bar("affordance / oracle", 0.8), bar("random", 0.3)],
            },
            BarGroup {
                label: "knife".into(),
                bars: vec![bar("affordance / oracle", 0.6), bar("random", 0.1)],
            },
            BarGroup {
                label: "bottle".into(),
                bars: vec![bar("random", 0.5)],
            },
        ]
    }

    fn decode(bytes: &[u8]) -> image::RgbImage {
        image::load_from_memory(bytes).unwrap().to_rgb8()
    }

    fn count(img: &image::RgbImage, c: RGBColor) -> usize {
        img.pixels().filter(|p| p.0 == [c.0, c.1, c.2]).count()
    }

    #[test]
    fn the_chart_has_the_expected_size_and_is_the_same_every_time() {
        let dir = std::env::temp_dir().join(format!("graspbed-chart-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (a, b) = (dir.join("a.png"), dir.join("b.png"));
        write_bar_chart(&a, "Success rate", "rate", &groups()).unwrap();
        write_bar_chart(&b, "Success rate", "rate", &groups()).unwrap();
        let bytes = std::fs::read(&a).unwrap();
        assert_eq!(bytes, std::fs::read(&b).unwrap());
        // 1000 wide; 14 + 38 (title) + 24 (one legend row) + 10 above the plot, 430 of plot,
        // one line of labels (the font's 15 px line, 16.x, + 10, rounded up) and 10 below.
        assert_eq!(decode(&bytes).dimensions(), (1000, 86 + 430 + 26 + 10));
        assert!(matches!(
            write_bar_chart(&dir.join("missing/c.png"), "t", "y", &groups()),
            Err(ChartError::Write { .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_taller_bar_covers_more_pixels_of_its_colour() {
        let path = Path::new("unused.png");
        let two = |a: f64, b: f64| {
            let g = vec![BarGroup {
                label: "g".into(),
                bars: vec![bar("a", a), bar("b", b)],
            }];
            decode(&bar_chart_png(path, "t", "y", &g).unwrap())
        };
        let img = two(0.9, 0.2);
        let (a, b) = (count(&img, PALETTE[0]), count(&img, PALETTE[1]));
        assert!(a > 3 * b, "{a} vs {b}");
        let swapped = two(0.2, 0.9);
        assert!(count(&swapped, PALETTE[1]) > 3 * count(&swapped, PALETTE[0]));
        // The bar's height follows its value: 0.9 against 0.45 is about twice the pixels
        // (the legend swatch adds the same few to both).
        let half = two(0.45, 0.2);
        let ratio = a as f64 / count(&half, PALETTE[0]) as f64;
        assert!((ratio - 2.0).abs() < 0.15, "{ratio}");
    }

    #[test]
    fn nothing_to_draw_and_non_finite_values_are_errors() {
        let path = Path::new("out/chart.png");
        let empty = bar_chart_png(path, "t", "y", &[]).unwrap_err();
        assert!(matches!(empty, ChartError::Empty { .. }));
        assert!(empty.to_string().contains("out/chart.png"), "{empty}");
        let no_bars = [BarGroup {
            label: "a".into(),
            bars: vec![],
        }];
        assert!(matches!(
            bar_chart_png(path, "t", "y", &no_bars),
            Err(ChartError::Empty { .. })
        ));
        let mut g = groups();
        g[1].bars[0].hi = f64::NAN;
        let err = bar_chart_png(path, "t", "y", &g).unwrap_err();
        assert!(
            matches!(&err, ChartError::NotFinite { group, what: "hi", .. } if group == "knife"),
            "{err}"
        );
    }

    #[test]
    fn long_labels_wrap_or_turn_and_many_groups_widen_the_chart() {
        let room = 120.0;
        let lines = wrap("clutter_mug_handle_far", room).unwrap();
        assert!(lines.len() > 1, "{lines:?}");
        assert!(lines.iter().all(|l| text_width(l, LABEL_SIZE) <= room));
        assert_eq!(lines.concat(), "clutter_mug_handle_far");
        assert_eq!(wrap("two words", 1000.0).unwrap(), ["two words"]);
        assert!(wrap("unbreakablelongidentifierwithoutseparators", room).is_none());

        let path = Path::new("unused.png");
        let many: Vec<BarGroup> = (0..40)
            .map(|i| BarGroup {
                label: format!("scenario_number_{i}_with_a_rather_long_name_that_keeps_going"),
                bars: vec![bar("a", 0.5), bar("b", 0.4), bar("c", 0.3)],
            })
            .collect();
        let img = decode(&bar_chart_png(path, "t", "y", &many).unwrap());
        assert_eq!(
            img.width(),
            40 * (3 * BAR_SLOT + CLUSTER_GAP) + LEFT + RIGHT
        );
        assert!(
            img.height() > 600,
            "turned labels need room: {}",
            img.height()
        );
        assert!(matches!(Labels::fit(&many, 60.0), Labels::Turned(_)));
        match Labels::fit(&many, 2000.0) {
            Labels::Lines(l) => assert!(l.iter().all(|l| l.len() == 1)),
            Labels::Turned(_) => panic!("a wide slot keeps labels on one line"),
        }
    }
}
