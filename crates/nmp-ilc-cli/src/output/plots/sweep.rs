//! The figures of a Monte Carlo sweep: the histogram of the final errors and their scatter against the drawn
//! ratios.

use std::path::Path;

use anyhow::Result;
use plotters::style::RGBColor;

use crate::output::figure::*;
use crate::output::layout::{bounds, log_span};
use crate::output::render::save;

/// One sample of a Monte Carlo sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    /// ||x_e||_T of the sample's last iteration \[m\].
    pub final_error_rms: f64,
    /// True over nominal value of every drawn parameter, one per scatter panel (the cart-pole's l, m_c, m_p
    /// first).
    pub ratios: Vec<f64>,
    /// Whether the sample's run diverged.
    pub diverged: bool,
}

/// A walk over values: calls its argument with each value in turn (it may be walked several times).
pub type Walk<'a> = dyn Fn(&mut dyn FnMut(f64)) -> Result<()> + 'a;

/// What the sweep figures show: the counts of the whole campaign, its final errors walked (twice: the histogram's
/// range, then its counts; the campaign may be too large to hold them) and the scatter plot's samples.
pub struct SweepSamples<'a> {
    /// The samples of the campaign.
    pub total: u64,
    /// How many of them diverged.
    pub diverged: u64,
    /// Calls its argument with the final ||x_e||_T of every sample that did not diverge (finite ones).
    pub finals: &'a Walk<'a>,
    /// The samples of the scatter plot: all of a small campaign, else the first ones by index.
    pub points: &'a [SweepPoint],
}

/// Writes `sweep-histogram.{svg,png}` and `sweep-scatter.{svg,png}` into `dir` (created if missing).
///
/// The histogram shows the final ||x_e||_T of the samples that did not diverge, in logarithmic bins; the
/// scatter plot shows it against the ratio of every drawn parameter (a panel each), with the diverged samples as
/// crosses in a band at the top (above a dashed line). Final values that are not positive and finite are left out (and counted).
#[cfg(test)]
pub fn sweep_figures(dir: &Path, points: &[SweepPoint]) -> Result<()> {
    let labels = [("Pendulum length", "l / l_nominal"), ("Cart mass", "m_c / m_c,nominal")]
        .map(|(c, a)| (c.to_string(), a.to_string()));
    let finals = |f: &mut dyn FnMut(f64)| -> Result<()> {
        points.iter().filter(|p| !p.diverged && p.final_error_rms.is_finite()).for_each(|p| f(p.final_error_rms));
        Ok(())
    };
    let diverged = points.iter().filter(|p| p.diverged).count() as u64;
    let samples = SweepSamples { total: points.len() as u64, diverged, finals: &finals, points };
    sweep_figures_named(dir, &samples, &labels, "m")
}

/// [`sweep_figures`] of `samples`, with the scatter panels' captions and axis labels, one per entry of
/// [`SweepPoint::ratios`], and the unit of the tracking error (empty: none).
pub fn sweep_figures_named(
    dir: &Path,
    samples: &SweepSamples<'_>,
    labels: &[(String, String)],
    error_unit: &str,
) -> Result<()> {
    let axis = format!("final ‖x_e‖_T{}", nmp_ilc_config::config::bracketed(error_unit));
    sweep_histogram(dir, samples, &axis)?;
    sweep_scatter(dir, samples, labels, &axis)
}

/// Whether a value can be drawn on a log axis.
fn positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

/// `sweep-histogram.{svg,png}`.
fn sweep_histogram(dir: &Path, samples: &SweepSamples<'_>, axis: &str) -> Result<()> {
    let (total, diverged) = (samples.total as usize, samples.diverged as usize);
    let hist = log_histogram_of(samples.finals)?;
    let shown: usize = hist.bins.iter().map(|b| b.2).sum();
    let skipped = total - diverged - shown;
    let (color, alpha) = (PALETTE[0], 0.55);
    let series: Vec<Series> =
        hist.bins.iter().filter(|b| b.2 > 0).map(|&(lo, hi, n)| Series::bar(lo, hi, n as f64, color, alpha)).collect();
    let highest = hist.bins.iter().map(|b| b.2).max().unwrap_or(0).max(1);
    let x_range = match (hist.bins.first(), hist.bins.last()) {
        (Some(first), Some(last)) => Some(log_span(first.0.log10(), last.1.log10())),
        _ => None,
    };
    let mut legend = Vec::new();
    if shown > 0 {
        legend.push((plural(shown, "non-diverged sample"), Glyph::Bar { color, alpha }));
    }
    if skipped > 0 {
        let what = if shown == 0 { "non-diverged sample" } else { "more non-diverged sample" };
        legend.push((format!("{} without a positive final value (not shown)", plural(skipped, what)), Glyph::Text));
    }
    let caption = match (total, shown) {
        (0, _) => "no samples".to_string(),
        (_, 0) => "no non-diverged sample to show".to_string(),
        _ => String::new(),
    };
    let fig = Figure {
        legend: Vec::new(),
        title: format!("Sweep: final ‖x_e‖_T of the samples that did not diverge ({})", diverged_note(diverged, total)),
        columns: 1,
        share_y: false,
        height: 800,
        panels: vec![Panel {
            caption,
            x_desc: if hist.bins.is_empty() { axis.to_string() } else { format!("{axis}   ({})", hist.bin_note()) },
            y_desc: "samples".to_string(),
            log_x: true,
            integer_y: true,
            x_range,
            y_range: Some((0.0, highest as f64 * 1.08)),
            series,
            legend,
            ..Panel::time()
        }],
    };
    save(dir, "sweep-histogram", &fig)
}

/// "12 of 200 diverged, not shown" and the like.
fn diverged_note(diverged: usize, total: usize) -> String {
    match (diverged, total) {
        (_, 0) => "no samples".to_string(),
        (0, _) => format!("none of {total} diverged"),
        (d, t) if d == t => format!("all {t} diverged, not shown"),
        (d, t) => format!("{d} of {t} diverged, not shown"),
    }
}

/// `sweep-scatter.{svg,png}`: a panel per drawn parameter (three to a row), against its ratio.
fn sweep_scatter(dir: &Path, samples: &SweepSamples<'_>, labels: &[(String, String)], axis: &str) -> Result<()> {
    let points = samples.points;
    let converged = |p: &&SweepPoint| !p.diverged && positive(p.final_error_rms);
    let (t0, t1) = bounds(points.iter().filter(converged).map(|p| p.final_error_rms.log10()))
        .map_or((-3.0, 0.0), |(a, b)| log_span(a, b));
    // The diverged samples go in a band above the data, with no tick labels.
    let any_diverged = points.iter().any(|p| p.diverged);
    let band = if any_diverged { 0.1 * (t1 - t0) } else { 0.0 };
    let band_y = 10f64.powf(t1 + 0.5 * band);
    let skipped = points.iter().filter(|p| !p.diverged && !positive(p.final_error_rms)).count();

    let panel = |caption: &str, x_desc: &str, k: usize, with_legend: bool| {
        let ratio = |p: &SweepPoint| p.ratios.get(k).copied().unwrap_or(f64::NAN);
        let ok: Vec<(f64, f64)> = points
            .iter()
            .filter(converged)
            .map(|p| (ratio(p), p.final_error_rms))
            .filter(|q| q.0.is_finite())
            .collect();
        let bad: Vec<(f64, f64)> =
            points.iter().filter(|p| p.diverged).map(|p| (ratio(p), band_y)).filter(|q| q.0.is_finite()).collect();
        let x_range = bounds(ok.iter().chain(&bad).map(|q| q.0)).map(|(a, b)| {
            if b > a {
                let pad = 0.04 * (b - a);
                (a - pad, b + pad)
            } else {
                let pad = if a == 0.0 { 1.0 } else { 0.05 * a.abs() };
                (a - pad, a + pad)
            }
        });
        let mut series = Vec::new();
        if any_diverged {
            let (x0, x1) = x_range.unwrap_or((0.0, 1.0));
            let edge = 10f64.powf(t1);
            series.push(Series::line(vec![(x0, edge), (x1, edge)], RGBColor(160, 160, 160), 1).dashed());
        }
        let mut legend = Vec::new();
        if with_legend {
            let mut converged_label = plural(ok.len(), "non-diverged sample");
            if skipped > 0 {
                converged_label.push_str(&format!(" ({skipped} without a positive final value not shown)"));
            }
            if !ok.is_empty() || skipped > 0 {
                legend.push((converged_label, Glyph::Marker { color: PALETTE[0], marker: 4, alpha: 0.7 }));
            }
            if any_diverged {
                legend
                    .push((format!("{} diverged (drawn above the dashed line)", bad.len()), Glyph::Cross(PALETTE[3])));
            }
        }
        series.push(Series::scatter(ok, PALETTE[0], Mark::Circle, 4, 0.7));
        series.push(Series::scatter(bad, PALETTE[3], Mark::Cross, 6, 0.85));
        Panel {
            caption: caption.to_string(),
            x_desc: x_desc.to_string(),
            y_desc: axis.to_string(),
            log_y: true,
            x_range,
            y_range: Some((t0, t1 + band)),
            y_label_max: any_diverged.then_some(t1),
            series,
            legend,
            ..Panel::time()
        }
    };
    let mut note = diverged_note(samples.diverged as usize, samples.total as usize).replace(", not shown", "");
    if (points.len() as u64) < samples.total {
        note.push_str(&format!("; the first {} samples shown", points.len()));
    }
    let fig = Figure {
        legend: Vec::new(),
        title: format!("Sweep: final ‖x_e‖_T against the plant mismatch ({note})"),
        columns: labels.len().clamp(1, 3),
        share_y: true,
        height: 800 + 400 * (labels.len().max(1).div_ceil(3) as u32 - 1),
        panels: labels.iter().enumerate().map(|(k, (caption, axis))| panel(caption, axis, k, k == 0)).collect(),
    };
    save(dir, "sweep-scatter", &fig)
}

/// A histogram with logarithmic bins, aligned to the powers of ten.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct LogHistogram {
    /// Bins per decade (below 1 when a bin spans several decades).
    pub(super) per_decade: f64,
    /// `(lower edge, upper edge, count)` of every bin from the lowest to the highest value, empty ones too.
    pub(super) bins: Vec<(f64, f64, usize)>,
}

impl LogHistogram {
    fn bin_note(&self) -> String {
        if self.per_decade >= 1.0 {
            format!("{} bins per decade", fmt_short(self.per_decade))
        } else {
            format!("one bin per {} decades", fmt_short(1.0 / self.per_decade))
        }
    }
}

/// Bins the positive finite `values` (the others are skipped): 5 bins per decade, fewer (down to one per
/// many decades) when the values span so many decades that there would be more than 60 bins.
#[cfg(test)]
pub(super) fn log_histogram(values: &[f64]) -> LogHistogram {
    let each = |f: &mut dyn FnMut(f64)| -> Result<()> {
        values.iter().for_each(|&v| f(v));
        Ok(())
    };
    log_histogram_of(&each).unwrap_or_else(|_| LogHistogram { per_decade: 5.0, bins: Vec::new() })
}

/// [`log_histogram`] of the values `each` walks (twice: their range, then the counts).
fn log_histogram_of(each: &Walk<'_>) -> Result<LogHistogram> {
    const MAX_BINS: f64 = 60.0;
    let mut range: Option<(f64, f64)> = None;
    each(&mut |v| {
        if positive(v) {
            range = bounds(range.into_iter().flat_map(|(a, b)| [a, b]).chain([v.log10()]));
        }
    })?;
    let Some((a, b)) = range else {
        return Ok(LogHistogram { per_decade: 5.0, bins: Vec::new() });
    };
    let per_decade =
        [5.0, 2.0, 1.0, 0.5, 0.2, 0.1, 0.05, 0.02, 0.01].into_iter().find(|&p| (b - a) * p <= MAX_BINS).unwrap_or(0.01);
    // A hair of slack, so a value on an edge (10^-3) falls in the bin above it.
    let index = |l: f64| (l * per_decade + 1e-9).floor() as i64;
    let (k0, k1) = (index(a), index(b));
    let mut counts = vec![0usize; (k1 - k0 + 1) as usize];
    each(&mut |v| {
        if positive(v)
            && let Some(c) = usize::try_from(index(v.log10()) - k0).ok().and_then(|i| counts.get_mut(i))
        {
            *c += 1;
        }
    })?;
    let edge = |k: i64| 10f64.powf(k as f64 / per_decade);
    let bins = counts.into_iter().zip(k0..).map(|(n, k)| (edge(k), edge(k + 1), n)).collect();
    Ok(LogHistogram { per_decade, bins })
}
