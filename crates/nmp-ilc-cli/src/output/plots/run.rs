//! The figures of a run, one set for every plant, labelled from its [`PlantLabels`]: `fig4-reference` (every
//! output's reference and its two derivatives), `fig5-error` (x_e, e_y and the RMS of every period over the
//! whole run), `fig6-<outputs>` (the tracked outputs, and the states that are their rates, with references),
//! `fig7-<states>` (the other states), `fig8-inversion-feedforward` (every component eps_i of the stable
//! inversion and the feedforward v), `fig-input` (the applied u and max |u|), `convergence`. The names of
//! fig6 and fig7 and whether the titles carry the paper's figure numbers come from the labels (the
//! cart-pole's: `fig6-cart`, `fig7-pendulum`, "Fig. N"; otherwise `fig6-output`, `fig7-states`).

use super::*;
use nmp_ilc_config::history::PlantLabels;

/// ` [unit]`, or nothing for an unknown unit.
pub(super) fn unit(u: &str) -> String {
    if u.is_empty() { String::new() } else { format!(" [{u}]") }
}

/// A unit per second (`m/s`; empty stays empty).
fn per_second(u: &str) -> String {
    if u.is_empty() { String::new() } else { format!("{u}/s") }
}

/// A unit per second squared.
fn per_second2(u: &str) -> String {
    if u.is_empty() { String::new() } else { format!("{u}/s²") }
}

/// Whether `s` is a plain name (letters, digits, `_`), which a suffix can follow without parentheses.
fn plain(s: &str) -> bool {
    !s.is_empty() && s.chars().all(|c| c.is_alphanumeric() || c == '_')
}

/// The desired value of `output`: `x_d` for a name, `(x1 - x2)_d` for an expression.
pub(super) fn desired(output: &str) -> String {
    if plain(output) { format!("{output}_d") } else { format!("({output})_d") }
}

/// Channel `j` of `m` interleaved values.
fn pick(x: &[f64], m: usize, j: usize) -> Vec<f64> {
    x.iter().skip(j).step_by(m.max(1)).copied().collect()
}

fn title(l: &PlantLabels, number: u32, text: &str) -> String {
    if l.figures.numbered { format!("Fig. {number}  {text}") } else { text.to_string() }
}

fn figure(title: String, columns: usize, height: u32, panels: Vec<Panel>, legend: Vec<(String, Glyph)>) -> Figure {
    Figure { title, columns, share_y: false, height, panels, legend }
}

/// The height of a figure of `rows` stacked panels (at least `min`).
fn stacked(rows: usize, per_row: u32, min: u32) -> u32 {
    (per_row * rows as u32).max(min)
}

/// Writes every figure of a run into `dir` (created if missing), each as `.svg` and `.png`.
pub fn write_all(dir: &Path, h: &RunHistory) -> Result<()> {
    let l = &h.labels;
    fig4_reference(dir, h, l)?;
    fig5_error(dir, h, l)?;
    fig6_outputs(dir, h, l)?;
    fig7_states(dir, h, l)?;
    fig8_inversion_feedforward(dir, h, l)?;
    fig_input(dir, h, l)?;
    convergence(dir, h, l)
}

/// The file names [`write_all`] writes for `labels` (without extension).
pub fn figure_names(l: &PlantLabels) -> Vec<String> {
    vec![
        "fig4-reference".into(),
        "fig5-error".into(),
        format!("fig6-{}", l.figures.outputs),
        format!("fig7-{}", l.figures.states),
        "fig8-inversion-feedforward".into(),
        "fig-input".into(),
        "convergence".into(),
    ]
}

fn about(l: &PlantLabels) -> &'static str {
    if l.figures.about_equilibrium { " (about the equilibrium)" } else { "" }
}

/// Fig. 4: the desired trajectory of every output and its two derivatives over one period, an output per
/// column.
fn fig4_reference(dir: &Path, h: &RunHistory, l: &PlantLabels) -> Result<()> {
    let r = &h.reference;
    let m = h.channels();
    let x_range = time_range(&r.t_s);
    let mut panels = Vec::with_capacity(3 * m);
    for (d, values) in [&r.position, &r.velocity, &r.acceleration].into_iter().enumerate() {
        for j in 0..m {
            let (p, u) = (l.output_expression(j), l.output_unit_of(j));
            let pd = desired(&p);
            let (caption, y_desc) = match d {
                0 => (format!("Desired {p}{}", about(l)), format!("{pd}{}", unit(u))),
                1 => (format!("Its rate {pd}'"), format!("{pd}'{}", unit(&per_second(u)))),
                _ => (format!("Its second derivative {pd}''"), format!("{pd}''{}", unit(&per_second2(u)))),
            };
            panels.push(Panel {
                caption,
                y_desc,
                x_range,
                series: vec![Series::line(points(&r.t_s, &pick(values, m, j)), PALETTE[j % PALETTE.len()], 3)],
                ..Panel::time()
            });
        }
    }
    let what = if m > 1 { "Desired outputs" } else { "Desired trajectory" };
    let t = title(l, 4, &format!("{what} over one period (T = {} s)", fmt_short(period(h))));
    save(dir, "fig4-reference", &figure(t, m, 1300, panels, Vec::new()))
}

/// Fig. 5: x_e and e_y over the whole run (a min/max envelope) and the RMS of x_e over every period (log
/// axis), an output per column.
fn fig5_error(dir: &Path, h: &RunHistory, l: &PlantLabels) -> Result<()> {
    let w = &h.whole_run;
    let m = h.channels();
    let x_range = time_range(&w.t_s);
    let whole = |caption: String, y_desc: String, y: &[f64]| Panel {
        caption,
        y_desc,
        x_range,
        series: vec![Series::line(envelope(&points(&w.t_s, y), WHOLE_RUN_BUCKETS), PALETTE[0], 2)],
        ..Panel::time()
    };
    let of = |j: usize| if m > 1 { format!(" of {}", l.output_expression(j)) } else { String::new() };
    let mut panels = Vec::with_capacity(3 * m);
    for j in 0..m {
        let p = l.output_expression(j);
        let caption = format!("Tracking error x_e = {p} − {}", desired(&p));
        panels.push(whole(caption, format!("x_e{}", unit(l.output_unit_of(j))), &pick(&w.x_e, m, j)));
    }
    for j in 0..m {
        let caption = format!("Redefined-output error e_y = y − y_d{}", of(j));
        panels.push(whole(caption, format!("e_y{}", unit(&l.redefined_error_unit)), &pick(&w.e_y, m, j)));
    }
    for j in 0..m {
        let caption = format!("Per-period RMS ‖x_e‖{} of every period (log axis)", of(j));
        let y_desc = format!("‖x_e‖ per period{}", unit(l.output_unit_of(j)));
        panels.push(per_period_panel(h, &pick(&w.x_e, m, j), &caption, &y_desc));
    }
    let t = title(l, 5, &format!("Tracking errors over the whole run ({})", plural(h.iterations.len(), "iteration")));
    save(dir, "fig5-error", &figure(t, m, 1300, panels, Vec::new()))
}

/// Fig. 6: every tracked output per iteration with its reference, and where its rate is a state, that rate
/// with the reference's rate.
fn fig6_outputs(dir: &Path, h: &RunHistory, l: &PlantLabels) -> Result<()> {
    let r = &h.reference;
    let m = h.channels();
    let mut panels = Vec::new();
    let caption_of = |i: usize, fallback: String| match l.figures.state_captions.get(i) {
        Some(c) if !c.is_empty() => format!("{c} {}", l.state_name(i)),
        _ => fallback,
    };
    for j in 0..m {
        let (p, u) = (l.output_expression(j), l.output_unit_of(j));
        let p_d = pick(&r.position, m, j);
        let caption = match l.output_states.get(j).copied().flatten() {
            Some(i) => caption_of(i, format!("{p}{}", about(l))),
            None => format!("{p}{}", about(l)),
        };
        // The tracked output about its equilibrium: x_e + p_d.
        let output = |tr: &IterationTrace| pick(&tr.x_e, m, j).iter().zip(&p_d).map(|(e, d)| e + d).collect();
        panels.push(iteration_panel(h, &caption, &format!("{p}{}", unit(u)), &output, Some(p_d.clone())));
        if let Some(i) = l.rate_states.get(j).copied().flatten() {
            let name = l.state_name(i);
            let rate_unit = if l.state_unit(i).is_empty() { per_second(u) } else { l.state_unit(i).to_string() };
            let caption = caption_of(i, format!("Rate {name} of {p}"));
            let rate = |tr: &IterationTrace| tr.states.get(i).cloned().unwrap_or_default();
            let y_desc = format!("{name}{}", unit(&rate_unit));
            panels.push(iteration_panel(h, &caption, &y_desc, &rate, Some(pick(&r.velocity, m, j))));
        }
    }
    let rows = panels.len();
    let t = title(l, 6, &l.figures.outputs_title);
    let fig = figure(t, 1, stacked(rows, 420, 1000), panels, iteration_legend(h, true));
    save(dir, &format!("fig6-{}", l.figures.outputs), &fig)
}

/// Fig. 7: the states fig6 does not show (all of them if it shows every one), the first 8, per iteration.
fn fig7_states(dir: &Path, h: &RunHistory, l: &PlantLabels) -> Result<()> {
    let states = h.state_count().max(l.state_names.len());
    let in_fig6 = |i: usize| l.output_states.contains(&Some(i)) || l.rate_states.contains(&Some(i));
    let mut shown: Vec<usize> = (0..states).filter(|&i| !in_fig6(i)).collect();
    if shown.is_empty() {
        shown = (0..states).collect();
    }
    shown.truncate(8);
    let panels: Vec<Panel> = shown
        .iter()
        .map(|&i| {
            let name = l.state_name(i);
            let caption = match l.figures.state_captions.get(i) {
                Some(c) if !c.is_empty() => format!("{c} {name}"),
                _ => name.clone(),
            };
            let signal = |tr: &IterationTrace| tr.states.get(i).cloned().unwrap_or_default();
            iteration_panel(h, &caption, &format!("{name}{}", unit(l.state_unit(i))), &signal, None)
        })
        .collect();
    let columns = if panels.len() > 3 { 2 } else { 1 };
    let rows = panels.len().div_ceil(columns).max(1);
    let t = title(l, 7, &l.figures.states_title);
    let fig = figure(t, columns, stacked(rows, 380, 1000), panels, iteration_legend(h, false));
    save(dir, &format!("fig7-{}", l.figures.states), &fig)
}

/// Fig. 8: every component of the stable inversion, then the feedforward of every input, per iteration.
fn fig8_inversion_feedforward(dir: &Path, h: &RunHistory, l: &PlantLabels) -> Result<()> {
    let m = h.channels();
    let mut panels = Vec::new();
    for c in 0..h.eps_components() {
        let caption = format!("Stable inversion eps_{} (bounded, T-periodic)", c + 1);
        let signal = |tr: &IterationTrace| tr.eps.get(c).cloned().unwrap_or_default();
        panels.push(iteration_panel(h, &caption, &format!("eps_{}", c + 1), &signal, None));
    }
    for j in 0..m {
        let (caption, name) = if m > 1 {
            (format!("Feedforward input v of {}", l.input_name(j)), format!("v_{}", l.input_name(j)))
        } else {
            ("Feedforward input v".to_string(), "v".to_string())
        };
        let signal = |tr: &IterationTrace| pick(&tr.v, m, j);
        panels.push(iteration_panel(h, &caption, &format!("{name}{}", unit(l.input_unit_of(j))), &signal, None));
    }
    let rows = panels.len();
    let t = title(l, 8, "Stable inversion and feedforward input per iteration");
    let fig = figure(t, 1, stacked(rows, 420, 1000), panels, iteration_legend(h, false));
    save(dir, "fig8-inversion-feedforward", &fig)
}

/// The applied input of every input per iteration (what to check against the actuator limit), and max |u|
/// per iteration.
fn fig_input(dir: &Path, h: &RunHistory, l: &PlantLabels) -> Result<()> {
    let m = h.channels();
    let mut panels: Vec<Panel> = (0..m)
        .map(|j| {
            let name = if m > 1 { l.input_name(j) } else { "u".to_string() };
            let caption = format!("Applied input {name} over the recorded period");
            let signal = |tr: &IterationTrace| pick(&tr.u, m, j);
            iteration_panel(h, &caption, &format!("{name}{}", unit(l.input_unit_of(j))), &signal, None)
        })
        .collect();
    let metrics: Vec<_> = h.iterations.iter().filter_map(|t| t.metrics).collect();
    let common = nmp_ilc_config::report::Units::from_labels(l).input.unwrap_or_default();
    let what = if m > 1 { "max |u_j| over the inputs" } else { "max |u|" };
    let mut max_u = curves_panel(
        format!("{what} over the recorded period, per iteration"),
        &format!("max |u|{}", unit(&common)),
        &[Curve {
            label: "max |u|".to_string(),
            points: metrics.iter().map(|m| (m.iteration as f64, m.input_max)).collect(),
            stopped: false,
        }],
    );
    max_u.log_y = false;
    max_u.legend.clear();
    panels.push(max_u);
    let rows = panels.len();
    let text = if m > 1 {
        "Applied inputs u = u_sf + v per iteration (check them against the actuator limits)"
    } else {
        "Applied input u = u_sf + v per iteration (check it against the actuator limit)"
    };
    let fig = figure(text.to_string(), 1, stacked(rows, 420, 1000), panels, iteration_legend(h, false));
    save(dir, "fig-input", &fig)
}

/// The RMS of `x_e` (one channel of the whole run) over each period, at the period's mid time, on a log axis.
fn per_period_panel(h: &RunHistory, x_e: &[f64], caption: &str, y_desc: &str) -> Panel {
    let w = &h.whole_run;
    let n = h.reference.t_s.len().saturating_sub(1).max(1);
    let pts: Vec<(f64, f64)> = x_e
        .chunks(n)
        .zip(w.t_s.chunks(n))
        .map(|(x, t)| {
            let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
            ((t[0] + t[t.len() - 1]) / 2.0, rms)
        })
        .filter(|&(t, y)| t.is_finite() && y.is_finite() && y > 0.0)
        .collect();
    let marker = if pts.len() > 100 { 2 } else { 4 };
    Panel {
        caption: caption.to_string(),
        y_desc: y_desc.to_string(),
        x_range: time_range(&w.t_s),
        log_y: true,
        series: vec![Series { marker, ..Series::line(pts, PALETTE[0], 2) }],
        ..Panel::time()
    }
}

/// ||x_e||_T (of all outputs, and of each with m > 1) and ||e_y||_T per iteration on a log axis.
fn convergence(dir: &Path, h: &RunHistory, l: &PlantLabels) -> Result<()> {
    let m = h.channels();
    let metrics: Vec<_> = h.iterations.iter().filter_map(|t| t.metrics).collect();
    let curve = |label: String, f: &dyn Fn(&nmp_ilc::IterationMetrics) -> f64| Curve {
        label,
        points: metrics.iter().map(|mm| (mm.iteration as f64, f(mm))).collect(),
        stopped: false,
    };
    let units = nmp_ilc_config::report::Units::from_labels(l);
    let all = if m > 1 { " (all outputs)" } else { "" };
    let mut curves =
        vec![curve(format!("‖x_e‖_T{all}{}", unit(&units.error.unwrap_or_default())), &|mm| mm.error_rms)];
    for j in (0..m).filter(|_| m > 1) {
        let label = format!("‖x_e‖_T of {}{}", l.output_expression(j), unit(l.output_unit_of(j)));
        curves.push(curve(label, &move |mm| mm.error_rms_output(j)));
    }
    curves.push(curve(format!("‖e_y‖_T{}", unit(&l.redefined_error_unit)), &|mm| mm.redefined_error_rms));
    log_curves(dir, "convergence", "Convergence: RMS errors over the recorded period", "RMS over one period", &curves)
}
