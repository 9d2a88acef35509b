//! `nmp-ilc compare`: learning laws side by side, on the case and optionally its +-spread corners.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::anyhow;
use clap::Args;
use nmp_ilc::campaign::Outcome;
use nmp_ilc::{LawSpec, NoObserver, RunReport};
use rayon::prelude::*;

use crate::campaigns::{CampaignOptions, finite, opt, outcome_text};
use crate::commands::Source;
use crate::output::{self, ITERATION_COLUMNS, iteration_row, num, plots};
use nmp_ilc_config::Failure;

/// `nmp-ilc compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    #[command(flatten)]
    pub source: Source,
    /// Comma-separated laws (default: all): none, naive, paper, model-inverse, harmonic-inverse, harmonic-newton,
    /// norm-optimal, gradient, q-filtered, model-free.
    #[arg(long, value_name = "A,B,...", value_delimiter = ',')]
    pub laws: Option<Vec<String>>,
    /// Also run the corners of the true plant's uncertain parameters at +-spread (`[robustness] parameters`;
    /// the cart-pole's 8 corners of m_c, m_p, l).
    #[arg(long)]
    pub corners: bool,
    #[command(flatten)]
    pub options: CampaignOptions,
    /// Output folder (default `results/<name>-compare`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// The laws `compare` runs by default on a plant with m > 1 inputs (those with an m x m form, and the model
/// inverse).
pub const SQUARE_LAWS: [&str; 6] = ["none", "model-inverse", "naive", "paper", "harmonic-inverse", "harmonic-newton"];

pub fn compare(args: &CompareArgs) -> Result<(), Failure> {
    let bad = Failure::BadInput;
    let (setup, name) = args.source.resolve()?;
    let setup = args.options.with_stop_below(setup)?;
    args.options.check()?;
    let names: Vec<&'static str> = match &args.laws {
        // A plant with several inputs: the laws that have an m x m form (the others need single-input maps).
        None if setup.channels() > 1 => SQUARE_LAWS.to_vec(),
        None => LawSpec::ALL_NAMES.to_vec(),
        Some(list) => list
            .iter()
            .map(|l| {
                LawSpec::ALL_NAMES.iter().copied().find(|n| n == &l.trim()).ok_or_else(|| {
                    bad(anyhow!("invalid --laws entry {l:?}: must be one of {}", LawSpec::ALL_NAMES.join(", ")))
                })
            })
            .collect::<Result<_, _>>()?,
    };
    if names.is_empty() {
        return Err(bad(anyhow!("--laws is empty")));
    }
    if let Some(twice) = names.iter().enumerate().find_map(|(i, n)| names[..i].contains(n).then_some(n)) {
        return Err(bad(anyhow!("invalid --laws: {twice:?} is given twice (each law runs once)")));
    }
    let mut specs = Vec::new();
    for n in &names {
        let spec = setup.spec_of(n).map_err(Failure::from)?;
        // A gain that makes the nominal loop grow is refused for every law that takes it, not only the
        // configured one.
        nmp_ilc_config::config::check_gain_of(&setup, n).map_err(Failure::from)?;
        specs.push(spec);
    }
    let spread = args.options.spread_for(&setup);
    let cases = crate::campaigns::campaign_cases(&setup, spread, args.corners, args.options.growth_factor_for(&setup))?;
    let out = args.out.clone().unwrap_or_else(|| Path::new("results").join(format!("{name}-compare")));
    let folder = output::OutputDir::lock(&out)?;
    let start_note = setup.start_description().map(|s| format!(", each {s}")).unwrap_or_default();
    say!(
        "nmp-ilc compare: {name}, {} laws x {} cases{start_note}, {} iterations -> {}",
        specs.len(),
        cases.len(),
        cases[0].setup.simulation.iterations,
        out.display()
    );
    let jobs: Vec<(usize, usize)> = (0..specs.len()).flat_map(|l| (0..cases.len()).map(move |c| (l, c))).collect();
    let start = Instant::now();
    let reports: Vec<RunReport> = jobs
        .par_iter()
        .map(|&(l, c)| {
            let case = &cases[c].setup;
            case.run_law(&specs[l], &mut NoObserver).map_err(Failure::from)
        })
        .collect::<Result<_, _>>()?;
    let wall_s = start.elapsed().as_secs_f64();

    let mut header = vec!["law", "case"];
    header.extend(ITERATION_COLUMNS);
    let rows = jobs.iter().zip(&reports).flat_map(|(&(l, c), r)| {
        let (law, case) = (names[l], cases[c].name.clone());
        r.iterations.iter().map(move |m| {
            let mut row = vec![law.to_string(), case.clone()];
            row.extend(iteration_row(m));
            row
        })
    });
    output::write_csv(&out.join("compare.csv"), &header, rows)?;
    let outcomes: Vec<Outcome> = reports.iter().map(Outcome::from).collect();
    let ratio_names = crate::campaigns::ratio_columns(&setup, &cases[0].ratios);
    let mut summary_header: Vec<&str> = vec!["law", "case"];
    summary_header.extend(ratio_names.iter().map(String::as_str));
    summary_header.extend([
        "final_error_rms",
        "min_error_rms",
        "first_below_1e-3",
        "first_below_1e-4",
        "first_below_1e-6",
        "diverged",
        "reason",
        "periods_to_1e-4",
        "periods_to_1e-6",
    ]);
    let summary_rows = jobs.iter().zip(&outcomes).zip(&reports).map(|((&(l, c), o), r)| {
        let mut row = vec![names[l].to_string(), cases[c].name.clone()];
        row.extend(cases[c].ratios.iter().map(|x| num(x.1)));
        row.extend([
            finite(o.final_error_rms),
            finite(o.min_error_rms),
            opt(o.first_below_1e3),
            opt(o.first_below_1e4),
            opt(o.first_below_1e6),
            o.diverged.to_string(),
            o.reason.clone().unwrap_or_default(),
            opt(r.periods_to(1e-4)),
            opt(r.periods_to(1e-6)),
        ]);
        row
    });
    output::write_csv(&out.join("compare-summary.csv"), &summary_header, summary_rows)?;
    output::write_atomic(&out.join("config.toml"), nmp_ilc_config::config::to_toml(&cases[0].setup, &name).as_bytes())?;
    let panels: Vec<(String, Vec<plots::Curve>)> = (0..cases.len())
        .map(|c| {
            let curves = (0..specs.len())
                .map(|l| {
                    let r = &reports[l * cases.len() + c];
                    plots::Curve {
                        label: names[l].to_string(),
                        points: r.iterations.iter().map(|m| (m.iteration as f64, m.error_rms)).collect(),
                        stopped: r.diverged(),
                    }
                })
                .collect();
            (cases[c].name.clone(), curves)
        })
        .collect();
    plots::log_curve_panels(
        &out,
        "compare",
        &format!("Learning laws compared ({name})"),
        &format!("||x_e||_T{}", nmp_ilc_config::config::bracketed(&setup.output_unit())),
        &panels,
    )?;
    folder.finish()?;

    let fmt_k = |x: Option<usize>| x.map_or("-".to_string(), |k| k.to_string());
    say!("laws (update; converges when):");
    for spec in &specs {
        let d = spec.description();
        // The defaults a law computes from the nominal map, as built for the first case.
        let computes_defaults = matches!(spec, LawSpec::Gradient { .. } | LawSpec::QFiltered { .. });
        let resolved = computes_defaults
            .then(|| cases[0].setup.build_law(spec).ok())
            .flatten()
            .map(|law| law.resolved_keys())
            .unwrap_or_default()
            .iter()
            .map(|(k, v)| format!("{k} = {}", nmp_ilc_config::config::approx(*v)))
            .collect::<Vec<_>>();
        let resolved = if resolved.is_empty() { String::new() } else { format!(" [{}]", resolved.join(", ")) };
        say!("  {:<17} {}; {}{resolved}", d.name, d.update, d.convergence);
    }
    say!(
        "{:<17} {:<24} {:>11} {:>11} {:>5} {:>5} {:>5} {:>6} {:>6}  outcome",
        "law",
        "case",
        "final",
        "min",
        "<1e-3",
        "<1e-4",
        "<1e-6",
        "T<1e-4",
        "T<1e-6"
    );
    for ((&(l, c), o), r) in jobs.iter().zip(&outcomes).zip(&reports) {
        let outcome = outcome_text(o);
        say!(
            "{:<17} {:<24} {:>11} {:>11} {:>5} {:>5} {:>5} {:>6} {:>6}  {}",
            names[l],
            cases[c].name,
            crate::campaigns::table_number(o.final_error_rms),
            crate::campaigns::table_number(o.min_error_rms),
            fmt_k(o.first_below_1e3),
            fmt_k(o.first_below_1e4),
            fmt_k(o.first_below_1e6),
            fmt_k(r.periods_to(1e-4)),
            fmt_k(r.periods_to(1e-6)),
            outcome
        );
    }
    say!("(T<1e-x: plant periods of operation until ||x_e||_T < 1e-x, waiting and probe periods included)");
    say!("---\nwall time {wall_s:.2} s; results in {}", out.display());
    Ok(())
}
