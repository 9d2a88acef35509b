//! `nmp-ilc robustness`: Fig. 9 at every corner, the nominal case and the corners of the uncertain parameters
//! at +-spread, in parallel; its tables, config and figure.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use nmp_ilc::campaign::Outcome;
use nmp_ilc::{NoObserver, RunReport};
use rayon::prelude::*;

use super::cases::{CampaignOptions, campaign_cases, finite, opt, outcome_text, ratio_columns, table_number};
use crate::commands::Source;
use crate::output::{self, ITERATION_COLUMNS, iteration_row, num, plots};
use nmp_ilc_config::Failure;

/// `nmp-ilc robustness`.
#[derive(Debug, Args)]
pub struct RobustnessArgs {
    #[command(flatten)]
    pub source: Source,
    #[command(flatten)]
    pub options: CampaignOptions,
    /// Output folder (default `results/<name>-robustness`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// The preset `robustness` starts from when --preset is not given (Fig. 9), with or without a config file.
pub const ROBUSTNESS_PRESET: &str = "paper-fig9";

/// The help of `robustness` names its own default preset (the shared [`Source`] says `paper`).
pub fn robustness_help(cmd: clap::Command) -> clap::Command {
    cmd.mut_arg("preset", |a| a.help(format!("A named preset (default `{ROBUSTNESS_PRESET}`)"))).mut_arg(
        "config",
        |a| {
            a.help(format!(
                "A TOML config file; its keys override the preset (`{ROBUSTNESS_PRESET}` when --preset is not given)"
            ))
        },
    )
}

pub fn robustness(args: &RobustnessArgs) -> Result<(), Failure> {
    let mut source = args.source.clone();
    if source.preset.is_none() {
        source.preset = Some(ROBUSTNESS_PRESET.into());
    }
    let (setup, name) = source.resolve()?;
    let setup = args.options.with_stop_below(setup)?;
    args.options.check()?;
    let spread = args.options.spread_for(&setup);
    let cases = campaign_cases(&setup, spread, true, args.options.growth_factor_for(&setup))?;
    let out = args.out.clone().unwrap_or_else(|| Path::new("results").join(format!("{name}-robustness")));
    let folder = output::OutputDir::lock(&out)?;
    let parameters = setup.robust_parameters();
    say!(
        "nmp-ilc robustness: {name}, law {}, {} cases (nominal + {} corners of {} at +-{:.0} %), {} iterations each -> {}",
        setup.law,
        cases.len(),
        cases.len() - 1,
        parameters.join(", "),
        100.0 * spread,
        setup.simulation.iterations,
        out.display()
    );
    let start = Instant::now();
    let reports: Vec<RunReport> =
        cases.par_iter().map(|c| c.setup.run(&mut NoObserver).map_err(Failure::from)).collect::<Result<_, _>>()?;
    let wall_s = start.elapsed().as_secs_f64();

    let ratio_names = ratio_columns(&setup, &cases[0].ratios);
    let mut header: Vec<&str> = vec!["case"];
    header.extend(ratio_names.iter().map(String::as_str));
    header.extend(ITERATION_COLUMNS);
    let rows = cases.iter().zip(&reports).flat_map(|(c, r)| {
        r.iterations.iter().map(move |m| {
            let mut row = vec![c.name.clone()];
            row.extend(c.ratios.iter().map(|x| num(x.1)));
            row.extend(iteration_row(m));
            row
        })
    });
    output::write_csv(&out.join("robustness.csv"), &header, rows)?;
    let outcomes: Vec<Outcome> = reports.iter().map(Outcome::from).collect();
    let mut summary_header: Vec<&str> = vec!["case"];
    summary_header.extend(ratio_names.iter().map(String::as_str));
    summary_header.extend([
        "final_error_rms",
        "min_error_rms",
        "min_iteration",
        "diverged",
        "stopped_iteration",
        "reason",
        "converged_iteration",
    ]);
    let summary_rows = cases.iter().zip(&outcomes).map(|(c, o)| {
        let mut row = vec![c.name.clone()];
        row.extend(c.ratios.iter().map(|x| num(x.1)));
        row.extend([
            finite(o.final_error_rms),
            finite(o.min_error_rms),
            if o.iterations == 0 { String::new() } else { o.min_iteration.to_string() },
            o.diverged.to_string(),
            opt(o.stopped_iteration),
            o.reason.clone().unwrap_or_default(),
            opt(o.converged_iteration),
        ]);
        row
    });
    output::write_csv(&out.join("robustness-summary.csv"), &summary_header, summary_rows)?;
    let resolved = &cases[0].setup;
    output::write_atomic(&out.join("config.toml"), nmp_ilc_config::config::to_toml(resolved, &name).as_bytes())?;
    let mut curves: Vec<plots::Curve> = cases
        .iter()
        .zip(&reports)
        .map(|(c, r)| plots::Curve {
            label: c.name.clone(),
            points: r.iterations.iter().map(|m| (m.iteration as f64, m.error_rms)).collect(),
            stopped: r.diverged(),
        })
        .collect();
    // Cases whose errors coincide within 5 % (the paper's m_p +- corners: m_p barely moves the loop) would hide each
    // other: each group is drawn side by side, its curves shifted by 0.15 iteration apart, and the caption
    // says so.
    let groups = plots::coinciding(&curves, 0.05);
    for group in &groups {
        let mid = (group.len() - 1) as f64 / 2.0;
        for (g, &i) in group.iter().enumerate() {
            let shift = 0.15 * (g as f64 - mid);
            curves[i].points.iter_mut().for_each(|p| p.0 += shift);
        }
    }
    let caption = if groups.is_empty() {
        String::new()
    } else {
        let example = groups[0].iter().map(|&i| curves[i].label.as_str()).collect::<Vec<_>>().join(" = ");
        let what = if groups.len() == 1 {
            "1 group of cases".to_string()
        } else {
            format!("{} groups of cases", groups.len())
        };
        format!("{what} coincide within 5 % (as {example}): drawn 0.15 iteration apart")
    };
    let unit = nmp_ilc_config::config::bracketed(&setup.output_unit());
    plots::log_curves_captioned(
        &out,
        "fig9-robustness",
        &format!("||x_e||_T per iteration, true {} at +-{:.0} % ({name})", parameters.join(", "), 100.0 * spread),
        &caption,
        &format!("||x_e||_T{unit}"),
        &curves,
    )?;
    folder.finish()?;

    let mut head = format!("{:<24}", "case");
    for p in &parameters {
        head.push_str(&format!(" {p:>6}"));
    }
    say!("{head} {:>12} {:>12} {:>5}  outcome", format!("final{unit}"), format!("min{unit}"), "at k");
    for (c, o) in cases.iter().zip(&outcomes) {
        let mut line = format!("{:<24}", c.name);
        for (_, r) in &c.ratios {
            line.push_str(&format!(" {r:>6.2}"));
        }
        say!(
            "{line} {:>12} {:>12} {:>5}  {}",
            table_number(o.final_error_rms),
            table_number(o.min_error_rms),
            if o.iterations == 0 { "-".to_string() } else { o.min_iteration.to_string() },
            outcome_text(o)
        );
    }
    let diverged = outcomes.iter().filter(|o| o.diverged).count();
    say!("---\n{diverged} of {} cases diverged; wall time {:.2} s; results in {}", cases.len(), wall_s, out.display());
    Ok(())
}
