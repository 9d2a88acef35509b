//! A [`Figure`] drawn: rendered twice by one generic routine, to SVG and to PNG, the figure legend in a strip
//! below the panels, each panel's mesh, series and legend (a panel's legend that would cover data in every
//! corner joins the figure's legend below the panels). Every file is written whole or not at all: it is drawn
//! to a hidden temporary sibling, then renamed ([`save`]).

use std::fs;
use std::path::Path;
use std::sync::OnceLock;

use anyhow::{Context, Result, anyhow};
use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::prelude::*;

use super::figure::*;
use super::layout::*;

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

/// Registers the embedded DejaVu Sans as "sans-serif" (once per process).
pub(super) fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, include_bytes!("../../assets/DejaVuSans.ttf")).is_ok()
    });
    if ok { Ok(()) } else { Err(anyhow!("the embedded font assets/DejaVuSans.ttf cannot be loaded")) }
}

/// Renders `fig` to `<dir>/<name>.svg` and `<dir>/<name>.png`, each via a temporary sibling file
/// ([`super::write_via_temp`]).
pub(super) fn save(dir: &Path, name: &str, fig: &Figure) -> Result<()> {
    ensure_font()?;
    fs::create_dir_all(dir).with_context(|| format!("cannot create the figure folder {}", dir.display()))?;
    let size = (WIDTH, fig.height);

    let svg_path = dir.join(format!("{name}.svg"));
    let mut fig = fig.clone();
    let mut svg = String::new();
    // Every panel legend that finds no free corner moves to the figure's legend, which shrinks the panels: so
    // again until none moves (each round moves at least one, so at most one round per panel).
    for _ in 0..=fig.panels.len() {
        svg.clear();
        let moved = {
            let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
            render(&root, &fig, Target::SVG).and_then(|moved| root.present().map_err(de).map(|()| moved))
        }
        .with_context(|| format!("cannot draw {}", svg_path.display()))?;
        if moved.is_empty() {
            break;
        }
        for i in moved {
            for entry in std::mem::take(&mut fig.panels[i].legend) {
                if !fig.legend.iter().any(|e| e.0 == entry.0) {
                    fig.legend.push(entry);
                }
            }
        }
    }
    let fig = &fig;
    super::write_via_temp(&svg_path, "", |tmp| fs::write(tmp, svg.as_bytes()).map_err(anyhow::Error::from))?;

    // BitMapBackend picks the image format from the extension: the temporary name ends in ".png".
    let png_path = dir.join(format!("{name}.png"));
    super::write_via_temp(&png_path, ".png", |tmp| {
        let root = BitMapBackend::new(tmp, size).into_drawing_area();
        render(&root, fig, Target::PNG).and_then(|_| root.present().map_err(de))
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

/// Draws `fig` on `root`; returns the panels whose legend found no free corner (drawn without it).
pub(super) fn render<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &Figure,
    target: Target,
) -> Result<Vec<usize>> {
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
    let moved = laid_out
        .iter()
        .enumerate()
        .filter(|(_, (_, panel, layout))| !panel.legend.is_empty() && layout.legend.is_none())
        .map(|(i, _)| i)
        .collect();
    for (inner, panel, layout) in laid_out {
        draw_panel(&inner, panel, y_area, layout, target)?;
    }
    Ok(moved)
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
                Glyph::Line { color, width, dashed: false } => {
                    strip.draw(&PathElement::new(vec![(*x, y), (*x + g, y)], color.stroke_width(width))).map_err(de)?;
                }
                Glyph::Line { color, width, dashed: true } => {
                    let d = g / 5;
                    for (a, b) in [(0, d), (2 * d, 3 * d), (4 * d, g)] {
                        let segment = vec![(*x + a, y), (*x + b, y)];
                        strip.draw(&PathElement::new(segment, color.stroke_width(width))).map_err(de)?;
                    }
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
    // A log axis ticked where `log_ticks` says (plotters' own log ticks are powers of ten only).
    let pow = |r: std::ops::Range<f64>| {
        let ticks = log_ticks(r.start, r.end);
        (10f64.powf(r.start)..10f64.powf(r.end)).log_scale().with_key_points(ticks.bold).with_light_points(ticks.light)
    };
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
