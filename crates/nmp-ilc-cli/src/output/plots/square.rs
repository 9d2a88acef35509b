//! The figures of a square plant with m > 1 tracked outputs: one panel per output (and per input).

use super::*;
use nmp_ilc_config::history::PlantLabels;

fn unit(u: &str) -> String {
    if u.is_empty() { String::new() } else { format!(" [{u}]") }
}

fn pick(x: &[f64], m: usize, j: usize) -> Vec<f64> {
    x.iter().skip(j).step_by(m.max(1)).copied().collect()
}

/// Channel j of `h` as a single-channel history (output j, input j).
fn channel(h: &RunHistory, m: usize, j: usize) -> RunHistory {
    let mut one = h.clone();
    let r = &mut one.reference;
    r.position_m = pick(&h.reference.position_m, m, j);
    r.velocity_m_s = pick(&h.reference.velocity_m_s, m, j);
    r.acceleration_m_s2 = pick(&h.reference.acceleration_m_s2, m, j);
    for (tr, src) in one.iterations.iter_mut().zip(&h.iterations) {
        tr.channels = 1;
        tr.x_e_m = pick(&src.x_e_m, m, j);
        tr.e_y = pick(&src.e_y, m, j);
        tr.u_n = pick(&src.u_n, m, j);
        tr.v_n = pick(&src.v_n, m, j);
        tr.psi = pick(&src.psi, m, j);
        tr.x_c_m = tr.x_e_m.iter().zip(&r.position_m).map(|(e, d)| e + d).collect();
    }
    one.whole_run.channels = 1;
    one.whole_run.x_e_m = pick(&h.whole_run.x_e_m, m, j);
    one.whole_run.e_y = pick(&h.whole_run.e_y, m, j);
    one
}

fn figure(title: String, panels: Vec<Panel>) -> Figure {
    let height = (420 * panels.len() as u32).max(800);
    Figure { legend: Vec::new(), columns: 1, share_y: false, title, height, panels }
}

/// `fig4-reference`, `fig5-error`, `fig6-output`, `fig7-states`, `fig8-inversion-feedforward`,
/// `fig-input`, `convergence`: one panel per output (per input for v and u).
pub fn write_all(dir: &Path, h: &RunHistory, l: &PlantLabels) -> Result<()> {
    let m = l.channels();
    let channels: Vec<RunHistory> = (0..m).map(|j| channel(h, m, j)).collect();
    let name = |j: usize| l.output_names.get(j).cloned().unwrap_or_else(|| format!("y{}", j + 1));
    let out_unit = |j: usize| unit(l.output_units.get(j).map_or("", String::as_str));
    let input = |j: usize| l.input_names.get(j).cloned().unwrap_or_else(|| format!("u{}", j + 1));
    let in_unit = |j: usize| unit(l.input_units.get(j).map_or("", String::as_str));
    let x_range = time_range(&h.reference.t_s);
    let panels = (0..m)
        .map(|j| {
            let r = &channels[j].reference;
            Panel {
                caption: format!("Desired {} (about the equilibrium)", name(j)),
                y_desc: format!("{}_d{}", name(j), out_unit(j)),
                x_range,
                series: vec![Series::line(points(&r.t_s, &r.position_m), PALETTE[j % PALETTE.len()], 3)],
                ..Panel::time()
            }
        })
        .collect();
    let title = format!("Desired outputs over one period (T = {} s)", fmt_short(period(h)));
    save(dir, "fig4-reference", &figure(title, panels))?;
    let wx = time_range(&h.whole_run.t_s);
    let mut panels = Vec::new();
    for (j, c) in channels.iter().enumerate() {
        let w = &c.whole_run;
        panels.push(Panel {
            caption: format!("Output error x_e = {0} − {0}_d", name(j)),
            y_desc: format!("x_e{}", out_unit(j)),
            x_range: wx,
            series: vec![Series::line(envelope(&points(&w.t_s, &w.x_e_m), WHOLE_RUN_BUCKETS), PALETTE[0], 2)],
            ..Panel::time()
        });
        panels.push(per_period_panel(
            c,
            &format!("Per-period RMS ‖x_e‖ of {} (log axis)", name(j)),
            &format!("‖x_e‖ per period{}", out_unit(j)),
        ));
    }
    let title = format!("Tracking errors over the whole run ({})", plural(h.iterations.len(), "iteration"));
    save(dir, "fig5-error", &figure(title, panels))?;
    let panels = (0..m)
        .map(|j| {
            let c = &channels[j];
            iteration_panel(
                c,
                &format!("{} (about the equilibrium)", name(j)),
                &format!("{}{}", name(j), out_unit(j)),
                &|t| &t.x_c_m,
                Some((&format!("reference {}_d", name(j)), &c.reference.position_m)),
            )
        })
        .collect();
    save(dir, "fig6-output", &figure("Tracked outputs per iteration".into(), panels))?;
    super::general::fig7_states(dir, h, l)?;
    let mut panels =
        vec![iteration_panel(h, "Stable inversion eps_1 (bounded, T-periodic)", "eps_1", &|t| &t.e_eta1, None)];
    panels.extend((0..m).map(|j| {
        iteration_panel(
            &channels[j],
            &format!("Feedforward input v of {}", input(j)),
            &format!("v_{}{}", input(j), in_unit(j)),
            &|t| &t.v_n,
            None,
        )
    }));
    save(dir, "fig8-inversion-feedforward", &figure("Stable inversion and feedforward per iteration".into(), panels))?;
    let panels = (0..m)
        .map(|j| {
            iteration_panel(
                &channels[j],
                &format!("Applied input {} over the recorded period", input(j)),
                &format!("{}{}", input(j), in_unit(j)),
                &|t| &t.u_n,
                None,
            )
        })
        .collect();
    let title = "Applied inputs u = u_sf + v per iteration (check them against the actuator limits)".into();
    save(dir, "fig-input", &figure(title, panels))?;
    let metrics: Vec<_> = h.iterations.iter().filter_map(|t| t.metrics).collect();
    let mut curves = vec![Curve {
        label: "‖x_e‖_T (all outputs)".into(),
        points: metrics.iter().map(|mm| (mm.iteration as f64, mm.error_rms)).collect(),
        stopped: false,
    }];
    curves.extend((0..m).map(|j| Curve {
        label: format!("‖x_e‖_T of {}{}", name(j), out_unit(j)),
        points: metrics.iter().map(|mm| (mm.iteration as f64, mm.error_rms_output(j))).collect(),
        stopped: false,
    }));
    curves.push(Curve {
        label: "‖e_y‖_T".into(),
        points: metrics.iter().map(|mm| (mm.iteration as f64, mm.redefined_error_rms)).collect(),
        stopped: false,
    });
    log_curves(dir, "convergence", "Convergence: RMS errors over the recorded period", "RMS over one period", &curves)
}
