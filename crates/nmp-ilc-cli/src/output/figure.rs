//! The figure model: a figure is described independently of any backend ([`Figure`]: panels of series in a
//! grid, legends), with the sizes, fonts and colours every figure shares and the helpers the plots build their
//! panels with. Where its data go is [`super::layout`]'s; drawing it to SVG and PNG is [`super::render`]'s.

use plotters::style::RGBColor;

use nmp_ilc_config::history::{IterationTrace, RunHistory};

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
/// optional reference drawn on top as a thick dashed black line. Its key is the figure's
/// ([`iteration_legend`]): the same in every panel.
pub(super) fn iteration_panel(
    h: &RunHistory,
    caption: &str,
    y_desc: &str,
    signal: &dyn Fn(&IterationTrace) -> Vec<f64>,
    reference: Option<Vec<f64>>,
) -> Panel {
    let n = h.iterations.len();
    let mut series = Vec::with_capacity(n + 1);
    let mut x_range = time_range(&h.reference.t_s);
    for (k, tr) in h.iterations.iter().enumerate() {
        let color = gradient(if n > 1 { k as f64 / (n - 1) as f64 } else { 1.0 });
        series.push(Series::line(points(&tr.t_s, &signal(tr)), color, 2));
        if x_range.is_none() {
            x_range = time_range(&tr.t_s);
        }
    }
    if let Some(y) = reference {
        series.push(Series::line(points(&h.reference.t_s, &y), REFERENCE, 3).dashed());
    }
    Panel { caption: caption.to_string(), y_desc: y_desc.to_string(), x_range, series, ..Panel::time() }
}

/// The key of [`iteration_panel`]s, for the figure's legend strip: the reference (if `reference`), then a
/// swatch of the gradient per step, first to last iteration.
pub(super) fn iteration_legend(h: &RunHistory, reference: bool) -> Vec<(String, Glyph)> {
    let n = h.iterations.len();
    let label = |k: usize| h.iterations.get(k).and_then(|t| t.metrics).map_or(k, |m| m.iteration);
    let mut legend = Vec::new();
    if reference {
        legend.push(("reference".to_string(), Glyph::Line { color: REFERENCE, width: 3, dashed: true }));
    }
    let steps = n.min(6);
    for j in 0..steps {
        let k = if steps > 1 { j * (n - 1) / (steps - 1) } else { n - 1 };
        let f = if n > 1 { k as f64 / (n - 1) as f64 } else { 1.0 };
        legend.push((format!("iteration {}", label(k)), Glyph::Bar { color: gradient(f), alpha: 1.0 }));
    }
    legend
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
