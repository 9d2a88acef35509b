//! The figure model and its rendering: a figure is described independently of any backend ([`Figure`]:
//! panels of series in a grid, legends), then rendered twice by one generic routine, to SVG and to PNG. Long
//! series are reduced to a min/max envelope per pixel column before drawing, so spikes survive and files stay
//! small. Legends are placed in the corner where they cover no data, or above the data (the y range is
//! extended) when every corner is taken; a figure legend goes in a strip below the panels. Every file is
//! written whole or not at all: it is drawn to a hidden temporary sibling, then renamed.

use std::fs;
use std::path::Path;
use std::sync::OnceLock;

use anyhow::{Context, Result, anyhow};
use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::history::{IterationTrace, RunHistory};

/// Width of every figure \[px\] (SVG and PNG alike).
pub(super) const WIDTH: u32 = 1400;
/// The family the embedded font is registered under.
pub(super) const FONT: &str = "sans-serif";
pub(super) const TITLE_PX: u32 = 30;
pub(super) const CAPTION_PX: u32 = 24;
pub(super) const TICK_PX: u32 = 20;
pub(super) const DESC_PX: u32 = 22;
pub(super) const LEGEND_PX: u32 = 20;
/// Width of the legend's sample glyph area, and the legend's inner margin \[px\].
pub(super) const LEGEND_GLYPH: u32 = 50;
pub(super) const LEGEND_MARGIN: u32 = 10;
/// Height of the x label area (tick labels + axis description) \[px\].
pub(super) const X_LABEL_AREA: u32 = 62;
pub(super) const X_LABELS: usize = 11;
pub(super) const Y_LABELS: usize = 8;
/// Buckets of the min/max envelope of the whole-run figure (one per pixel column at most).
pub(super) const WHOLE_RUN_BUCKETS: usize = 2000;
/// Tolerance of the polyline simplification \[px\].
pub(super) const SIMPLIFY_PX: f64 = 0.3;

/// Black, for the references.
pub(super) const REFERENCE: RGBColor = RGBColor(0, 0, 0);
/// Distinguishable colours for curves (Tableau 10, then two darker extras).
pub(super) const PALETTE: [RGBColor; 12] = [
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
    RGBColor(20, 30, 120),
    RGBColor(120, 70, 0),
];
/// The iteration gradient, early (light) to late (dark).
pub(super) const GRADIENT: [RGBColor; 4] =
    [RGBColor(253, 200, 110), RGBColor(243, 120, 50), RGBColor(200, 30, 60), RGBColor(80, 10, 90)];

/// A legend sample of a line with markers at `at`: `g` px of line (dashed or not) with the series' marker
/// (circle or cross) in the middle. A macro, so that each call site infers the backend of the element.
macro_rules! line_marker_glyph {
    ($at:expr, $g:expr, $color:expr, $marker:expr, $mark:expr, $dashed:expr) => {{
        let (g, color, marker, mark, dashed): (i32, RGBColor, u32, Mark, bool) = ($g, $color, $marker, $mark, $dashed);
        let st = color.stroke_width(2);
        let d = g / 5;
        // Solid: three segments that join up; dashed: three apart.
        let (a, b) = if dashed { (d, 2 * d) } else { (2 * d, 2 * d) };
        let (c, e) = if dashed { (3 * d, 4 * d) } else { (4 * d, 4 * d) };
        let (circle, cross) = match mark {
            Mark::Circle => (color.filled(), color.mix(0.0).stroke_width(1)),
            Mark::Cross => (color.mix(0.0).filled(), color.stroke_width(3)),
        };
        EmptyElement::at($at)
            + PathElement::new(vec![(0, 0), (a, 0)], st)
            + PathElement::new(vec![(b, 0), (c, 0)], st)
            + PathElement::new(vec![(e, 0), (g, 0)], st)
            + Circle::new((g / 2, 0), marker.max(3), circle)
            + Cross::new((g / 2, 0), marker.max(4), cross)
    }};
}

// ---------------------------------------------------------------------------------------------------------
// Figure description

/// How a legend entry is drawn.
#[derive(Debug, Clone, Copy)]
pub(super) enum Glyph {
    Line {
        color: RGBColor,
        width: u32,
        dashed: bool,
    },
    LineMarker {
        color: RGBColor,
        marker: u32,
        mark: Mark,
        dashed: bool,
    },
    /// A filled circle alone (a scatter series).
    Marker {
        color: RGBColor,
        marker: u32,
        alpha: f64,
    },
    Cross(RGBColor),
    /// A filled box (a histogram).
    Bar {
        color: RGBColor,
        alpha: f64,
    },
    /// Text only.
    Text,
}

/// The shape of a series' point markers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Mark {
    Circle,
    Cross,
}

/// One drawn series.
#[derive(Debug, Clone)]
pub(super) struct Series {
    pub(super) points: Vec<(f64, f64)>,
    pub(super) color: RGBColor,
    /// Line width \[px\]; 0 for no line (markers only).
    pub(super) width: u32,
    pub(super) dashed: bool,
    /// Size of a marker at every point (circle radius, cross half-size) \[px\]; 0 for none.
    pub(super) marker: u32,
    pub(super) mark: Mark,
    /// Opacity of filled markers and fills.
    pub(super) alpha: f64,
    /// The points are a closed outline, filled (at `alpha`) and stroked at `width`.
    pub(super) fill: bool,
    /// A cross at the last point.
    pub(super) end_cross: bool,
}

impl Series {
    pub(super) fn line(points: Vec<(f64, f64)>, color: RGBColor, width: u32) -> Self {
        Self {
            points,
            color,
            width,
            dashed: false,
            marker: 0,
            mark: Mark::Circle,
            alpha: 1.0,
            fill: false,
            end_cross: false,
        }
    }

    pub(super) fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }

    /// Markers only, no line.
    pub(super) fn scatter(points: Vec<(f64, f64)>, color: RGBColor, mark: Mark, marker: u32, alpha: f64) -> Self {
        Self { marker, mark, alpha, ..Self::line(points, color, 0) }
    }

    /// A histogram bar over `[x0, x1]` from 0 to `height`.
    pub(super) fn bar(x0: f64, x1: f64, height: f64, color: RGBColor, alpha: f64) -> Self {
        let outline = vec![(x0, 0.0), (x0, height), (x1, height), (x1, 0.0), (x0, 0.0)];
        Self { alpha, fill: true, ..Self::line(outline, color, 1) }
    }
}

/// One chart of a figure.
#[derive(Debug, Clone)]
pub(super) struct Panel {
    /// Title above the chart; empty for none.
    pub(super) caption: String,
    pub(super) x_desc: String,
    pub(super) y_desc: String,
    pub(super) log_x: bool,
    pub(super) log_y: bool,
    /// Integer tick labels on x.
    pub(super) iteration_axis: bool,
    /// Integer tick labels on y (counts).
    pub(super) integer_y: bool,
    /// The x range, in axis units (log10 of the value on a log axis); from the data if `None`.
    pub(super) x_range: Option<(f64, f64)>,
    /// The y range, in axis units (log10 of the value on a log axis); from the data if `None`.
    pub(super) y_range: Option<(f64, f64)>,
    /// No y tick labels above this (in axis units), e.g. over a band of out-of-range markers.
    pub(super) y_label_max: Option<f64>,
    pub(super) series: Vec<Series>,
    /// Legend entries, in order; no legend if empty.
    pub(super) legend: Vec<(String, Glyph)>,
}

impl Panel {
    /// An empty panel against "t \[s\]".
    pub(super) fn time() -> Self {
        Self {
            caption: String::new(),
            x_desc: "t [s]".to_string(),
            y_desc: String::new(),
            log_x: false,
            log_y: false,
            iteration_axis: false,
            integer_y: false,
            x_range: None,
            y_range: None,
            y_label_max: None,
            series: Vec::new(),
            legend: Vec::new(),
        }
    }
}

/// Panels in a grid (filled row by row) under a title.
#[derive(Debug, Clone)]
pub(super) struct Figure {
    pub(super) title: String,
    /// Panels per row: 1 stacks them.
    pub(super) columns: usize,
    /// One y range for all panels (the union of theirs).
    pub(super) share_y: bool,
    /// Height \[px\]; the width is [`WIDTH`].
    pub(super) height: u32,
    pub(super) panels: Vec<Panel>,
    /// A legend for the whole figure, in a strip below the panels (outside them); none if empty.
    pub(super) legend: Vec<(String, Glyph)>,
}

/// The panel of one signal of every iteration (gradient colours, early light to late dark), with an
/// optional reference drawn on top as a thick dashed black line.
pub(super) fn iteration_panel(
    h: &RunHistory,
    caption: &str,
    y_desc: &str,
    signal: &dyn Fn(&IterationTrace) -> &Vec<f64>,
    reference: Option<(&str, &Vec<f64>)>,
) -> Panel {
    let n = h.iterations.len();
    let mut series = Vec::with_capacity(n + 1);
    let mut legend = Vec::new();
    let label = |k: usize| h.iterations[k].metrics.map_or(k, |m| m.iteration);
    let mut x_range = time_range(&h.reference.t_s);
    for (k, tr) in h.iterations.iter().enumerate() {
        let color = gradient(if n > 1 { k as f64 / (n - 1) as f64 } else { 1.0 });
        series.push(Series::line(points(&tr.t_s, signal(tr)), color, 2));
        if x_range.is_none() {
            x_range = time_range(&tr.t_s);
        }
    }
    if let Some((name, y)) = reference {
        legend.push((name.to_string(), Glyph::Line { color: REFERENCE, width: 3, dashed: true }));
        series.push(Series::line(points(&h.reference.t_s, y), REFERENCE, 3).dashed());
    }
    // The colour key of the gradient: a swatch per step, first to last iteration.
    let steps = n.min(6);
    for j in 0..steps {
        let k = if steps > 1 { j * (n - 1) / (steps - 1) } else { n - 1 };
        let f = if n > 1 { k as f64 / (n - 1) as f64 } else { 1.0 };
        legend.push((format!("iteration {}", label(k)), Glyph::Bar { color: gradient(f), alpha: 1.0 }));
    }
    Panel { caption: caption.to_string(), y_desc: y_desc.to_string(), x_range, series, legend, ..Panel::time() }
}

/// The colour of fraction `f` (0 = first iteration, 1 = last) of the iteration gradient.
pub(super) fn gradient(f: f64) -> RGBColor {
    let f = if f.is_finite() { f.clamp(0.0, 1.0) } else { 1.0 };
    let x = f * (GRADIENT.len() - 1) as f64;
    let i = (x.floor() as usize).min(GRADIENT.len() - 2);
    let u = x - i as f64;
    let (a, b) = (GRADIENT[i], GRADIENT[i + 1]);
    let mix = |p: u8, q: u8| (f64::from(p) + (f64::from(q) - f64::from(p)) * u).round().clamp(0.0, 255.0) as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The finite `(t, y)` pairs.
pub(super) fn points(t: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    t.iter().zip(y).map(|(&t, &y)| (t, y)).filter(|(t, y)| t.is_finite() && y.is_finite()).collect()
}

/// The min/max envelope of `pts` over `buckets` equal index buckets: the minimum and the maximum of every
/// bucket, in time order (so single-sample spikes survive). Short series are returned as they are.
pub(super) fn envelope(pts: &[(f64, f64)], buckets: usize) -> Vec<(f64, f64)> {
    let n = pts.len();
    if buckets == 0 || n <= 2 * buckets {
        return pts.to_vec();
    }
    let mut out = Vec::with_capacity(2 * buckets + 1);
    for b in 0..buckets {
        let (lo, hi) = (b * n / buckets, (b + 1) * n / buckets);
        if lo >= hi {
            continue;
        }
        let (mut imin, mut imax) = (lo, lo);
        for i in lo..hi {
            if pts[i].1 < pts[imin].1 {
                imin = i;
            }
            if pts[i].1 > pts[imax].1 {
                imax = i;
            }
        }
        let (a, b) = if imin <= imax { (imin, imax) } else { (imax, imin) };
        out.push(pts[a]);
        if b != a {
            out.push(pts[b]);
        }
    }
    out
}

/// First and last finite times, if they differ.
pub(super) fn time_range(t: &[f64]) -> Option<(f64, f64)> {
    let first = t.iter().copied().find(|v| v.is_finite())?;
    let last = t.iter().rev().copied().find(|v| v.is_finite())?;
    (last > first).then_some((first, last))
}

/// The period T \[s\] of the reference (0 if unknown).
pub(super) fn period(h: &RunHistory) -> f64 {
    time_range(&h.reference.t_s).map_or(0.0, |(a, b)| b - a)
}

pub(super) fn plural(n: usize, what: &str) -> String {
    if n == 1 { format!("1 {what}") } else { format!("{n} {what}s") }
}

/// A short, exact-looking number: `2`, `0.5`, `1.25e-3`.
pub(super) fn fmt_short(v: f64) -> String {
    if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e5) {
        format!("{v:e}")
    } else {
        format!("{}", (v * 1e9).round() / 1e9)
    }
}

// ---------------------------------------------------------------------------------------------------------
// Files

/// Registers the embedded DejaVu Sans as "sans-serif" (once per process).
pub(super) fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, include_bytes!("../../assets/DejaVuSans.ttf")).is_ok()
    });
    if ok { Ok(()) } else { Err(anyhow!("the embedded font assets/DejaVuSans.ttf cannot be loaded")) }
}

/// A drawing error as an `anyhow::Error`.
pub(super) fn de<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("drawing failed: {e}")
}

/// Renders `fig` to `<dir>/<name>.svg` and `<dir>/<name>.png`, each via a temporary sibling file
/// ([`super::write_via_temp`]).
pub(super) fn save(dir: &Path, name: &str, fig: &Figure) -> Result<()> {
    ensure_font()?;
    fs::create_dir_all(dir).with_context(|| format!("cannot create the figure folder {}", dir.display()))?;
    let size = (WIDTH, fig.height);

    let svg_path = dir.join(format!("{name}.svg"));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        render(&root, fig, Target::SVG).and_then(|()| root.present().map_err(de))
    }
    .with_context(|| format!("cannot draw {}", svg_path.display()))?;
    super::write_via_temp(&svg_path, "", |tmp| fs::write(tmp, svg.as_bytes()).map_err(anyhow::Error::from))?;

    // BitMapBackend picks the image format from the extension: the temporary name ends in ".png".
    let png_path = dir.join(format!("{name}.png"));
    super::write_via_temp(&png_path, ".png", |tmp| {
        let root = BitMapBackend::new(tmp, size).into_drawing_area();
        render(&root, fig, Target::PNG).and_then(|()| root.present().map_err(de))
    })
}

// ---------------------------------------------------------------------------------------------------------
// Rendering (shared by the SVG and PNG backends)

/// What differs between the backends.
#[derive(Debug, Clone, Copy)]
pub(super) struct Target {
    /// Moves the legend's sample glyphs vertically \[px\], to centre them on their text: plotters puts a
    /// top-anchored text's baseline 0.76 em below its anchor in SVG, but only 0.5 em below in bitmaps.
    pub(super) legend_dy: i32,
    /// Draw thick polylines segment by segment. The bitmap backend fills a thick polyline as one polygon
    /// with an even-odd rule, so where the line overlaps itself (a one-sample spike, a dense envelope)
    /// the overlap cancels out and the line vanishes; separate segments do not. SVG strokes are fine.
    pub(super) split_paths: bool,
}

impl Target {
    const SVG: Target = Target { legend_dy: 0, split_paths: false };
    const PNG: Target = Target { legend_dy: -4, split_paths: true };
}

pub(super) fn render<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &Figure, target: Target) -> Result<()> {
    root.fill(&WHITE).map_err(de)?;
    let body = root.margin(10, 0, 0, 0).titled(&fig.title, (FONT, TITLE_PX)).map_err(de)?;
    let body = if fig.legend.is_empty() {
        body
    } else {
        let rows = legend_rows(&fig.legend)?;
        let strip_h = rows.len() as u32 * (LEGEND_PX * 3 / 2) + 2 * LEGEND_MARGIN;
        let (panels, strip) = body.split_vertically(body.dim_in_pixel().1.saturating_sub(strip_h));
        draw_figure_legend(&strip, &rows, target)?;
        panels
    };
    let y_area = y_label_area(fig)?;
    let columns = fig.columns.clamp(1, fig.panels.len().max(1));
    let areas = body.split_evenly((fig.panels.len().div_ceil(columns).max(1), columns));
    let mut laid_out = Vec::with_capacity(fig.panels.len());
    for (area, panel) in areas.iter().zip(&fig.panels) {
        let inner = if panel.caption.is_empty() {
            area.clone()
        } else {
            area.titled(&panel.caption, (FONT, CAPTION_PX)).map_err(de)?
        };
        let layout = layout_panel(&inner, panel, y_area)?;
        laid_out.push((inner, panel, layout));
    }
    if fig.share_y {
        let t0 = laid_out.iter().map(|l| l.2.frame.t0).fold(f64::INFINITY, f64::min);
        let t1 = laid_out.iter().map(|l| l.2.frame.t1).fold(f64::NEG_INFINITY, f64::max);
        for (_, _, layout) in &mut laid_out {
            (layout.frame.t0, layout.frame.t1) = (t0, t1);
        }
    }
    for (inner, panel, layout) in laid_out {
        draw_panel(&inner, panel, y_area, layout, target)?;
    }
    Ok(())
}

/// The figure legend's entries in rows that fit the width, each entry with its x offset \[px\].
pub(super) fn legend_rows(entries: &[(String, Glyph)]) -> Result<Vec<Vec<(i32, String, Glyph)>>> {
    let font = (FONT, LEGEND_PX).into_font();
    let mut rows: Vec<Vec<(i32, String, Glyph)>> = vec![Vec::new()];
    let mut x = LEGEND_MARGIN as i32 * 4;
    for (label, glyph) in entries {
        let w = (LEGEND_GLYPH + font.box_size(label).map_err(de)?.0 + 3 * LEGEND_MARGIN) as i32;
        if x + w > WIDTH as i32 - 40 && !rows.last().is_some_and(Vec::is_empty) {
            rows.push(Vec::new());
            x = LEGEND_MARGIN as i32 * 4;
        }
        rows.last_mut().expect("a row").push((x, label.clone(), *glyph));
        x += w;
    }
    Ok(rows)
}

/// Draws the figure legend in `strip`, row by row.
pub(super) fn draw_figure_legend<DB: DrawingBackend>(
    strip: &DrawingArea<DB, Shift>,
    rows: &[Vec<(i32, String, Glyph)>],
    target: Target,
) -> Result<()> {
    let g = LEGEND_GLYPH as i32 - 12;
    let row_h = (LEGEND_PX * 3 / 2) as i32;
    for (r, row) in rows.iter().enumerate() {
        let y = LEGEND_MARGIN as i32 + r as i32 * row_h + row_h / 2;
        for (x, label, glyph) in row {
            match *glyph {
                Glyph::LineMarker { color, marker, mark, dashed } => {
                    strip.draw(&line_marker_glyph!((*x, y), g, color, marker, mark, dashed)).map_err(de)?;
                }
                Glyph::Cross(color) => {
                    strip.draw(&Cross::new((*x + g / 2, y), 8, color.stroke_width(3))).map_err(de)?;
                }
                Glyph::Line { color, width, .. } => {
                    strip.draw(&PathElement::new(vec![(*x, y), (*x + g, y)], color.stroke_width(width))).map_err(de)?;
                }
                Glyph::Marker { color, marker, alpha } => {
                    strip.draw(&Circle::new((*x + g / 2, y), marker.max(3), color.mix(alpha).filled())).map_err(de)?;
                }
                Glyph::Bar { color, alpha } => {
                    strip
                        .draw(&Rectangle::new([(*x + 4, y - 8), (*x + g - 4, y + 8)], color.mix(alpha).filled()))
                        .map_err(de)?;
                }
                Glyph::Text => {}
            }
            let text_y = y - (LEGEND_PX as i32) / 2 - target.legend_dy;
            strip
                .draw(&Text::new(label.clone(), (*x + LEGEND_GLYPH as i32, text_y), (FONT, LEGEND_PX).into_font()))
                .map_err(de)?;
        }
    }
    Ok(())
}

/// The width of the y label area, common to all panels so their plots line up: the widest tick label
/// (plus one character of slack) and the rotated axis description.
pub(super) fn y_label_area(fig: &Figure) -> Result<u32> {
    let font = (FONT, TICK_PX).into_font();
    let mut widest = 0;
    for p in &fig.panels {
        let (t0, t1) = y_bounds(p);
        let labels: Vec<String> = if p.log_y {
            log_ticks(t0, t1).into_iter().map(fmt_log).collect()
        } else if p.integer_y {
            LinearTicks::new(t0, t1, Y_LABELS).values.into_iter().map(fmt_iteration).collect()
        } else {
            let ticks = LinearTicks::new(t0, t1, Y_LABELS);
            ticks.values.iter().map(|&v| ticks.format(v)).collect()
        };
        for l in labels {
            widest = widest.max(font.box_size(&l).map_err(de)?.0);
        }
    }
    let slack = font.box_size("0").map_err(de)?.0;
    Ok(widest + slack + DESC_PX + 24)
}

/// Maps data to plotting-area pixels (in "axis units": the value, or its log10 on a log axis; `x0`, `x1`
/// in x's, `t0`, `t1` in y's).
#[derive(Debug, Clone, Copy)]
pub(super) struct Frame {
    pub(super) x0: f64,
    pub(super) x1: f64,
    pub(super) t0: f64,
    pub(super) t1: f64,
    pub(super) w: f64,
    pub(super) h: f64,
    /// Log y.
    pub(super) log: bool,
    pub(super) log_x: bool,
}

impl Frame {
    pub(super) fn t(&self, y: f64) -> Option<f64> {
        if self.log { (y > 0.0).then(|| y.log10()) } else { Some(y) }
    }

    pub(super) fn s(&self, x: f64) -> Option<f64> {
        if self.log_x { (x > 0.0).then(|| x.log10()) } else { Some(x) }
    }

    pub(super) fn px(&self, (x, y): (f64, f64)) -> Option<(f64, f64)> {
        let (s, t) = (self.s(x)?, self.t(y)?);
        Some(((s - self.x0) / (self.x1 - self.x0) * self.w, (1.0 - (t - self.t0) / (self.t1 - self.t0)) * self.h))
    }

    /// The point if it can be drawn (finite, positive on a log axis), moved to at most 10^4 plot sizes
    /// outside the plot: the backends map to `i32` pixels, which far-away points overflow.
    pub(super) fn clamp(&self, q: (f64, f64)) -> Option<(f64, f64)> {
        let (s, t) = (self.s(q.0)?, self.t(q.1)?);
        if !(s.is_finite() && t.is_finite()) {
            return None;
        }
        let limit = |v: f64, log: bool, a: f64, b: f64, orig: f64| {
            let d = 1e4 * (b - a).abs();
            let (lo, hi) = (a.min(b) - d, a.max(b) + d);
            let c = v.clamp(lo, hi);
            if (lo..=hi).contains(&v) {
                orig
            } else if log {
                10f64.powf(c)
            } else {
                c
            }
        };
        Some((limit(s, self.log_x, self.x0, self.x1, q.0), limit(t, self.log, self.t0, self.t1, q.1)))
    }
}

/// A panel's chart builder on its area (below its caption).
pub(super) fn chart_builder<'a, 'b, DB: DrawingBackend>(
    inner: &'a DrawingArea<DB, Shift>,
    p: &Panel,
    y_area: u32,
) -> ChartBuilder<'a, 'b, DB> {
    let mut builder = ChartBuilder::on(inner);
    builder
        .margin_left(8)
        .margin_right(36)
        .margin_top(if p.caption.is_empty() { 16 } else { 4 })
        .margin_bottom(6)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(y_area);
    builder
}

/// Where a panel's data go: its frame, what is drawn of every series, and the legend's position.
pub(super) struct Layout {
    pub(super) frame: Frame,
    pub(super) drawn: Vec<Vec<(f64, f64)>>,
    pub(super) legend: Option<Corner>,
}

pub(super) fn layout_panel<DB: DrawingBackend>(
    inner: &DrawingArea<DB, Shift>,
    p: &Panel,
    y_area: u32,
) -> Result<Layout> {
    let mut builder = chart_builder(inner, p, y_area);
    let (w, h) = builder.build_cartesian_2d(0f64..1f64, 0f64..1f64).map_err(de)?.plotting_area().dim_in_pixel();
    let (x0, x1) = x_bounds(p);
    let (t0, t1) = y_bounds(p);
    let mut frame =
        Frame { x0, x1, t0, t1, w: f64::from(w.max(1)), h: f64::from(h.max(1)), log: p.log_y, log_x: p.log_x };

    // What is drawn: the drawable points; the lines reduced to a min/max envelope per pixel column.
    let drawn: Vec<Vec<(f64, f64)>> = p
        .series
        .iter()
        .map(|s| {
            let pts: Vec<(f64, f64)> = s.points.iter().filter_map(|&q| frame.clamp(q)).collect();
            if s.width == 0 || s.fill { pts } else { simplify(&pixel_envelope(&pts, &frame), &frame, SIMPLIFY_PX) }
        })
        .collect();

    let legend = if p.legend.is_empty() { None } else { Some(place_legend(p, &drawn, &mut frame)?) };
    Ok(Layout { frame, drawn, legend })
}

pub(super) fn draw_panel<DB: DrawingBackend>(
    inner: &DrawingArea<DB, Shift>,
    p: &Panel,
    y_area: u32,
    layout: Layout,
    target: Target,
) -> Result<()> {
    let Layout { mut frame, drawn, legend } = layout;
    let mut builder = chart_builder(inner, p, y_area);
    if frame.log {
        (frame.t0, frame.t1) = log_axis(frame.t0, frame.t1);
    }
    if frame.log_x {
        (frame.x0, frame.x1) = log_axis(frame.x0, frame.x1);
    }

    let x_ticks = LinearTicks::new(frame.x0, frame.x1, X_LABELS);
    let (log_x, iteration_axis) = (p.log_x, p.iteration_axis);
    let xf = move |v: &f64| {
        if log_x {
            fmt_log(*v)
        } else if iteration_axis {
            fmt_iteration(*v)
        } else {
            x_ticks.format(*v)
        }
    };
    let y_ticks = LinearTicks::new(frame.t0, frame.t1, Y_LABELS);
    let (log_y, integer_y, label_max) = (p.log_y, p.integer_y, p.y_label_max);
    let yf = move |v: &f64| {
        let t = if log_y { v.log10() } else { *v };
        if label_max.is_some_and(|m| t > m + 1e-9) {
            String::new()
        } else if log_y {
            fmt_log(*v)
        } else if integer_y {
            fmt_iteration(*v)
        } else {
            y_ticks.format(*v)
        }
    };
    let (xs, ys) = (frame.x0..frame.x1, frame.t0..frame.t1);
    let pow = |r: std::ops::Range<f64>| (10f64.powf(r.start)..10f64.powf(r.end)).log_scale();
    match (p.log_x, p.log_y) {
        (false, false) => {
            let mut chart = builder.build_cartesian_2d(xs, ys).map_err(de)?;
            draw_body(&mut chart, p, &frame, &drawn, &xf, &yf, legend, target)
        }
        (false, true) => {
            let mut chart = builder.build_cartesian_2d(xs, pow(ys)).map_err(de)?;
            draw_body(&mut chart, p, &frame, &drawn, &xf, &yf, legend, target)
        }
        (true, false) => {
            let mut chart = builder.build_cartesian_2d(pow(xs), ys).map_err(de)?;
            draw_body(&mut chart, p, &frame, &drawn, &xf, &yf, legend, target)
        }
        (true, true) => {
            let mut chart = builder.build_cartesian_2d(pow(xs), pow(ys)).map_err(de)?;
            draw_body(&mut chart, p, &frame, &drawn, &xf, &yf, legend, target)
        }
    }
}

#[allow(clippy::too_many_arguments)]
pub(super) fn draw_body<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    p: &Panel,
    frame: &Frame,
    drawn: &[Vec<(f64, f64)>],
    xf: &dyn Fn(&f64) -> String,
    yf: &dyn Fn(&f64) -> String,
    legend: Option<Corner>,
    target: Target,
) -> Result<()>
where
    DB: DrawingBackend + 'a,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    // On an integer axis, no more labels than integers (so no unlabelled ticks between them). On a log
    // axis, few enough that only powers of ten are labelled.
    let integers =
        |r: std::ops::Range<f64>, most: usize| ((r.end - r.start).floor().max(0.0) as usize + 1).clamp(2, most);
    let x_labels = if p.iteration_axis {
        integers(chart.x_range(), X_LABELS)
    } else if p.log_x {
        Y_LABELS
    } else {
        X_LABELS
    };
    let y_labels = if p.integer_y { integers(chart.y_range(), Y_LABELS) } else { Y_LABELS };
    chart
        .configure_mesh()
        .x_desc(p.x_desc.as_str())
        .y_desc(p.y_desc.as_str())
        .label_style((FONT, TICK_PX))
        .axis_desc_style((FONT, DESC_PX))
        .x_labels(x_labels)
        .y_labels(y_labels)
        .x_label_formatter(xf)
        .y_label_formatter(yf)
        .bold_line_style(BLACK.mix(0.14))
        .light_line_style(BLACK.mix(0.05))
        .x_max_light_lines(if p.log_x { 10 } else { 4 })
        .y_max_light_lines(if p.log_y { 10 } else { 4 })
        .draw()
        .map_err(de)?;

    // Legend entries first (empty series), so their order is the listed one whatever the drawing order.
    let dy = target.legend_dy;
    for (label, glyph) in &p.legend {
        let anno = chart.draw_series(std::iter::empty::<Circle<(f64, f64), i32>>()).map_err(de)?;
        anno.label(label.as_str());
        let g = LEGEND_GLYPH as i32 - 12;
        match *glyph {
            Glyph::Line { color, width, dashed: false } => {
                anno.legend(move |(x, y)| {
                    PathElement::new(vec![(x, y + dy), (x + g, y + dy)], color.stroke_width(width))
                });
            }
            Glyph::Line { color, width, dashed: true } => {
                let st = color.stroke_width(width);
                let d = g / 5;
                anno.legend(move |(x, y)| {
                    EmptyElement::at((x, y + dy))
                        + PathElement::new(vec![(0, 0), (d, 0)], st)
                        + PathElement::new(vec![(2 * d, 0), (3 * d, 0)], st)
                        + PathElement::new(vec![(4 * d, 0), (g, 0)], st)
                });
            }
            Glyph::LineMarker { color, marker, mark, dashed } => {
                anno.legend(move |(x, y)| line_marker_glyph!((x, y + dy), g, color, marker, mark, dashed));
            }
            Glyph::Marker { color, marker, alpha } => {
                anno.legend(move |(x, y)| {
                    EmptyElement::at((x, y + dy)) + Circle::new((g / 2, 0), marker.max(3), color.mix(alpha).filled())
                });
            }
            Glyph::Cross(color) => {
                anno.legend(move |(x, y)| {
                    EmptyElement::at((x, y + dy)) + Cross::new((g / 2, 0), 8, color.stroke_width(3))
                });
            }
            Glyph::Bar { color, alpha } => {
                anno.legend(move |(x, y)| {
                    EmptyElement::at((x, y + dy))
                        + Rectangle::new([(4, -8), (g - 4, 8)], color.mix(alpha).filled())
                        + Rectangle::new([(4, -8), (g - 4, 8)], color.stroke_width(1))
                });
            }
            Glyph::Text => {
                anno.legend(move |(x, y)| EmptyElement::at((x, y)));
            }
        }
    }

    for (s, pts) in p.series.iter().zip(drawn) {
        let style = s.color.stroke_width(s.width);
        if s.fill {
            if pts.len() > 2 {
                chart
                    .draw_series(std::iter::once(Polygon::new(pts.clone(), s.color.mix(s.alpha).filled())))
                    .map_err(de)?;
                if s.width > 0 {
                    chart.draw_series(std::iter::once(PathElement::new(pts.clone(), style))).map_err(de)?;
                }
            }
        } else if s.width == 0 {
            // Markers only.
        } else if s.dashed {
            chart.draw_series(DashedLineSeries::new(pts.iter().copied(), 14, 9, style)).map_err(de)?;
        } else if target.split_paths && s.width > 1 {
            chart.draw_series(pts.windows(2).map(|w| PathElement::new(vec![w[0], w[1]], style))).map_err(de)?;
        } else if pts.len() > 1 {
            chart.draw_series(LineSeries::new(pts.iter().copied(), style)).map_err(de)?;
        }
        // Markers at every data point (the line may have been simplified).
        let finite = || s.points.iter().filter_map(|&q| frame.clamp(q));
        match s.mark {
            _ if s.marker == 0 => {}
            Mark::Circle => {
                let fill = s.color.mix(s.alpha).filled();
                chart.draw_series(finite().map(|q| Circle::new(q, s.marker, fill))).map_err(de)?;
            }
            Mark::Cross => {
                let stroke = s.color.mix(s.alpha).stroke_width(2);
                chart.draw_series(finite().map(|q| Cross::new(q, s.marker, stroke))).map_err(de)?;
            }
        }
        if s.end_cross
            && let Some(q) = finite().next_back()
        {
            chart.draw_series(std::iter::once(Cross::new(q, 11, s.color.stroke_width(4)))).map_err(de)?;
            chart.draw_series(std::iter::once(Cross::new(q, 9, REFERENCE.stroke_width(2)))).map_err(de)?;
        }
    }

    if let Some(corner) = legend {
        chart
            .configure_series_labels()
            .position(corner.position())
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.5))
            .label_font((FONT, LEGEND_PX))
            .legend_area_size(LEGEND_GLYPH)
            .margin(LEGEND_MARGIN)
            .draw()
            .map_err(de)?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------------------
// Ranges, ticks, decimation, legend placement

/// The x range: the panel's, or the data's (iteration axes padded by half a step).
pub(super) fn x_bounds(p: &Panel) -> (f64, f64) {
    if let Some(r) = p.x_range {
        return r;
    }
    let xs = p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0));
    if p.log_x {
        return bounds(xs.filter(|&x| x > 0.0).map(f64::log10)).map_or((-3.0, 0.0), |(a, b)| log_span(a, b));
    }
    match bounds(xs) {
        None => (0.0, 1.0),
        Some((a, b)) if p.iteration_axis => {
            let pad = if b - a <= 10.0 { 0.5 } else { 0.03 * (b - a) };
            (a - pad, b + pad)
        }
        Some((a, b)) if b > a => (a, b),
        Some((a, _)) => (a - 1.0, a + 1.0),
    }
}

/// The y range in t-space (log10 on a log axis, then snapped to whole decades), with a little padding.
pub(super) fn y_bounds(p: &Panel) -> (f64, f64) {
    if let Some(r) = p.y_range {
        return r;
    }
    let ys = p.series.iter().flat_map(|s| s.points.iter().map(|q| q.1));
    if p.log_y {
        bounds(ys.filter(|&y| y > 0.0).map(f64::log10)).map_or((-3.0, 0.0), |(a, b)| log_span(a, b))
    } else {
        match bounds(ys) {
            None => (-1.0, 1.0),
            // A span below printing precision counts as a constant.
            Some((a, b)) if b - a > 1e-9 * a.abs().max(b.abs()) => {
                let pad = 0.06 * (b - a);
                (a - pad, b + pad)
            }
            Some((a, _)) => {
                let pad = if a == 0.0 { 1.0 } else { 0.1 * a.abs() };
                (a - pad, a + pad)
            }
        }
    }
}

/// A log10 range around `[a, b]` with a little padding, snapped to whole decades when it would otherwise
/// hold fewer than two powers of ten (a hair beyond, so rounding keeps the end labels).
pub(super) fn log_span(a: f64, b: f64) -> (f64, f64) {
    let pad = (0.04 * (b - a)).max(0.05);
    let (lo, hi) = (a - pad, b + pad);
    if hi.floor() - lo.ceil() >= 1.0 { (lo, hi) } else { (lo.floor() - 1e-9, hi.ceil().max(lo.floor() + 1.0) + 1e-9) }
}

/// A log axis range `[lo, hi]` (log10) that plotters can draw: ends within +-300 (normal numbers), at most
/// 300 decades apart (a finite ratio; plotters loops near forever on an infinite one), `lo < hi`.
pub(super) fn log_axis(lo: f64, hi: f64) -> (f64, f64) {
    const LIMIT: f64 = 300.0;
    let hi = if hi.is_nan() { 0.0 } else { hi.clamp(-LIMIT + 1.0, LIMIT) };
    let lo = if lo.is_nan() { hi - 1.0 } else { lo.max(-LIMIT).max(hi - LIMIT) };
    if lo < hi { (lo, hi) } else { (hi - 1.0, hi) }
}

/// Min and max of the finite values, clamped to +-1e100 so that spans and paddings stay finite.
pub(super) fn bounds(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.filter(|v| v.is_finite()).map(|v| v.clamp(-1e100, 1e100)).fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((a, b)) => Some((a.min(v), b.max(v))),
    })
}

/// The powers of ten in `[10^t0, 10^t1]`.
pub(super) fn log_ticks(t0: f64, t1: f64) -> Vec<f64> {
    let (a, b) = (t0.ceil() as i32, t1.floor() as i32);
    (a..=b).map(|e| 10f64.powi(e)).collect()
}

/// The tick values plotters draws on a linear axis, and how to print them alike.
#[derive(Debug, Clone)]
pub(super) struct LinearTicks {
    pub(super) values: Vec<f64>,
    pub(super) step: f64,
    /// Scientific notation (tiny or huge magnitudes) with this many mantissa decimals, else fixed.
    pub(super) scientific: bool,
    pub(super) decimals: usize,
}

impl LinearTicks {
    pub(super) fn new(lo: f64, hi: f64, n: usize) -> Self {
        let values = if lo.is_finite() && hi.is_finite() && hi > lo {
            RangedCoordf64::from(lo..hi).key_points(n)
        } else {
            Vec::new()
        };
        let step = if values.len() >= 2 { (values[1] - values[0]).abs() } else { (hi - lo).abs() };
        let step = if step.is_finite() && step > 0.0 { step } else { 1.0 };
        let mag = lo.abs().max(hi.abs());
        let step_exp = step.log10().floor();
        let scientific = !(1e-3..1e5).contains(&mag);
        let decimals = if scientific {
            (mag.log10().floor() - step_exp).clamp(0.0, 6.0) as usize
        } else {
            (-step_exp).clamp(0.0, 9.0) as usize
        };
        Self { values, step, scientific, decimals }
    }

    pub(super) fn format(&self, v: f64) -> String {
        let v = if v.abs() < 1e-9 * self.step { 0.0 } else { v };
        if v == 0.0 && self.scientific {
            "0".to_string()
        } else if self.scientific {
            format!("{v:.*e}", self.decimals)
        } else {
            format!("{v:.*}", self.decimals)
        }
    }
}

/// `10ⁿ` for a power of ten, else a short scientific form.
pub(super) fn fmt_log(v: f64) -> String {
    if !(v.is_finite() && v > 0.0) {
        return String::new();
    }
    let e = v.log10().round();
    if (v / 10f64.powf(e) - 1.0).abs() < 1e-6 {
        const SUP: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
        let e = e as i64;
        let mut s = String::from("10");
        if e < 0 {
            s.push('⁻');
        }
        for c in e.unsigned_abs().to_string().chars() {
            s.push(c.to_digit(10).map_or(c, |d| SUP[d as usize]));
        }
        s
    } else {
        format!("{v:.0e}")
    }
}

/// An integer tick label ("" between integers).
pub(super) fn fmt_iteration(v: f64) -> String {
    if (v - v.round()).abs() < 1e-6 { format!("{}", v.round() as i64) } else { String::new() }
}

/// The min/max envelope per pixel column, dropping points that land on the pixel just emitted.
pub(super) fn pixel_envelope(pts: &[(f64, f64)], f: &Frame) -> Vec<(f64, f64)> {
    let columns = f.w.round().max(1.0) as usize;
    if pts.len() <= 2 * columns {
        return pts.to_vec();
    }
    let column = |x: f64| f.s(x).map_or(i64::MIN, |s| ((s - f.x0) / (f.x1 - f.x0) * f.w).floor() as i64);
    let pixel = |q: (f64, f64)| f.px(q).map(|(x, y)| (x.round() as i64, y.round() as i64));
    let mut out = Vec::with_capacity(2 * columns + 2);
    let mut last_px = None;
    let mut push = |q: (f64, f64), out: &mut Vec<(f64, f64)>| {
        let p = pixel(q);
        if p != last_px {
            out.push(q);
            last_px = p;
        }
    };
    let mut i = 0;
    while i < pts.len() {
        let c = column(pts[i].0);
        let (mut imin, mut imax, mut j) = (i, i, i);
        while j < pts.len() && column(pts[j].0) == c {
            if pts[j].1 < pts[imin].1 {
                imin = j;
            }
            if pts[j].1 > pts[imax].1 {
                imax = j;
            }
            j += 1;
        }
        let (a, b) = if imin <= imax { (imin, imax) } else { (imax, imin) };
        push(pts[a], &mut out);
        push(pts[b], &mut out);
        i = j;
    }
    if let Some(&q) = pts.last()
        && out.last() != Some(&q)
    {
        out.push(q);
    }
    out
}

/// Drops the points of a polyline that lie within `eps` pixels of the simplified line (Ramer-Douglas-Peucker
/// in pixel space): fewer, longer segments draw smoother thick lines and smaller SVGs, and spikes survive.
pub(super) fn simplify(pts: &[(f64, f64)], f: &Frame, eps: f64) -> Vec<(f64, f64)> {
    let n = pts.len();
    if n < 3 {
        return pts.to_vec();
    }
    let px: Vec<(f64, f64)> = pts.iter().map(|&q| f.px(q).unwrap_or((0.0, 0.0))).collect();
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[n - 1] = true;
    let mut stack = vec![(0, n - 1)];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (mut far, mut dmax) = (a, -1.0);
        for (i, &q) in px.iter().enumerate().take(b).skip(a + 1) {
            let d = segment_distance(q, px[a], px[b]);
            if d > dmax {
                (far, dmax) = (i, d);
            }
        }
        if dmax > eps {
            keep[far] = true;
            stack.push((a, far));
            stack.push((far, b));
        }
    }
    pts.iter().zip(keep).filter(|&(_, k)| k).map(|(&q, _)| q).collect()
}

/// Distance from `q` to segment `a`-`b`.
pub(super) fn segment_distance(q: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let u = if len2 > 0.0 { (((q.0 - a.0) * dx + (q.1 - a.1) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
    (q.0 - a.0 - u * dx).hypot(q.1 - a.1 - u * dy)
}

/// Where a legend sits in the plotting area.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Corner {
    UpperRight,
    UpperLeft,
    LowerRight,
    LowerLeft,
    UpperMiddle,
    LowerMiddle,
}

impl Corner {
    const ALL: [Corner; 6] = [
        Corner::UpperRight,
        Corner::UpperLeft,
        Corner::LowerRight,
        Corner::LowerLeft,
        Corner::UpperMiddle,
        Corner::LowerMiddle,
    ];

    pub(super) fn position(self) -> SeriesLabelPosition {
        match self {
            Corner::UpperRight => SeriesLabelPosition::UpperRight,
            Corner::UpperLeft => SeriesLabelPosition::UpperLeft,
            Corner::LowerRight => SeriesLabelPosition::LowerRight,
            Corner::LowerLeft => SeriesLabelPosition::LowerLeft,
            Corner::UpperMiddle => SeriesLabelPosition::UpperMiddle,
            Corner::LowerMiddle => SeriesLabelPosition::LowerMiddle,
        }
    }

    /// The legend's box `[x0, y0, x1, y1]` in plotting-area pixels (as plotters lays it out).
    pub(super) fn rect(self, (bw, bh): (f64, f64), f: &Frame) -> [f64; 4] {
        let x = match self {
            Corner::UpperLeft | Corner::LowerLeft => 5.0,
            Corner::UpperRight | Corner::LowerRight => f.w - bw - 5.0,
            Corner::UpperMiddle | Corner::LowerMiddle => (f.w - bw) / 2.0,
        };
        let y = match self {
            Corner::UpperLeft | Corner::UpperRight | Corner::UpperMiddle => 5.0,
            _ => f.h - bh - 5.0,
        };
        [x, y, x + bw, y + bh]
    }
}

/// The legend box size \[px\], from the embedded font's metrics (as plotters computes it, plus slack).
pub(super) fn legend_size(entries: &[(String, Glyph)]) -> Result<(f64, f64)> {
    let font = (FONT, LEGEND_PX).into_font();
    let mut widest = 0u32;
    for (label, _) in entries {
        widest = widest.max(font.box_size(label).map_err(de)?.0);
    }
    let lines = entries.len().max(1) as f64;
    let w = f64::from(widest + LEGEND_GLYPH + 2 * LEGEND_MARGIN) + 6.0;
    let h = (lines - 1.0) * f64::from(LEGEND_PX) * 1.25 + f64::from(LEGEND_PX) * 1.3 + f64::from(2 * LEGEND_MARGIN);
    Ok((w, h))
}

/// Picks the legend position that covers the least of the drawn data; if every position covers some,
/// extends the y range upwards so the data stays below an upper-right legend.
pub(super) fn place_legend(p: &Panel, drawn: &[Vec<(f64, f64)>], frame: &mut Frame) -> Result<Corner> {
    let size = legend_size(&p.legend)?;
    let px: Vec<Vec<(f64, f64)>> = drawn.iter().map(|s| s.iter().filter_map(|&q| frame.px(q)).collect()).collect();
    let mut best = (usize::MAX, Corner::UpperRight);
    for corner in Corner::ALL {
        let r = corner.rect(size, frame);
        let r = [r[0] - 4.0, r[1] - 4.0, r[2] + 4.0, r[3] + 4.0];
        let hits: usize = p
            .series
            .iter()
            .zip(&px)
            .map(|(s, pts)| {
                let pad = f64::from(s.marker) + 2.0;
                let r = [r[0] - pad, r[1] - pad, r[2] + pad, r[3] + pad];
                let points = pts.iter().filter(|q| inside(**q, &r)).count();
                let segments =
                    if s.width == 0 { 0 } else { pts.windows(2).filter(|w| segment_hits(w[0], w[1], &r)).count() };
                // A fill covers its bounding box (the histogram's bars are boxes).
                let covered = s.fill
                    && bounds(pts.iter().map(|q| q.0))
                        .zip(bounds(pts.iter().map(|q| q.1)))
                        .is_some_and(|((x0, x1), (y0, y1))| x0 < r[2] && x1 > r[0] && y0 < r[3] && y1 > r[1]);
                points + segments + usize::from(covered)
            })
            .sum();
        if hits < best.0 {
            best = (hits, corner);
        }
        if hits == 0 {
            break;
        }
    }
    if best.0 == 0 {
        return Ok(best.1);
    }
    let need = size.1 + 14.0;
    if need < 0.5 * frame.h {
        frame.t1 = frame.t0 + (frame.t1 - frame.t0) * frame.h / (frame.h - need);
        return Ok(Corner::UpperRight);
    }
    Ok(best.1)
}

pub(super) fn inside((x, y): (f64, f64), r: &[f64; 4]) -> bool {
    x >= r[0] && x <= r[2] && y >= r[1] && y <= r[3]
}

/// Whether segment `a`-`b` crosses rectangle `r` (Liang-Barsky clipping).
pub(super) fn segment_hits(a: (f64, f64), b: (f64, f64), r: &[f64; 4]) -> bool {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [(-dx, a.0 - r[0]), (dx, r[2] - a.0), (-dy, a.1 - r[1]), (dy, r[3] - a.1)] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}
