//! The figures of a run (the paper's figs. 4-8, the input, a convergence plot) and of the campaigns, each
//! written as `<name>.svg` and `<name>.png`. The figure model is in [`super::figure`], its layout and rendering
//! in `super::layout` and `super::render`. Here: the campaigns' curves; a run's figures, one set for every
//! plant, are in `run`, a sweep's in `sweep`.

use std::path::Path;

use anyhow::Result;

use super::figure::*;
use super::render::save;
use nmp_ilc_config::history::{IterationTrace, RunHistory};

mod run;
mod sweep;

pub use run::{figure_names, write_all};
pub use sweep::{SweepPoint, SweepSamples, Walk, sweep_figures_named};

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

/// A log-y plot of `curves` against "iteration" (`<name>.{svg,png}`): one colour per curve (12 colours,
/// then repeated), markers at the points, and a cross at the last point of every stopped curve
/// ("diverged: stopped here" in the legend). Non-positive and non-finite values are skipped.
pub fn log_curves(dir: &Path, name: &str, title: &str, y_label: &str, curves: &[Curve]) -> Result<()> {
    log_curves_captioned(dir, name, title, "", y_label, curves)
}

/// [`log_curves`] with a caption above the panel (empty for none).
pub fn log_curves_captioned(
    dir: &Path,
    name: &str,
    title: &str,
    caption: &str,
    y_label: &str,
    curves: &[Curve],
) -> Result<()> {
    let fig = Figure {
        legend: Vec::new(),
        columns: 1,
        share_y: false,
        title: title.to_string(),
        height: 900,
        panels: vec![curves_panel(caption.to_string(), y_label, curves)],
    };
    save(dir, name, &fig)
}

/// Groups of curves whose values agree within `relative` at every common x (indices into `curves`, groups
/// of two or more, in order).
pub fn coinciding(curves: &[Curve], relative: f64) -> Vec<Vec<usize>> {
    let same = |a: &Curve, b: &Curve| {
        a.points.len() == b.points.len()
            && a.points
                .iter()
                .zip(&b.points)
                .all(|(p, q)| (p.0 - q.0).abs() < 1e-9 && (p.1 - q.1).abs() <= relative * p.1.abs().max(q.1.abs()))
    };
    let mut grouped = vec![false; curves.len()];
    let mut groups = Vec::new();
    for i in 0..curves.len() {
        if grouped[i] {
            continue;
        }
        let group: Vec<usize> = (i..curves.len()).filter(|&j| !grouped[j] && same(&curves[i], &curves[j])).collect();
        if group.len() > 1 {
            group.iter().for_each(|&j| grouped[j] = true);
            groups.push(group);
        }
    }
    groups
}

/// Like [`log_curves`], one panel per `(caption, curves)`: three panels to a row (one row for up to three
/// panels), all on one y range so the panels compare at a glance. Curves keep their colour across panels
/// by their position in each list; the legend is drawn once, in the first panel.
pub fn log_curve_panels(
    dir: &Path,
    name: &str,
    title: &str,
    y_label: &str,
    panels: &[(String, Vec<Curve>)],
) -> Result<()> {
    if panels.len() <= 1 {
        let curves = panels.first().map(|(_, c)| c.as_slice()).unwrap_or(&[]);
        return log_curves(dir, name, title, y_label, curves);
    }
    let columns = 3.min(panels.len());
    let rows = panels.len().div_ceil(columns);
    let fig = Figure {
        columns,
        share_y: true,
        title: title.to_string(),
        height: (420 * rows as u32).max(900),
        // One legend, below the panels (outside them): the colours are the same in every panel.
        legend: panels.first().map(|(c, curves)| curves_panel(c.clone(), y_label, curves).legend).unwrap_or_default(),
        panels: panels
            .iter()
            .map(|(caption, curves)| {
                let mut panel = curves_panel(caption.clone(), y_label, curves);
                panel.legend.clear();
                panel
            })
            .collect(),
    };
    save(dir, name, &fig)
}

/// Curves of `(x, y)` points on linear axes against `x_label`, with a dashed horizontal line at `level`
/// (`<name>.{svg,png}`), e.g. the per-harmonic contraction of `nmp-ilc analyze` with the line 1.
pub fn line_curves(
    dir: &Path,
    name: &str,
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[Curve],
    level: f64,
) -> Result<()> {
    let mut panel = curves_panel(String::new(), y_label, curves);
    panel.log_y = false;
    panel.iteration_axis = false;
    panel.x_desc = x_label.to_string();
    let (lo, hi) = curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.0))
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    if lo < hi {
        panel.series.push(Series::line(vec![(lo, level), (hi, level)], REFERENCE, 2).dashed());
        panel.legend.push((format!("{level}"), Glyph::Line { color: REFERENCE, width: 2, dashed: true }));
    }
    let fig = Figure {
        columns: 1,
        share_y: false,
        title: title.to_string(),
        height: 900,
        panels: vec![panel],
        legend: vec![],
    };
    save(dir, name, &fig)
}

/// A log-y panel of curves against the iteration, a palette colour each, a cross where a curve stopped.
fn curves_panel(caption: String, y_label: &str, curves: &[Curve]) -> Panel {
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
        // Curves that overlap stay apart: the dash alternates from curve to curve, the marker shape every two
        // (so the Fig. 9 corners that differ only in m_p, two apart, differ in marker and colour).
        let dashed = i % 2 == 1;
        let mark = if (i / 2) % 2 == 1 { Mark::Cross } else { Mark::Circle };
        series.push(Series { marker, mark, dashed, end_cross: c.stopped, ..Series::line(pts, color, 2) });
        legend.push((c.label.clone(), Glyph::LineMarker { color, marker, mark, dashed }));
    }
    if curves.iter().any(|c| c.stopped) {
        legend.push(("diverged: stopped here".to_string(), Glyph::Cross(REFERENCE)));
    }
    Panel {
        caption,
        x_desc: "iteration".to_string(),
        y_desc: y_label.to_string(),
        log_y: true,
        iteration_axis: true,
        series,
        legend,
        ..Panel::time()
    }
}

#[cfg(test)]
mod tests {
    use super::sweep::{log_histogram, sweep_figures};
    use super::*;
    use crate::output::layout::{Frame, LinearTicks, fmt_iteration, fmt_log, pixel_envelope};
    use nmp_ilc_config::history::{PlantLabels, ReferenceSeries, WholeRun};
    use std::fs;

    /// The cart-pole's labels (the names of the paper's figures), as a run of the paper preset makes them.
    fn cart_pole_labels() -> PlantLabels {
        nmp_ilc_config::report::plant_labels(&nmp_ilc_config::config::preset("paper").expect("the paper preset"))
    }

    fn synthetic(iterations: usize, whole: usize) -> RunHistory {
        let h = 0.01;
        let n = 200;
        let period = n as f64 * h;
        let w = 2.0 * std::f64::consts::PI / period;
        let mut reference = ReferenceSeries::default();
        for i in 0..=n {
            let t = i as f64 * h;
            reference.t_s.push(t);
            reference.position.push(0.1 * (w * t).sin());
            reference.velocity.push(0.1 * w * (w * t).cos());
            reference.acceleration.push(-0.1 * w * w * (w * t).sin());
        }
        let mut hist = RunHistory::new(reference, cart_pole_labels());
        for k in 0..iterations {
            let a = 0.5f64.powi(k as i32);
            let mut tr = IterationTrace {
                metrics: Some(nmp_ilc::IterationMetrics {
                    iteration: k,
                    error_rms: if k == 2 { 0.0 } else { 0.05 * a },
                    redefined_error_rms: 0.3 * a,
                    error_max: 0.1 * a,
                    excursion_max: 0.1,
                    input_max: 1.0,
                    feedforward_rms: 1.0,
                    psi_rms: a,
                    saturated_fraction: 0.0,
                    channels: 1,
                    error_rms_outputs: [0.0; 8],
                }),
                states: vec![Vec::new(); 4],
                eps: vec![Vec::new()],
                channels: 1,
                ..IterationTrace::default()
            };
            for i in 0..n {
                let t = i as f64 * h;
                let e = a * 0.05 * (3.0 * w * t).sin();
                tr.t_s.push(t);
                tr.states[0].push(0.1 * (w * t).sin() + e);
                tr.states[1].push(0.1 * w * (w * t).cos() + 3.0 * w * e);
                tr.states[2].push(-0.05 * (w * t).sin());
                tr.states[3].push(-0.05 * w * (w * t).cos());
                tr.e_y.push(e);
                tr.x_e.push(e);
                tr.u.push((w * t).sin());
                tr.v.push((1.0 - a) * (w * t).sin());
                tr.psi.push(e);
                tr.eps[0].push(a * (w * t).cos());
            }
            hist.iterations.push(tr);
        }
        let mut run = WholeRun::default();
        for i in 0..whole {
            let t = i as f64 * h;
            let e = 0.1 * (-t / 20.0).exp() * (w * t).sin() + if i == whole / 2 { 0.05 } else { 0.0 };
            run.t_s.push(t);
            run.x_e.push(e);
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

    const ALL: [&str; 7] = [
        "fig4-reference",
        "fig5-error",
        "fig6-cart",
        "fig7-pendulum",
        "fig8-inversion-feedforward",
        "fig-input",
        "convergence",
    ];

    #[test]
    fn write_all_writes_fourteen_files() {
        let dir = tempfile::tempdir().unwrap();
        write_all(dir.path(), &synthetic(5, 20_000)).unwrap();
        check_dir(dir.path(), &ALL);
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 14);
        let svg = fs::metadata(dir.path().join("fig5-error.svg")).unwrap().len();
        assert!(svg < 1_000_000, "fig5-error.svg is {svg} bytes");
    }

    #[test]
    fn degenerate_histories_still_draw() {
        let dir = tempfile::tempdir().unwrap();
        write_all(dir.path(), &RunHistory::new(ReferenceSeries::default(), cart_pole_labels())).unwrap();
        check_dir(dir.path(), &ALL);
        let plain = tempfile::tempdir().unwrap();
        write_all(plain.path(), &RunHistory::default()).unwrap();
        check_dir(plain.path(), &["fig6-output", "fig7-states"]);
        let one = tempfile::tempdir().unwrap();
        let mut h = synthetic(1, 10);
        let tr = &mut h.iterations[0];
        tr.x_e[3] = f64::NAN;
        tr.states[1][4] = f64::INFINITY;
        tr.states[2].iter_mut().enumerate().for_each(|(i, v)| *v = if i % 2 == 0 { 1e300 } else { -1e300 });
        tr.states[3].iter_mut().enumerate().for_each(|(i, v)| *v = 1.0 + i as f64 * 1e-17);
        tr.eps[0].iter_mut().for_each(|v| *v = 0.0);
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

    /// `n` pseudo-random sweep samples: the error grows away from the nominal plant, and the samples far
    /// from it diverge (about 1 in 12).
    fn sweep_samples(n: usize) -> Vec<SweepPoint> {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| {
                let l = 0.7 + 0.6 * uniform();
                let mc = 0.8 + 0.4 * uniform();
                let mismatch = (l - 1.0).abs() + 0.5 * (mc - 1.0).abs();
                let diverged = mismatch > 0.26 && uniform() < 0.7;
                let xe = 1e-6 * (14.0 * mismatch).exp() * 10f64.powf(1.5 * uniform());
                SweepPoint { final_error_rms: if diverged { f64::INFINITY } else { xe }, ratios: vec![l, mc], diverged }
            })
            .collect()
    }

    const SWEEP: [&str; 2] = ["sweep-histogram", "sweep-scatter"];

    #[test]
    fn sweep_figures_write_four_files() {
        let dir = tempfile::tempdir().unwrap();
        let points = sweep_samples(200);
        let diverged = points.iter().filter(|p| p.diverged).count();
        assert!(diverged > 0 && diverged < 100, "{diverged} diverged");
        sweep_figures(dir.path(), &points).unwrap();
        check_dir(dir.path(), &SWEEP);
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 4);
        let svg = fs::read_to_string(dir.path().join("sweep-histogram.svg")).unwrap();
        assert!(svg.contains(&format!("{diverged} of 200 diverged")));
    }

    #[test]
    fn degenerate_sweeps_still_draw() {
        let point = |x: f64, diverged: bool| SweepPoint { final_error_rms: x, ratios: vec![1.0, 1.0], diverged };
        let cases: Vec<Vec<SweepPoint>> = vec![
            Vec::new(),
            vec![point(1e-4, false)],
            vec![point(f64::NAN, true), point(1e300, true)],
            vec![point(3e-5, false); 50],
            vec![point(f64::NAN, false), point(f64::INFINITY, false), point(0.0, false), point(-1.0, false)],
            vec![point(1e-300, false), point(1e300, false), point(f64::MIN_POSITIVE, false), point(1.0, true)],
            vec![SweepPoint { ratios: vec![f64::NAN, f64::INFINITY], ..point(1e-3, false) }],
            vec![SweepPoint { ratios: Vec::new(), ..point(1e-3, false) }],
        ];
        for points in cases {
            let dir = tempfile::tempdir().unwrap();
            sweep_figures(dir.path(), &points).unwrap();
            check_dir(dir.path(), &SWEEP);
        }
    }

    #[test]
    #[allow(clippy::float_cmp)] // exact values, set by the test
    fn log_histogram_bins() {
        let h = log_histogram(&[1e-3, 1.5e-3, 9.9e-3, 1e-2, f64::NAN, 0.0, -1.0, f64::INFINITY]);
        assert_eq!(h.per_decade, 5.0);
        assert_eq!(h.bins.len(), 6);
        assert_eq!(h.bins.iter().map(|b| b.2).collect::<Vec<_>>(), [2, 0, 0, 0, 1, 1]);
        assert!((h.bins[0].0 - 1e-3).abs() < 1e-15 && (h.bins[5].1 / 10f64.powf(-1.8) - 1.0).abs() < 1e-12);
        let one = log_histogram(&[2e-4; 3]);
        assert_eq!(one.bins.len(), 1);
        assert_eq!(one.bins[0].2, 3);
        assert!(log_histogram(&[]).bins.is_empty());
        let wide = log_histogram(&[1e-300, 1e300]);
        assert!(wide.bins.len() <= 61 && wide.per_decade < 1.0);
        assert_eq!(wide.bins.iter().map(|b| b.2).sum::<usize>(), 2);
    }

    #[test]
    #[allow(clippy::float_cmp)] // exact values, set by the test
    fn envelopes_keep_spikes() {
        let pts: Vec<(f64, f64)> = (0..100_000).map(|i| (i as f64, if i == 54_321 { 9.0 } else { 0.0 })).collect();
        let e = envelope(&pts, 2000);
        assert!(e.len() <= 4000);
        assert!(e.iter().any(|q| q.1 == 9.0));
        let f = Frame { x0: 0.0, x1: 100_000.0, t0: -1.0, t1: 10.0, w: 1000.0, h: 300.0, log: false, log_x: false };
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
