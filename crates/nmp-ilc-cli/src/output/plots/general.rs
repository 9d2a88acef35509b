//! The figures of a general plant, with its names and units.

use super::*;
use nmp_ilc_config::history::PlantLabels;

fn unit(u: &str) -> String {
    if u.is_empty() { String::new() } else { format!(" [{u}]") }
}

/// `fig7-states`: every state (the first 8) per iteration.
pub fn fig7_states(dir: &Path, h: &RunHistory, l: &PlantLabels) -> Result<()> {
    let shown = l.state_names.len().min(8);
    let panels = (0..shown)
        .map(|j| {
            let mut one = h.clone();
            for tr in &mut one.iterations {
                tr.x_c_m = tr.states.get(j).cloned().unwrap_or_default();
            }
            iteration_panel(&one, &l.state_names[j], &l.state_names[j], &|t| &t.x_c_m, None)
        })
        .collect();
    let fig = Figure {
        legend: Vec::new(),
        columns: if shown > 3 { 2 } else { 1 },
        share_y: false,
        title: "States per iteration".to_string(),
        height: (300 * shown.div_ceil(2) as u32).max(800),
        panels,
    };
    save(dir, "fig7-states", &fig)
}

/// `fig4-reference`, `fig5-error`, `fig6-output`, `fig7-states`, `fig8-inversion-feedforward`,
/// `convergence`.
pub fn write_all(dir: &Path, h: &RunHistory, l: &PlantLabels) -> Result<()> {
    let (p, ou, iu) = (&l.output, unit(&l.output_unit), unit(&l.input_unit));
    let r = &h.reference;
    let x_range = time_range(&r.t_s);
    let panel = |caption: String, y_desc: String, y: &[f64]| Panel {
        caption,
        y_desc,
        x_range,
        series: vec![Series::line(points(&r.t_s, y), PALETTE[0], 3)],
        ..Panel::time()
    };
    let fig = Figure {
        legend: Vec::new(),
        columns: 1,
        share_y: false,
        title: format!("Desired output {p} over one period (T = {} s)", fmt_short(period(h))),
        height: 1300,
        panels: vec![
            panel(format!("Desired {p} (about the equilibrium)"), format!("{p}_d{ou}"), &r.position_m),
            panel("Its rate".to_string(), format!("{p}_d'"), &r.velocity_m_s),
            panel("Its second derivative".to_string(), format!("{p}_d''"), &r.acceleration_m_s2),
        ],
    };
    save(dir, "fig4-reference", &fig)?;
    let w = &h.whole_run;
    let wx = time_range(&w.t_s);
    let wpanel = |caption: String, y_desc: String, y: &[f64]| Panel {
        caption,
        y_desc,
        x_range: wx,
        series: vec![Series::line(envelope(&points(&w.t_s, y), WHOLE_RUN_BUCKETS), PALETTE[0], 2)],
        ..Panel::time()
    };
    let fig = Figure {
        legend: Vec::new(),
        columns: 1,
        share_y: false,
        title: format!("Tracking errors over the whole run ({})", plural(h.iterations.len(), "iteration")),
        height: 1300,
        panels: vec![
            wpanel(format!("Output error x_e = {p} − {p}_d"), format!("x_e{ou}"), &w.x_e_m),
            wpanel("Redefined-output error e_y = y − y_d".into(), "e_y".into(), &w.e_y),
            per_period_panel(h, "Per-period RMS ‖x_e‖ of every period (log axis)", &format!("‖x_e‖ per period{ou}")),
        ],
    };
    save(dir, "fig5-error", &fig)?;
    // The tracked output itself: x_e + p_d.
    let mut with_output = h.clone();
    for tr in &mut with_output.iterations {
        tr.x_c_m = tr.x_e_m.iter().zip(&r.position_m).map(|(e, d)| e + d).collect();
    }
    let fig = Figure {
        legend: Vec::new(),
        columns: 1,
        share_y: false,
        title: format!("Tracked output {p} per iteration"),
        height: 800,
        panels: vec![iteration_panel(
            &with_output,
            &format!("{p} (about the equilibrium)"),
            &format!("{p}{ou}"),
            &|t| &t.x_c_m,
            Some((&format!("reference {p}_d"), &r.position_m)),
        )],
    };
    save(dir, "fig6-output", &fig)?;
    fig7_states(dir, h, l)?;
    let fig = Figure {
        legend: Vec::new(),
        columns: 1,
        share_y: false,
        title: "Stable inversion (top) and feedforward input (bottom) per iteration".to_string(),
        height: 1000,
        panels: vec![
            iteration_panel(h, "Stable inversion eps_1 (bounded, T-periodic)", "eps_1", &|t| &t.e_eta1, None),
            iteration_panel(h, "Feedforward input v", &format!("v{iu}"), &|t| &t.v_n, None),
        ],
    };
    save(dir, "fig8-inversion-feedforward", &fig)?;
    fig_input(dir, h, &iu)?;
    let metrics: Vec<_> = h.iterations.iter().filter_map(|t| t.metrics).collect();
    let curve = |label: String, f: fn(&nmp_ilc::IterationMetrics) -> f64| Curve {
        label,
        points: metrics.iter().map(|m| (m.iteration as f64, f(m))).collect(),
        stopped: false,
    };
    let curves = [curve(format!("‖x_e‖_T{ou}"), |m| m.error_rms), curve("‖e_y‖_T".into(), |m| m.redefined_error_rms)];
    log_curves(dir, "convergence", "Convergence: RMS errors over the recorded period", "RMS over one period", &curves)
}
