//! The figures of a run (the paper's figs. 4-8 and a convergence plot), each written as `<name>.svg` and
//! `<name>.png`.
//!
//! A figure is first described independently of any backend ([`Figure`]: stacked panels of series), then
//! rendered twice by one generic routine, to SVG and to PNG. Long series are reduced to a min/max envelope
//! per pixel column before drawing, so spikes survive and files stay small. Legends are placed in the corner
//! where they cover no data, or above the data (the y range is extended) when every corner is taken.
//! Every file is written whole or not at all: it is drawn to a hidden temporary sibling, then renamed.

use std::fs;
use std::path::Path;
use std::sync::OnceLock;

use anyhow::{Context, Result, anyhow};
use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::history::{IterationTrace, RunHistory};

/// Width of every figure [px] (SVG and PNG alike).
const WIDTH: u32 = 1400;
/// The family the embedded font is registered under.
const FONT: &str = "sans-serif";
const TITLE_PX: u32 = 30;
const CAPTION_PX: u32 = 24;
const TICK_PX: u32 = 20;
const DESC_PX: u32 = 22;
const LEGEND_PX: u32 = 20;
/// Width of the legend's sample glyph area, and the legend's inner margin [px].
const LEGEND_GLYPH: u32 = 50;
const LEGEND_MARGIN: u32 = 10;
/// Height of the x label area (tick labels + axis description) [px].
const X_LABEL_AREA: u32 = 62;
const X_LABELS: usize = 11;
const Y_LABELS: usize = 8;
/// Buckets of the min/max envelope of the whole-run figure (one per pixel column at most).
const WHOLE_RUN_BUCKETS: usize = 2000;
/// Tolerance of the polyline simplification [px].
const SIMPLIFY_PX: f64 = 0.3;

/// Black, for the references.
const REFERENCE: RGBColor = RGBColor(0, 0, 0);
/// Distinguishable colours for curves (Tableau 10, then two darker extras).
const PALETTE: [RGBColor; 12] = [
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
const GRADIENT: [RGBColor; 4] =
    [RGBColor(253, 200, 110), RGBColor(243, 120, 50), RGBColor(200, 30, 60), RGBColor(80, 10, 90)];

/// One curve of [`log_curves`]: `(x, y)` points (y <= 0 or non-finite points are skipped).
#[derive(Debug, Clone, Default)]
pub struct Curve {
    /// Legend text.
    pub label: String,
    /// `(iteration, value)` points, in order.
    pub points: Vec<(f64, f64)>,
    /// Whether the run behind the curve was stopped (diverged): a cross marks its last point.
    pub stopped: bool,
}

/// Writes every figure of a run into `dir` (created if missing): `fig4-reference`, `fig5-error`,
/// `fig6-cart`, `fig7-pendulum`, `fig8-inversion-feedforward` and `convergence`, each as `.svg` and `.png`.
pub fn write_all(dir: &Path, h: &RunHistory) -> Result<()> {
    fig4_reference(dir, h)?;
    fig5_error(dir, h)?;
    fig6_cart(dir, h)?;
    fig7_pendulum(dir, h)?;
    fig8_inversion_feedforward(dir, h)?;
    convergence(dir, h)
}

/// Fig. 4: the desired trajectory x_cd, x_cd', x_cd'' over one period (`fig4-reference.{svg,png}`).
pub fn fig4_reference(dir: &Path, h: &RunHistory) -> Result<()> {
    let r = &h.reference;
    let x_range = time_range(&r.t_s);
    let panel = |caption: &str, y_desc: &str, y: &[f64]| Panel {
        caption: caption.to_string(),
        y_desc: y_desc.to_string(),
        x_range,
        series: vec![Series::line(points(&r.t_s, y), PALETTE[0], 3)],
        ..Panel::time()
    };
    let fig = Figure {
        title: format!("Fig. 4  Desired trajectory over one period (T = {} s)", fmt_short(period(h))),
        height: 1300,
        panels: vec![
            panel("Desired cart position", "x_cd [m]", &r.position_m),
            panel("Desired cart velocity", "x_cd' [m/s]", &r.velocity_m_s),
            panel("Desired cart acceleration", "x_cd'' [m/s²]", &r.acceleration_m_s2),
        ],
    };
    save(dir, "fig4-reference", &fig)
}

/// Fig. 5: x_e and e_y = y - y_d over the whole run (`fig5-error.{svg,png}`), drawn as a min/max envelope.
pub fn fig5_error(dir: &Path, h: &RunHistory) -> Result<()> {
    let w = &h.whole_run;
    let x_range = time_range(&w.t_s);
    let panel = |caption: &str, y_desc: &str, y: &[f64]| Panel {
        caption: caption.to_string(),
        y_desc: y_desc.to_string(),
        x_range,
        series: vec![Series::line(envelope(&points(&w.t_s, y), WHOLE_RUN_BUCKETS), PALETTE[0], 2)],
        ..Panel::time()
    };
    let fig = Figure {
        title: format!("Fig. 5  Tracking errors over the whole run ({})", plural(h.iterations.len(), "iteration")),
        height: 1000,
        panels: vec![
            panel("Cart position error x_e = x_c − x_cd", "x_e [m]", &w.x_e_m),
            panel("Output (redefined) error e_y = y − y_d", "e_y", &w.e_y),
        ],
    };
    save(dir, "fig5-error", &fig)
}

/// Fig. 6: cart position and velocity per iteration, with the reference (`fig6-cart.{svg,png}`).
pub fn fig6_cart(dir: &Path, h: &RunHistory) -> Result<()> {
    let r = &h.reference;
    let fig = Figure {
        title: "Fig. 6  Cart position (top) and velocity (bottom) per iteration".to_string(),
        height: 1000,
        panels: vec![
            iteration_panel(h, "Cart position x_c", "x_c [m]", |t| &t.x_c_m, Some(("reference x_cd", &r.position_m))),
            iteration_panel(
                h,
                "Cart velocity x_c'",
                "x_c' [m/s]",
                |t| &t.x_c_dot_m_s,
                Some(("reference x_cd'", &r.velocity_m_s)),
            ),
        ],
    };
    save(dir, "fig6-cart", &fig)
}

/// Fig. 7: pendulum angle and angular velocity per iteration (`fig7-pendulum.{svg,png}`).
pub fn fig7_pendulum(dir: &Path, h: &RunHistory) -> Result<()> {
    let fig = Figure {
        title: "Fig. 7  Pendulum angle (top) and angular velocity (bottom) per iteration".to_string(),
        height: 1000,
        panels: vec![
            iteration_panel(h, "Pendulum angle θ", "θ [rad]", |t| &t.theta_rad, None),
            iteration_panel(h, "Pendulum angular velocity θ'", "θ' [rad/s]", |t| &t.theta_dot_rad_s, None),
        ],
    };
    save(dir, "fig7-pendulum", &fig)
}

/// Fig. 8: the stable inversion e_eta1+ and the feedforward input v per iteration
/// (`fig8-inversion-feedforward.{svg,png}`).
pub fn fig8_inversion_feedforward(dir: &Path, h: &RunHistory) -> Result<()> {
    let fig = Figure {
        title: "Fig. 8  Stable inversion (top) and feedforward input (bottom) per iteration".to_string(),
        height: 1000,
        panels: vec![
            iteration_panel(h, "Stable inversion ē_η1+ (bounded, T-periodic)", "ē_η1+", |t| &t.e_eta1, None),
            iteration_panel(h, "Feedforward input v", "v [N]", |t| &t.v_n, None),
        ],
    };
    save(dir, "fig8-inversion-feedforward", &fig)
}

/// ||x_e||_T and ||e_y||_T per iteration on a log axis (`convergence.{svg,png}`).
pub fn convergence(dir: &Path, h: &RunHistory) -> Result<()> {
    let metrics: Vec<_> = h.iterations.iter().filter_map(|t| t.metrics).collect();
    let curve = |label: &str, f: fn(&nmp_ilc::IterationMetrics) -> f64| Curve {
        label: label.to_string(),
        points: metrics.iter().map(|m| (m.iteration as f64, f(m))).collect(),
        stopped: false,
    };
    let curves = [curve("‖x_e‖_T [m]", |m| m.xe_rms_m), curve("‖e_y‖_T", |m| m.ye_rms)];
    log_curves(dir, "convergence", "Convergence: RMS errors over the recorded period", "RMS over one period", &curves)
}

/// A log-y plot of `curves` against "iteration" (`<name>.{svg,png}`): one colour per curve (12 colours,
/// then repeated), markers at the points, and a cross at the last point of every stopped curve
/// ("diverged: stopped here" in the legend). Non-positive and non-finite values are skipped.
pub fn log_curves(dir: &Path, name: &str, title: &str, y_label: &str, curves: &[Curve]) -> Result<()> {
    let mut series = Vec::with_capacity(curves.len());
    let mut legend = Vec::with_capacity(curves.len() + 1);
    let max_points = curves.iter().map(|c| c.points.len()).max().unwrap_or(0);
    let marker = match max_points {
        0..=40 => 5,
        41..=100 => 4,
        _ => 2,
    };
    for (i, c) in curves.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let pts: Vec<(f64, f64)> =
            c.points.iter().copied().filter(|&(x, y)| x.is_finite() && y.is_finite() && y > 0.0).collect();
        series.push(Series { marker, end_cross: c.stopped, ..Series::line(pts, color, 2) });
        legend.push((c.label.clone(), Glyph::LineMarker { color, marker }));
    }
    if curves.iter().any(|c| c.stopped) {
        legend.push(("diverged: stopped here".to_string(), Glyph::Cross(REFERENCE)));
    }
    let fig = Figure {
        title: title.to_string(),
        height: 900,
        panels: vec![Panel {
            caption: String::new(),
            x_desc: "iteration".to_string(),
            y_desc: y_label.to_string(),
            log_y: true,
            iteration_axis: true,
            x_range: None,
            series,
            legend,
        }],
    };
    save(dir, name, &fig)
}

// ---------------------------------------------------------------------------------------------------------
// Figure description

/// How a legend entry is drawn.
#[derive(Debug, Clone, Copy)]
enum Glyph {
    Line { color: RGBColor, width: u32, dashed: bool },
    LineMarker { color: RGBColor, marker: u32 },
    Cross(RGBColor),
}

/// One drawn series.
#[derive(Debug, Clone)]
struct Series {
    points: Vec<(f64, f64)>,
    color: RGBColor,
    width: u32,
    dashed: bool,
    /// Radius of a filled circle at every point; 0 for none.
    marker: u32,
    /// A cross at the last point.
    end_cross: bool,
}

impl Series {
    fn line(points: Vec<(f64, f64)>, color: RGBColor, width: u32) -> Self {
        Self { points, color, width, dashed: false, marker: 0, end_cross: false }
    }

    fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
}

/// One chart of a figure.
#[derive(Debug, Clone)]
struct Panel {
    /// Title above the chart; empty for none.
    caption: String,
    x_desc: String,
    y_desc: String,
    log_y: bool,
    /// Integer tick labels on x.
    iteration_axis: bool,
    /// The x range; from the data if `None`.
    x_range: Option<(f64, f64)>,
    series: Vec<Series>,
    /// Legend entries, in order; no legend if empty.
    legend: Vec<(String, Glyph)>,
}

impl Panel {
    /// An empty panel against "t [s]".
    fn time() -> Self {
        Self {
            caption: String::new(),
            x_desc: "t [s]".to_string(),
            y_desc: String::new(),
            log_y: false,
            iteration_axis: false,
            x_range: None,
            series: Vec::new(),
            legend: Vec::new(),
        }
    }
}

/// Stacked panels under a title.
#[derive(Debug, Clone)]
struct Figure {
    title: String,
    /// Height [px]; the width is [`WIDTH`].
    height: u32,
    panels: Vec<Panel>,
}

/// The panel of one signal of every iteration (gradient colours, early light to late dark), with an
/// optional reference drawn on top as a thick dashed black line.
fn iteration_panel(
    h: &RunHistory,
    caption: &str,
    y_desc: &str,
    signal: fn(&IterationTrace) -> &Vec<f64>,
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
    if n > 0 {
        let first = if n > 1 { 0.0 } else { 1.0 };
        legend
            .push((format!("iteration {}", label(0)), Glyph::Line { color: gradient(first), width: 3, dashed: false }));
    }
    if n > 1 {
        legend.push((
            format!("iteration {}", label(n - 1)),
            Glyph::Line { color: gradient(1.0), width: 3, dashed: false },
        ));
    }
    Panel { caption: caption.to_string(), y_desc: y_desc.to_string(), x_range, series, legend, ..Panel::time() }
}

/// The colour of fraction `f` (0 = first iteration, 1 = last) of the iteration gradient.
fn gradient(f: f64) -> RGBColor {
    let f = if f.is_finite() { f.clamp(0.0, 1.0) } else { 1.0 };
    let x = f * (GRADIENT.len() - 1) as f64;
    let i = (x.floor() as usize).min(GRADIENT.len() - 2);
    let u = x - i as f64;
    let (a, b) = (GRADIENT[i], GRADIENT[i + 1]);
    let mix = |p: u8, q: u8| (f64::from(p) + (f64::from(q) - f64::from(p)) * u).round().clamp(0.0, 255.0) as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The finite `(t, y)` pairs.
fn points(t: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    t.iter().zip(y).map(|(&t, &y)| (t, y)).filter(|(t, y)| t.is_finite() && y.is_finite()).collect()
}

/// The min/max envelope of `pts` over `buckets` equal index buckets: the minimum and the maximum of every
/// bucket, in time order (so single-sample spikes survive). Short series are returned as they are.
fn envelope(pts: &[(f64, f64)], buckets: usize) -> Vec<(f64, f64)> {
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
fn time_range(t: &[f64]) -> Option<(f64, f64)> {
    let first = t.iter().copied().find(|v| v.is_finite())?;
    let last = t.iter().rev().copied().find(|v| v.is_finite())?;
    (last > first).then_some((first, last))
}

/// The period T [s] of the reference (0 if unknown).
fn period(h: &RunHistory) -> f64 {
    time_range(&h.reference.t_s).map_or(0.0, |(a, b)| b - a)
}

fn plural(n: usize, what: &str) -> String {
    if n == 1 { format!("1 {what}") } else { format!("{n} {what}s") }
}

/// A short, exact-looking number: `2`, `0.5`, `1.25e-3`.
fn fmt_short(v: f64) -> String {
    if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e5) {
        format!("{v:e}")
    } else {
        format!("{}", (v * 1e9).round() / 1e9)
    }
}

// ---------------------------------------------------------------------------------------------------------
// Files

/// Registers the embedded DejaVu Sans as "sans-serif" (once per process).
fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, include_bytes!("../../assets/DejaVuSans.ttf")).is_ok()
    });
    if ok { Ok(()) } else { Err(anyhow!("the embedded font assets/DejaVuSans.ttf cannot be loaded")) }
}

/// A drawing error as an `anyhow::Error`.
fn de<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("drawing failed: {e}")
}

/// Renders `fig` to `<dir>/<name>.svg` and `<dir>/<name>.png`, each via a temporary sibling file.
fn save(dir: &Path, name: &str, fig: &Figure) -> Result<()> {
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
    let svg_tmp = dir.join(format!(".{name}.tmp.svg"));
    finish(&svg_tmp, &svg_path, fs::write(&svg_tmp, svg.as_bytes()).map_err(anyhow::Error::from))?;

    // BitMapBackend picks the image format from the extension: the temporary name ends in ".png".
    let png_path = dir.join(format!("{name}.png"));
    let png_tmp = dir.join(format!(".{name}.tmp.png"));
    let drawn = {
        let root = BitMapBackend::new(&png_tmp, size).into_drawing_area();
        render(&root, fig, Target::PNG).and_then(|()| root.present().map_err(de))
    };
    finish(&png_tmp, &png_path, drawn)
}

/// Renames `tmp` to `path` if `written` succeeded, else removes `tmp`; errors name `path`.
fn finish(tmp: &Path, path: &Path, written: Result<()>) -> Result<()> {
    let result = written.and_then(|()| fs::rename(tmp, path).map_err(anyhow::Error::from));
    if result.is_err() {
        let _ = fs::remove_file(tmp);
    }
    result.with_context(|| format!("cannot write {}", path.display()))
}

// ---------------------------------------------------------------------------------------------------------
// Rendering (shared by the SVG and PNG backends)

/// What differs between the backends.
#[derive(Debug, Clone, Copy)]
struct Target {
    /// Moves the legend's sample glyphs vertically [px], to centre them on their text: plotters puts a
    /// top-anchored text's baseline 0.76 em below its anchor in SVG, but only 0.5 em below in bitmaps.
    legend_dy: i32,
    /// Draw thick polylines segment by segment. The bitmap backend fills a thick polyline as one polygon
    /// with an even-odd rule, so where the line overlaps itself (a one-sample spike, a dense envelope)
    /// the overlap cancels out and the line vanishes; separate segments do not. SVG strokes are fine.
    split_paths: bool,
}

impl Target {
    const SVG: Target = Target { legend_dy: 0, split_paths: false };
    const PNG: Target = Target { legend_dy: -4, split_paths: true };
}

fn render<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &Figure, target: Target) -> Result<()> {
    root.fill(&WHITE).map_err(de)?;
    let body = root.margin(10, 0, 0, 0).titled(&fig.title, (FONT, TITLE_PX)).map_err(de)?;
    let y_area = y_label_area(fig)?;
    let areas = body.split_evenly((fig.panels.len().max(1), 1));
    for (area, panel) in areas.iter().zip(&fig.panels) {
        draw_panel(area, panel, y_area, target)?;
    }
    Ok(())
}

/// The width of the y label area, common to all panels so their plots line up: the widest tick label
/// (plus one character of slack) and the rotated axis description.
fn y_label_area(fig: &Figure) -> Result<u32> {
    let font = (FONT, TICK_PX).into_font();
    let mut widest = 0;
    for p in &fig.panels {
        let (t0, t1) = y_bounds(p);
        let labels: Vec<String> = if p.log_y {
            log_ticks(t0, t1).into_iter().map(fmt_log).collect()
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

/// Maps data to plotting-area pixels (y in "t-space": the value, or its log10 on a log axis).
#[derive(Debug, Clone, Copy)]
struct Frame {
    x0: f64,
    x1: f64,
    t0: f64,
    t1: f64,
    w: f64,
    h: f64,
    log: bool,
}

impl Frame {
    fn t(&self, y: f64) -> Option<f64> {
        if self.log { (y > 0.0).then(|| y.log10()) } else { Some(y) }
    }

    fn px(&self, (x, y): (f64, f64)) -> Option<(f64, f64)> {
        let t = self.t(y)?;
        Some(((x - self.x0) / (self.x1 - self.x0) * self.w, (1.0 - (t - self.t0) / (self.t1 - self.t0)) * self.h))
    }
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel, y_area: u32, target: Target) -> Result<()> {
    let inner =
        if p.caption.is_empty() { area.clone() } else { area.titled(&p.caption, (FONT, CAPTION_PX)).map_err(de)? };
    let mut builder = ChartBuilder::on(&inner);
    builder
        .margin_left(8)
        .margin_right(36)
        .margin_top(if p.caption.is_empty() { 16 } else { 4 })
        .margin_bottom(6)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(y_area);
    let (w, h) = builder.build_cartesian_2d(0f64..1f64, 0f64..1f64).map_err(de)?.plotting_area().dim_in_pixel();
    let (x0, x1) = x_bounds(p);
    let (t0, t1) = y_bounds(p);
    let mut frame = Frame { x0, x1, t0, t1, w: f64::from(w.max(1)), h: f64::from(h.max(1)), log: p.log_y };

    // What is drawn: long series reduced to a min/max envelope per pixel column.
    let drawn: Vec<Vec<(f64, f64)>> = p
        .series
        .iter()
        .map(|s| {
            let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(|&(_, y)| frame.t(y).is_some()).collect();
            simplify(&pixel_envelope(&pts, &frame), &frame, SIMPLIFY_PX)
        })
        .collect();

    let legend = if p.legend.is_empty() { None } else { Some(place_legend(p, &drawn, &mut frame)?) };

    let x_ticks = LinearTicks::new(frame.x0, frame.x1, X_LABELS);
    let iteration_axis = p.iteration_axis;
    let xf = move |v: &f64| if iteration_axis { fmt_iteration(*v) } else { x_ticks.format(*v) };
    if p.log_y {
        let yf = |v: &f64| fmt_log(*v);
        let y_range = (10f64.powf(frame.t0)..10f64.powf(frame.t1)).log_scale();
        let mut chart = builder.build_cartesian_2d(frame.x0..frame.x1, y_range).map_err(de)?;
        draw_body(&mut chart, p, &drawn, &xf, &yf, legend, target)
    } else {
        let y_ticks = LinearTicks::new(frame.t0, frame.t1, Y_LABELS);
        let yf = move |v: &f64| y_ticks.format(*v);
        let mut chart = builder.build_cartesian_2d(frame.x0..frame.x1, frame.t0..frame.t1).map_err(de)?;
        draw_body(&mut chart, p, &drawn, &xf, &yf, legend, target)
    }
}

fn draw_body<'a, DB, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, Y>>,
    p: &Panel,
    drawn: &[Vec<(f64, f64)>],
    xf: &dyn Fn(&f64) -> String,
    yf: &dyn Fn(&f64) -> String,
    legend: Option<Corner>,
    target: Target,
) -> Result<()>
where
    DB: DrawingBackend + 'a,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    // On an iteration axis, no more labels than integers (so no unlabelled ticks between them).
    let x_labels = if p.iteration_axis {
        let r = chart.x_range();
        ((r.end - r.start).floor().max(0.0) as usize + 1).clamp(2, X_LABELS)
    } else {
        X_LABELS
    };
    chart
        .configure_mesh()
        .x_desc(p.x_desc.as_str())
        .y_desc(p.y_desc.as_str())
        .label_style((FONT, TICK_PX))
        .axis_desc_style((FONT, DESC_PX))
        .x_labels(x_labels)
        .y_labels(Y_LABELS)
        .x_label_formatter(xf)
        .y_label_formatter(yf)
        .bold_line_style(BLACK.mix(0.14))
        .light_line_style(BLACK.mix(0.05))
        .x_max_light_lines(4)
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
            Glyph::LineMarker { color, marker } => {
                anno.legend(move |(x, y)| {
                    EmptyElement::at((x, y + dy))
                        + PathElement::new(vec![(0, 0), (g, 0)], color.stroke_width(2))
                        + Circle::new((g / 2, 0), marker.max(3), color.filled())
                });
            }
            Glyph::Cross(color) => {
                anno.legend(move |(x, y)| {
                    EmptyElement::at((x, y + dy)) + Cross::new((g / 2, 0), 8, color.stroke_width(3))
                });
            }
        }
    }

    for (s, pts) in p.series.iter().zip(drawn) {
        let style = s.color.stroke_width(s.width);
        if s.dashed {
            chart.draw_series(DashedLineSeries::new(pts.iter().copied(), 14, 9, style)).map_err(de)?;
        } else if target.split_paths && s.width > 1 {
            chart.draw_series(pts.windows(2).map(|w| PathElement::new(vec![w[0], w[1]], style))).map_err(de)?;
        } else if pts.len() > 1 {
            chart.draw_series(LineSeries::new(pts.iter().copied(), style)).map_err(de)?;
        }
        // Markers at every data point (the line may have been simplified).
        let finite = || s.points.iter().copied().filter(|q| q.0.is_finite() && q.1.is_finite());
        if s.marker > 0 {
            chart.draw_series(finite().map(|q| Circle::new(q, s.marker, s.color.filled()))).map_err(de)?;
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
fn x_bounds(p: &Panel) -> (f64, f64) {
    if let Some(r) = p.x_range {
        return r;
    }
    let b = bounds(p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0)));
    match b {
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
fn y_bounds(p: &Panel) -> (f64, f64) {
    let ys = p.series.iter().flat_map(|s| s.points.iter().map(|q| q.1));
    if p.log_y {
        match bounds(ys.filter(|&y| y > 0.0).map(f64::log10)) {
            None => (-3.0, 0.0),
            Some((a, b)) => {
                let pad = (0.04 * (b - a)).max(0.05);
                let (lo, hi) = (a - pad, b + pad);
                // At least two labelled powers of ten (a hair beyond, so rounding keeps the end labels).
                if hi.floor() - lo.ceil() >= 1.0 {
                    (lo, hi)
                } else {
                    (lo.floor() - 1e-9, hi.ceil().max(lo.floor() + 1.0) + 1e-9)
                }
            }
        }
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

/// Min and max of the finite values, clamped to +-1e100 so that spans and paddings stay finite.
fn bounds(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.filter(|v| v.is_finite()).map(|v| v.clamp(-1e100, 1e100)).fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((a, b)) => Some((a.min(v), b.max(v))),
    })
}

/// The powers of ten in `[10^t0, 10^t1]`.
fn log_ticks(t0: f64, t1: f64) -> Vec<f64> {
    let (a, b) = (t0.ceil() as i32, t1.floor() as i32);
    (a..=b).map(|e| 10f64.powi(e)).collect()
}

/// The tick values plotters draws on a linear axis, and how to print them alike.
#[derive(Debug, Clone)]
struct LinearTicks {
    values: Vec<f64>,
    step: f64,
    /// Scientific notation (tiny or huge magnitudes) with this many mantissa decimals, else fixed.
    scientific: bool,
    decimals: usize,
}

impl LinearTicks {
    fn new(lo: f64, hi: f64, n: usize) -> Self {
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

    fn format(&self, v: f64) -> String {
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
fn fmt_log(v: f64) -> String {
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
fn fmt_iteration(v: f64) -> String {
    if (v - v.round()).abs() < 1e-6 { format!("{}", v.round() as i64) } else { String::new() }
}

/// The min/max envelope per pixel column, dropping points that land on the pixel just emitted.
fn pixel_envelope(pts: &[(f64, f64)], f: &Frame) -> Vec<(f64, f64)> {
    let columns = f.w.round().max(1.0) as usize;
    if pts.len() <= 2 * columns {
        return pts.to_vec();
    }
    let column = |x: f64| ((x - f.x0) / (f.x1 - f.x0) * f.w).floor() as i64;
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
fn simplify(pts: &[(f64, f64)], f: &Frame, eps: f64) -> Vec<(f64, f64)> {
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
fn segment_distance(q: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let u = if len2 > 0.0 { (((q.0 - a.0) * dx + (q.1 - a.1) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
    (q.0 - a.0 - u * dx).hypot(q.1 - a.1 - u * dy)
}

/// Where a legend sits in the plotting area.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Corner {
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

    fn position(self) -> SeriesLabelPosition {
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
    fn rect(self, (bw, bh): (f64, f64), f: &Frame) -> [f64; 4] {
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

/// The legend box size [px], from the embedded font's metrics (as plotters computes it, plus slack).
fn legend_size(entries: &[(String, Glyph)]) -> Result<(f64, f64)> {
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
fn place_legend(p: &Panel, drawn: &[Vec<(f64, f64)>], frame: &mut Frame) -> Result<Corner> {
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
                let segments = pts.windows(2).filter(|w| segment_hits(w[0], w[1], &r)).count();
                points + segments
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

fn inside((x, y): (f64, f64), r: &[f64; 4]) -> bool {
    x >= r[0] && x <= r[2] && y >= r[1] && y <= r[3]
}

/// Whether segment `a`-`b` crosses rectangle `r` (Liang-Barsky clipping).
fn segment_hits(a: (f64, f64), b: (f64, f64), r: &[f64; 4]) -> bool {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::history::{ReferenceSeries, WholeRun};

    fn synthetic(iterations: usize, whole: usize) -> RunHistory {
        let h = 0.01;
        let n = 200;
        let period = n as f64 * h;
        let w = 2.0 * std::f64::consts::PI / period;
        let mut reference = ReferenceSeries::default();
        for i in 0..=n {
            let t = i as f64 * h;
            reference.t_s.push(t);
            reference.position_m.push(0.1 * (w * t).sin());
            reference.velocity_m_s.push(0.1 * w * (w * t).cos());
            reference.acceleration_m_s2.push(-0.1 * w * w * (w * t).sin());
        }
        let mut hist = RunHistory::new(reference);
        for k in 0..iterations {
            let a = 0.5f64.powi(k as i32);
            let mut tr = IterationTrace {
                metrics: Some(nmp_ilc::IterationMetrics {
                    iteration: k,
                    xe_rms_m: if k == 2 { 0.0 } else { 0.05 * a },
                    ye_rms: 0.3 * a,
                    xe_max_m: 0.1 * a,
                    theta_max_rad: 0.1,
                    u_max_n: 1.0,
                    v_rms_n: 1.0,
                    psi_rms: a,
                }),
                ..IterationTrace::default()
            };
            for i in 0..n {
                let t = i as f64 * h;
                let e = a * 0.05 * (3.0 * w * t).sin();
                tr.t_s.push(t);
                tr.x_c_m.push(0.1 * (w * t).sin() + e);
                tr.x_c_dot_m_s.push(0.1 * w * (w * t).cos() + 3.0 * w * e);
                tr.theta_rad.push(-0.05 * (w * t).sin());
                tr.theta_dot_rad_s.push(-0.05 * w * (w * t).cos());
                tr.e_y.push(e);
                tr.x_e_m.push(e);
                tr.u_n.push((w * t).sin());
                tr.v_n.push((1.0 - a) * (w * t).sin());
                tr.psi.push(e);
                tr.e_eta1.push(a * (w * t).cos());
            }
            hist.iterations.push(tr);
        }
        let mut run = WholeRun::default();
        for i in 0..whole {
            let t = i as f64 * h;
            let e = 0.1 * (-t / 20.0).exp() * (w * t).sin() + if i == whole / 2 { 0.05 } else { 0.0 };
            run.t_s.push(t);
            run.x_e_m.push(e);
            run.e_y.push(2.0 * e);
        }
        hist.whole_run = run;
        hist
    }

    fn check_dir(dir: &Path, names: &[&str]) {
        for name in names {
            for ext in ["svg", "png"] {
                let path = dir.join(format!("{name}.{ext}"));
                let len = fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
                assert!(len > 0, "{} missing or empty", path.display());
            }
        }
        let leftovers: Vec<_> = fs::read_dir(dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".tmp"))
            .collect();
        assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    }

    const ALL: [&str; 6] =
        ["fig4-reference", "fig5-error", "fig6-cart", "fig7-pendulum", "fig8-inversion-feedforward", "convergence"];

    #[test]
    fn write_all_writes_twelve_files() {
        let dir = tempfile::tempdir().unwrap();
        write_all(dir.path(), &synthetic(5, 20_000)).unwrap();
        check_dir(dir.path(), &ALL);
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 12);
        let svg = fs::metadata(dir.path().join("fig5-error.svg")).unwrap().len();
        assert!(svg < 1_000_000, "fig5-error.svg is {svg} bytes");
    }

    #[test]
    fn degenerate_histories_still_draw() {
        let dir = tempfile::tempdir().unwrap();
        write_all(dir.path(), &RunHistory::default()).unwrap();
        check_dir(dir.path(), &ALL);
        let one = tempfile::tempdir().unwrap();
        let mut h = synthetic(1, 10);
        let tr = &mut h.iterations[0];
        tr.x_c_m[3] = f64::NAN;
        tr.x_c_dot_m_s[4] = f64::INFINITY;
        tr.theta_rad.iter_mut().enumerate().for_each(|(i, v)| *v = if i % 2 == 0 { 1e300 } else { -1e300 });
        tr.theta_dot_rad_s.iter_mut().enumerate().for_each(|(i, v)| *v = 1.0 + i as f64 * 1e-17);
        tr.e_eta1.iter_mut().for_each(|v| *v = 0.0);
        write_all(one.path(), &h).unwrap();
        check_dir(one.path(), &ALL);
    }

    #[test]
    fn log_curves_with_stopped_and_bad_values() {
        let dir = tempfile::tempdir().unwrap();
        let curves: Vec<Curve> = (0..14)
            .map(|i| Curve {
                label: format!("case {i}"),
                points: (0..8).map(|k| (k as f64, if k == 3 { 0.0 } else { 10f64.powi(-(k + i % 3)) })).collect(),
                stopped: i == 4,
            })
            .chain(std::iter::once(Curve { label: "single".into(), points: vec![(0.0, f64::NAN)], stopped: true }))
            .collect();
        log_curves(dir.path(), "robust", "Robustness", "‖x_e‖_T [m]", &curves).unwrap();
        check_dir(dir.path(), &["robust"]);
    }

    #[test]
    fn envelopes_keep_spikes() {
        let pts: Vec<(f64, f64)> = (0..100_000).map(|i| (i as f64, if i == 54_321 { 9.0 } else { 0.0 })).collect();
        let e = envelope(&pts, 2000);
        assert!(e.len() <= 4000);
        assert!(e.iter().any(|q| q.1 == 9.0));
        let f = Frame { x0: 0.0, x1: 100_000.0, t0: -1.0, t1: 10.0, w: 1000.0, h: 300.0, log: false };
        let p = pixel_envelope(&pts, &f);
        assert!(p.len() <= 2002);
        assert!(p.iter().any(|q| q.1 == 9.0));
    }

    #[test]
    fn tick_labels() {
        assert_eq!(fmt_log(1e-3), "10⁻³");
        assert_eq!(fmt_log(1.0), "10⁰");
        assert_eq!(fmt_log(100.0), "10²");
        assert_eq!(fmt_iteration(3.0), "3");
        let t = LinearTicks::new(-0.12, 0.12, 6);
        assert_eq!(t.format(0.05), "0.05");
        let t = LinearTicks::new(-2e-5, 2e-5, 6);
        assert!(t.scientific);
        assert_eq!(t.format(0.0), "0");
    }
}
