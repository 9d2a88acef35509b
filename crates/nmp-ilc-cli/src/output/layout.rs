//! Where a figure's data go, before anything is drawn: the data-to-pixel [`Frame`] of each panel, its x and y
//! ranges and ticks (linear, log, integer), long series reduced to a min/max envelope per pixel column and
//! simplified (so spikes survive and files stay small), and the legend placed in the corner where it covers no
//! data, or (every corner taken) moved below the panels by the renderer: a range is never widened for a
//! legend. A log axis is padded by at most a factor 2 beyond the data at each end and ticked at powers of ten,
//! or at 1-2-5 (or 1 .. 9) times them where a range holds fewer than two powers ([`log_ticks`]).

use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::figure::*;

/// A drawing error as an `anyhow::Error`.
pub(super) fn de<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("drawing failed: {e}")
}

/// The width of the y label area, common to all panels so their plots line up: the widest tick label
/// (plus one character of slack) and the rotated axis description.
pub(super) fn y_label_area(fig: &Figure) -> Result<u32> {
    let font = (FONT, TICK_PX).into_font();
    let mut widest = 0;
    for p in &fig.panels {
        let (t0, t1) = y_bounds(p);
        let labels: Vec<String> = if p.log_y {
            log_ticks(t0, t1).bold.into_iter().map(fmt_log).collect()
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
    /// The legend's corner: None for no legend, or for one that would cover data in every corner.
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
    let frame = Frame { x0, x1, t0, t1, w: f64::from(w.max(1)), h: f64::from(h.max(1)), log: p.log_y, log_x: p.log_x };

    // What is drawn: the drawable points; the lines reduced to a min/max envelope per pixel column.
    let drawn: Vec<Vec<(f64, f64)>> = p
        .series
        .iter()
        .map(|s| {
            let pts: Vec<(f64, f64)> = s.points.iter().filter_map(|&q| frame.clamp(q)).collect();
            if s.width == 0 || s.fill { pts } else { simplify(&pixel_envelope(&pts, &frame), &frame, SIMPLIFY_PX) }
        })
        .collect();

    let legend = if p.legend.is_empty() { None } else { place_legend(p, &drawn, &frame)? };
    Ok(Layout { frame, drawn, legend })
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

/// A log10 range around `[a, b]`: padded by 4 % of the span (at least 0.05 decades), widened where needed
/// so that [`log_ticks`] labels at least two values, but never by more than log10(2.2) decades at an end (a
/// range within a factor 3 of the data).
pub(super) fn log_span(a: f64, b: f64) -> (f64, f64) {
    const MOST: f64 = 0.342; // log10(2.2)
    let mut pad = (0.04 * (b - a)).clamp(0.05, MOST);
    while log_ticks(a - pad, b + pad).bold.len() < 2 && pad < MOST {
        pad = (pad + 0.02).min(MOST);
    }
    (a - pad, b + pad)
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

/// The ticks of a log axis over `[10^t0, 10^t1]`.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct LogTicks {
    /// Labelled, with a grid line: the powers of ten (every k-th over many decades) where the range holds at
    /// least two, else 1, 2, 5 times them, else 1 .. 9 times them.
    pub(super) bold: Vec<f64>,
    /// Light grid lines: 1 .. 9 times the powers of ten, where the labels are powers of ten.
    pub(super) light: Vec<f64>,
}

/// The values `mantissa * 10^e` in `[10^t0, 10^t1]` for each of `mantissas`.
fn log_values(t0: f64, t1: f64, mantissas: &[f64]) -> Vec<f64> {
    if !(t0.is_finite() && t1.is_finite() && t1 > t0) {
        return Vec::new();
    }
    let (lo, hi) = (t0.floor().max(-400.0) as i32, t1.ceil().min(400.0) as i32);
    let mut out = Vec::new();
    for e in lo..=hi {
        for &m in mantissas {
            let t = m.log10() + f64::from(e);
            if t >= t0 - 1e-9 && t <= t1 + 1e-9 {
                out.push(m * 10f64.powi(e));
            }
        }
    }
    out
}

/// The ticks of a log axis over `[10^t0, 10^t1]` ([`LogTicks`]).
pub(super) fn log_ticks(t0: f64, t1: f64) -> LogTicks {
    let decades = log_values(t0, t1, &[1.0]);
    if decades.len() >= 2 {
        let every = decades.len().div_ceil(Y_LABELS).max(1);
        let bold: Vec<f64> = decades.iter().copied().step_by(every).collect();
        let light = if every == 1 { log_values(t0, t1, &[2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]) } else { decades };
        return LogTicks { bold, light };
    }
    let one_two_five = log_values(t0, t1, &[1.0, 2.0, 5.0]);
    if one_two_five.len() >= 2 {
        return LogTicks { bold: one_two_five, light: log_values(t0, t1, &[3.0, 4.0, 6.0, 7.0, 8.0, 9.0]) };
    }
    LogTicks { bold: log_values(t0, t1, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]), light: Vec::new() }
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

/// `10ⁿ` for a power of ten, `m·10ⁿ` for a one-digit multiple of one (the ticks of [`log_ticks`]), else a
/// short scientific form.
pub(super) fn fmt_log(v: f64) -> String {
    if !(v.is_finite() && v > 0.0) {
        return String::new();
    }
    const SUP: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let power = |e: i64| {
        let mut s = String::from("10");
        if e < 0 {
            s.push('⁻');
        }
        for c in e.unsigned_abs().to_string().chars() {
            s.push(c.to_digit(10).map_or(c, |d| SUP[d as usize]));
        }
        s
    };
    let e = v.log10().floor();
    let m = v / 10f64.powf(e);
    let digit = m.round();
    if (m - digit).abs() < 1e-6 * m && (1.0..10.0).contains(&digit) {
        let digit = digit as i64;
        if digit == 1 { power(e as i64) } else { format!("{digit}·{}", power(e as i64)) }
    } else if (m - 10.0).abs() < 1e-5 {
        power(e as i64 + 1)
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

/// The first legend position that covers none of the drawn data (points, segments, fills), or None when
/// every position covers some: the renderer then moves the legend below the panels.
pub(super) fn place_legend(p: &Panel, drawn: &[Vec<(f64, f64)>], frame: &Frame) -> Result<Option<Corner>> {
    let size = legend_size(&p.legend)?;
    let px: Vec<Vec<(f64, f64)>> = drawn.iter().map(|s| s.iter().filter_map(|&q| frame.px(q)).collect()).collect();
    for corner in Corner::ALL {
        let r = corner.rect(size, frame);
        let r = [r[0] - 4.0, r[1] - 4.0, r[2] + 4.0, r[3] + 4.0];
        let hit = p.series.iter().zip(&px).any(|(s, pts)| {
            let pad = f64::from(s.marker) + 2.0;
            let r = [r[0] - pad, r[1] - pad, r[2] + pad, r[3] + pad];
            let points = pts.iter().any(|q| inside(*q, &r));
            let segments = s.width > 0 && pts.windows(2).any(|w| segment_hits(w[0], w[1], &r));
            // A fill covers its bounding box (the histogram's bars are boxes).
            let covered = s.fill
                && bounds(pts.iter().map(|q| q.0))
                    .zip(bounds(pts.iter().map(|q| q.1)))
                    .is_some_and(|((x0, x1), (y0, y1))| x0 < r[2] && x1 > r[0] && y0 < r[3] && y1 > r[1]);
            points || segments || covered
        });
        if !hit {
            return Ok(Some(corner));
        }
    }
    Ok(None)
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
