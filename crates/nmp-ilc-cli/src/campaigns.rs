//! `robustness`, `sweep` and `merge`: campaigns of many learning runs, in parallel (rayon) and in shards.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use nmp_ilc::campaign::{self, Distribution, Draw, Outcome, SweepSpec};
use nmp_ilc::{CartPoleExperiment, NoObserver, RunReport};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::commands::Source;
use crate::output::{self, ITERATION_COLUMNS, iteration_row, num, plots};
use nmp_ilc_config::Failure;
use nmp_ilc_config::config::Setup;

/// Options shared by the campaign commands.
#[derive(Debug, Args, Clone)]
pub struct CampaignOptions {
    /// Relative spread of the true uncertain parameters around the config's values, in (0, 1) (default 0.3,
    /// or `[robustness] spread`).
    #[arg(long, allow_negative_numbers = true)]
    pub spread: Option<f64>,
    /// A case diverges when ||x_e||_T exceeds this factor times its best iteration.
    #[arg(long, value_name = "FACTOR", default_value_t = 100.0)]
    pub growth_factor: f64,
    /// Stop a case, converged, once its ||x_e||_T falls below TOL (over `[simulation] stop_below_m`).
    #[arg(long, value_name = "TOL", allow_negative_numbers = true)]
    pub stop_below: Option<f64>,
}

/// The spread used when neither --spread nor `[robustness] spread` gives one.
pub const DEFAULT_SPREAD: f64 = 0.3;

impl CampaignOptions {
    /// The spread: --spread, else `[robustness] spread`, else [`DEFAULT_SPREAD`].
    pub fn spread_for(&self, setup: &Setup) -> f64 {
        self.spread.or(setup.robustness.spread).unwrap_or(DEFAULT_SPREAD)
    }

    /// The setup with --stop-below applied.
    pub fn with_stop_below(&self, mut setup: Setup) -> Result<Setup, Failure> {
        nmp_ilc_config::config::set_stop_below(&mut setup, self.stop_below).map_err(Failure::BadInput)?;
        Ok(setup)
    }

    pub fn check(&self) -> Result<(), Failure> {
        if let Some(spread) = self.spread {
            campaign::check_spread(spread).map_err(|e| Failure::BadInput(anyhow::anyhow!("invalid --spread: {e}")))?;
        }
        if !(self.growth_factor.is_finite() && self.growth_factor > 1.0) {
            return Err(Failure::BadInput(anyhow::anyhow!(
                "invalid --growth-factor {}: must be finite and > 1",
                self.growth_factor
            )));
        }
        Ok(())
    }
}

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

fn with_growth(e: &CartPoleExperiment, factor: f64) -> CartPoleExperiment {
    let mut e = *e;
    e.simulation.divergence_factor = Some(factor);
    e
}

/// Runs one case with the configured law, without keeping time histories.
fn run_case(setup: &Setup, e: &CartPoleExperiment) -> Result<RunReport, Failure> {
    setup.run_on(e, &mut NoObserver).map_err(Failure::BadInput)
}

/// Checks the true plant and the simulation of every case before anything is created (bad input: exit 2).
pub fn check_cases(cases: impl IntoIterator<Item = CartPoleExperiment>) -> Result<(), Failure> {
    for e in cases {
        let r = &e.plant.parameters;
        let what = format!(
            "the case m_c = {} kg, m_p = {} kg, l = {} m",
            r.cart_mass_kg, r.pendulum_mass_kg, r.pendulum_length_m
        );
        e.true_plant()
            .and_then(|_| e.simulation())
            .and_then(|_| e.validate())
            .map_err(|x| Failure::BadInput(anyhow::Error::from(x).context(what)))?;
    }
    Ok(())
}

/// One case of a corner campaign: its name, the ratios of its true parameters and its resolved setup.
#[derive(Debug, Clone)]
pub struct CampaignCase {
    pub name: String,
    pub ratios: Vec<(String, f64)>,
    pub setup: Setup,
}

/// The nominal case and the corners of the setup's uncertain parameters (`[robustness] parameters`; the
/// cart-pole's m_c, m_p, l by default) at +-spread, each with the growth factor set; only the nominal case
/// when `corners` is false. Every case is checked before anything is created.
pub fn campaign_cases(
    setup: &Setup,
    spread: f64,
    corners: bool,
    growth_factor: f64,
) -> Result<Vec<CampaignCase>, Failure> {
    let bad = |e: anyhow::Error| Failure::BadInput(e);
    campaign::check_spread(spread).map_err(|e| bad(anyhow::anyhow!("invalid [robustness] spread: {e}")))?;
    let names = setup.robust_parameters();
    if names.is_empty() && !corners {
        // The nominal case alone needs no uncertain parameters (a plant may have none).
        let mut case_setup = setup.clone();
        case_setup.experiment.simulation.divergence_factor = Some(growth_factor);
        check_case(&case_setup).map_err(|e| bad(e.context("the case nominal")))?;
        return Ok(vec![CampaignCase { name: "nominal".into(), ratios: Vec::new(), setup: case_setup }]);
    }
    let cases = campaign::named_corner_cases(&names, spread)
        .map_err(|e| bad(anyhow::anyhow!("invalid [robustness] parameters = {names:?}: {e}")))?;
    let take = if corners { cases.len() } else { 1 };
    let mut out = Vec::with_capacity(take);
    for c in cases.into_iter().take(take) {
        let mut case_setup = setup.with_true_ratios(&c.ratios).map_err(bad)?;
        case_setup.experiment.simulation.divergence_factor = Some(growth_factor);
        check_case(&case_setup).map_err(|e| bad(e.context(format!("the case {}", c.name))))?;
        out.push(CampaignCase { name: c.name, ratios: c.ratios, setup: case_setup });
    }
    Ok(out)
}

/// Checks one case's true plant and simulation.
fn check_case(setup: &Setup) -> Result<()> {
    match setup.general()? {
        Some(g) => {
            g.simulation()?;
        }
        None => {
            let e = &setup.experiment;
            e.true_plant().and_then(|_| e.simulation()).and_then(|_| e.validate())?;
        }
    }
    Ok(())
}

/// The ratio columns of the summaries: the cart-pole keeps `cart_mass_ratio`, `pendulum_mass_ratio`,
/// `pendulum_length_ratio`; other parameters are `<name>_ratio`.
pub fn ratio_columns(ratios: &[(String, f64)], cart_pole: bool) -> Vec<String> {
    ratios
        .iter()
        .map(|(n, _)| match (cart_pole, n.as_str()) {
            (true, "m_c") => "cart_mass_ratio".to_string(),
            (true, "m_p") => "pendulum_mass_ratio".to_string(),
            (true, "l") => "pendulum_length_ratio".to_string(),
            (_, other) => format!("{other}_ratio"),
        })
        .collect()
}

/// An optional iteration as a CSV field (empty for none).
pub fn opt(x: Option<usize>) -> String {
    x.map_or(String::new(), |k| k.to_string())
}

/// A number as a CSV field, empty when it does not exist (a case that completed no iteration).
pub fn finite(x: f64) -> String {
    if x.is_finite() { num(x) } else { String::new() }
}

/// What happened to a case, for the printed tables.
pub fn outcome_text(o: &Outcome) -> String {
    match (&o.reason, o.stopped_iteration) {
        (Some(reason), Some(k)) => format!("DIVERGED at iteration {k}: {reason}"),
        _ => match o.converged_iteration {
            Some(k) => format!("converged at iteration {k} (below the --stop-below tolerance)"),
            None => "ran all iterations".to_string(),
        },
    }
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
    let cases = campaign_cases(&setup, spread, true, args.options.growth_factor)?;
    let out = args.out.clone().unwrap_or_else(|| Path::new("results").join(format!("{name}-robustness")));
    let folder = output::OutputDir::lock(&out)?;
    let parameters = setup.robust_parameters();
    println!(
        "nmp-ilc robustness: {name}, law {}, {} cases (nominal + {} corners of {} at +-{:.0} %), {} iterations each -> {}",
        setup.law,
        cases.len(),
        cases.len() - 1,
        parameters.join(", "),
        100.0 * spread,
        setup.experiment.simulation.iterations,
        out.display()
    );
    let start = Instant::now();
    let reports: Vec<RunReport> =
        cases.par_iter().map(|c| c.setup.run(&mut NoObserver).map_err(Failure::BadInput)).collect::<Result<_, _>>()?;
    let wall_s = start.elapsed().as_secs_f64();

    let ratio_names = ratio_columns(&cases[0].ratios, setup.equations.is_none());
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
        "final_xe_rms_m",
        "min_xe_rms_m",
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
            finite(o.final_xe_rms_m),
            finite(o.min_xe_rms_m),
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
    let curves: Vec<plots::Curve> = cases
        .iter()
        .zip(&reports)
        .map(|(c, r)| plots::Curve {
            label: c.name.clone(),
            points: r.iterations.iter().map(|m| (m.iteration as f64, m.xe_rms_m)).collect(),
            stopped: r.diverged(),
        })
        .collect();
    let unit = nmp_ilc_config::config::bracketed(&setup.output_unit());
    plots::log_curves(
        &out,
        "fig9-robustness",
        &format!("||x_e||_T per iteration, true {} at +-{:.0} % ({name})", parameters.join(", "), 100.0 * spread),
        &format!("||x_e||_T{unit}"),
        &curves,
    )?;
    folder.finish()?;

    let mut head = format!("{:<24}", "case");
    for p in &parameters {
        head.push_str(&format!(" {p:>6}"));
    }
    println!("{head} {:>12} {:>12} {:>5}  outcome", format!("final{unit}"), format!("min{unit}"), "at k");
    for (c, o) in cases.iter().zip(&outcomes) {
        let mut line = format!("{:<24}", c.name);
        for (_, r) in &c.ratios {
            line.push_str(&format!(" {r:>6.2}"));
        }
        println!(
            "{line} {:>12} {:>12} {:>5}  {}",
            table_number(o.final_xe_rms_m),
            table_number(o.min_xe_rms_m),
            if o.iterations == 0 { "-".to_string() } else { o.min_iteration.to_string() },
            outcome_text(o)
        );
    }
    let diverged = outcomes.iter().filter(|o| o.diverged).count();
    println!(
        "---\n{diverged} of {} cases diverged; wall time {:.2} s; results in {}",
        cases.len(),
        wall_s,
        out.display()
    );
    Ok(())
}

/// A value of a printed table: `1.234e-5`, or `-` for none (a case that diverged at iteration 0 has no
/// final error).
pub fn table_number(v: f64) -> String {
    if v.is_finite() { format!("{v:.3e}") } else { "-".to_string() }
}

/// `nmp-ilc sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    #[command(flatten)]
    pub source: Source,
    #[command(flatten)]
    pub options: CampaignOptions,
    /// Number of samples in the whole campaign (all shards).
    #[arg(long)]
    pub samples: Option<u64>,
    /// Distribution of the ratios: `uniform` on [1-s, 1+s], or `normal` (sd s/2, truncated to [1-s, 1+s]).
    #[arg(long, default_value = "uniform")]
    pub distribution: String,
    /// Seed: sample i depends only on (seed, i).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Run only shard I of N (1-based): the samples i with i mod N = I - 1.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "K")]
    pub threads: Option<usize>,
    /// Also draw the disturbance amplitude around the config's value.
    #[arg(long)]
    pub vary_disturbance: bool,
    /// Also draw the Coulomb and viscous friction coefficients around the config's values.
    #[arg(long)]
    pub vary_friction: bool,
    /// The true plant's parameters to draw, comma-separated (an equations plant; default its
    /// `[robustness] parameters`).
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    pub vary: Option<Vec<String>>,
    /// Output folder (default `results/<name>-sweep`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Continue an interrupted sweep in DIR: skip the samples already in DIR/samples.csv.
    #[arg(long, value_name = "DIR", conflicts_with = "out")]
    pub resume: Option<PathBuf>,
}

/// What identifies a campaign, stored as `sweep.json` beside `samples.csv` (for --resume and merge).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRecord {
    pub name: String,
    pub samples: u64,
    pub spread: f64,
    pub distribution: String,
    pub seed: u64,
    pub vary_disturbance: bool,
    pub vary_friction: bool,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub vary: Vec<String>,
    pub growth_factor: f64,
    pub shard_index: u64,
    pub shard_count: u64,
    pub config_toml: String,
}

impl SweepRecord {
    /// The first setting (key of sweep.json) in which two shards' campaigns differ, with both values; `None`
    /// for shards of one campaign.
    fn first_difference(&self, other: &Self) -> Option<String> {
        let show = |v: &serde_json::Value| {
            let t = v.to_string();
            if t.chars().count() > 60 { format!("{}...", t.chars().take(60).collect::<String>()) } else { t }
        };
        let (a, b) = (serde_json::to_value(self).ok()?, serde_json::to_value(other).ok()?);
        let keys = ["name", "samples", "spread", "distribution", "seed", "vary_disturbance", "vary_friction", "vary"];
        for key in keys.into_iter().chain(["growth_factor", "config_toml"]) {
            let (x, y) = (&a[key], &b[key]);
            if x == y {
                continue;
            }
            if key == "config_toml" {
                let line = self.config_toml.lines().zip(other.config_toml.lines()).position(|(p, q)| p != q);
                let at = line.map_or_else(|| "its length".to_string(), |n| format!("line {}", n + 1));
                return Some(format!("config_toml (the plant and controller config; first at {at})"));
            }
            return Some(format!("{key} ({} vs {})", show(x), show(y)));
        }
        None
    }
}

/// The draws of a campaign recorded in sweep.json: its spec and its plant, from the stored config.
fn recorded_campaign(rec: &SweepRecord) -> Result<(SweepSpec, SweepPlant)> {
    let distribution = Distribution::from_name(&rec.distribution)
        .with_context(|| format!("distribution {:?} is not uniform or normal", rec.distribution))?;
    let spec = SweepSpec {
        spread: rec.spread,
        distribution,
        seed: rec.seed,
        vary_disturbance: rec.vary_disturbance,
        vary_friction: rec.vary_friction,
    };
    let paper = nmp_ilc_config::config::preset("paper")?;
    let setup =
        nmp_ilc_config::config::load_unchecked(&rec.config_toml, "config_toml", &paper).context("config_toml")?;
    let plant = match &setup.equations {
        None => SweepPlant::CartPole(Box::new(setup.experiment)),
        Some(eq) => {
            let values = rec
                .vary
                .iter()
                .map(|n| eq.plant.parameter(n).with_context(|| format!("vary: {n:?} is not a parameter of the plant")))
                .collect::<Result<Vec<f64>>>()?;
            if values.is_empty() {
                bail!("vary names no parameter");
            }
            let mut case_setup = setup.clone();
            case_setup.experiment.simulation.divergence_factor = Some(rec.growth_factor);
            SweepPlant::Named { setup: Box::new(case_setup), names: rec.vary.clone(), values }
        }
    };
    Ok((spec, plant))
}

/// Parses `I/N` with 1 <= I <= N.
pub fn parse_shard(text: &str) -> Result<(u64, u64)> {
    let (i, n) = text.split_once('/').with_context(|| format!("invalid --shard {text:?}: expected I/N, e.g. 2/8"))?;
    let i: u64 = i.trim().parse().with_context(|| format!("invalid --shard {text:?}: I is not a whole number"))?;
    let n: u64 = n.trim().parse().with_context(|| format!("invalid --shard {text:?}: N is not a whole number"))?;
    if n == 0 || i == 0 || i > n {
        bail!("invalid --shard {text:?}: need 1 <= I <= N");
    }
    Ok((i, n))
}

/// One row of `samples.csv`.
#[derive(Debug, Clone)]
struct SampleRow {
    index: u64,
    /// Its line in samples.csv (the header is line 1).
    line: usize,
    fields: Vec<String>,
    final_xe_rms_m: f64,
    diverged: bool,
    ratio_l: f64,
    ratio_mc: f64,
}

/// What a sweep draws: the cart-pole's m_c, m_p, l (and optionally disturbance and friction), or named
/// parameters of an equations plant (each sample's true value = the config's value x its drawn ratio).
#[derive(Debug, Clone)]
enum SweepPlant {
    CartPole(Box<CartPoleExperiment>),
    Named { setup: Box<Setup>, names: Vec<String>, values: Vec<f64> },
}

/// One sample's plant, ready to run.
enum SweepCase {
    CartPole(Box<CartPoleExperiment>),
    Named(Box<Setup>),
}

impl SweepPlant {
    fn header(&self, spec: &SweepSpec) -> Vec<String> {
        match self {
            Self::CartPole(_) => sample_header(spec).into_iter().map(String::from).collect(),
            Self::Named { names, .. } => {
                let mut h = vec!["sample".to_string()];
                h.extend(names.iter().cloned());
                h.extend(names.iter().map(|n| format!("{n}_ratio")));
                h.extend(RESULT_COLUMNS.iter().map(|c| c.to_string()));
                h
            }
        }
    }

    /// The drawn fields of sample `i`, its two plotted ratios and its plant.
    fn sample(&self, spec: &SweepSpec, i: u64) -> Result<(Vec<String>, [f64; 2], SweepCase)> {
        match self {
            Self::CartPole(base) => {
                let draw = spec.draw(i);
                let e = spec.apply(base, &draw);
                let ratios = [draw.ratios.pendulum_length, draw.ratios.cart_mass];
                Ok((drawn_fields(spec, &e, &draw), ratios, SweepCase::CartPole(Box::new(e))))
            }
            Self::Named { setup, names, values } => {
                let r = spec.draw_ratios(i, names.len());
                let named: Vec<(String, f64)> = names.iter().cloned().zip(r.iter().copied()).collect();
                let case = setup.with_true_ratios(&named)?;
                let mut f = vec![i.to_string()];
                f.extend(values.iter().zip(&r).map(|(v, x)| num(v * x)));
                f.extend(r.iter().map(|x| num(*x)));
                let plotted = [r[0], *r.get(1).unwrap_or(&r[0])];
                Ok((f, plotted, SweepCase::Named(Box::new(case))))
            }
        }
    }

    fn run(setup: &Setup, case: &SweepCase) -> Result<RunReport, Failure> {
        match case {
            SweepCase::CartPole(e) => run_case(setup, e),
            SweepCase::Named(s) => s.run(&mut NoObserver).map_err(Failure::BadInput),
        }
    }

    /// The scatter plot's captions and axis labels.
    fn labels(&self) -> [(String, String); 2] {
        match self {
            Self::CartPole(_) => {
                [("Pendulum length".into(), "l / l_nominal".into()), ("Cart mass".into(), "m_c / m_c,nominal".into())]
            }
            Self::Named { names, .. } => {
                let second = names.get(1).unwrap_or(&names[0]);
                [(names[0].clone(), format!("{} / nominal", names[0])), (second.clone(), format!("{second} / nominal"))]
            }
        }
    }
}

/// The scatter labels of a samples.csv header: the cart-pole's, or a named sweep's first two ratios.
fn labels_from_header(header: &[&str]) -> [(String, String); 2] {
    let names: Vec<String> = header
        .iter()
        .filter_map(|h| h.strip_suffix("_ratio"))
        .filter(|n| !matches!(*n, "cart_mass" | "pendulum_length"))
        .map(String::from)
        .collect();
    if names.is_empty() || header.contains(&"pendulum_length_ratio") {
        return SweepPlant::CartPole(Box::new(CartPoleExperiment::paper())).labels();
    }
    SweepPlant::Named { setup: Box::new(Setup::paper_law(CartPoleExperiment::paper())), names, values: Vec::new() }
        .labels()
}

/// The result columns of samples.csv, after the drawn ones.
const RESULT_COLUMNS: [&str; 6] =
    ["final_xe_rms_m", "min_xe_rms_m", "first_below_1e-3", "first_below_1e-4", "diverged", "reason"];

fn sample_header(spec: &SweepSpec) -> Vec<&'static str> {
    let mut h = vec!["sample", "cart_mass_kg", "pendulum_mass_kg", "pendulum_length_m"];
    if spec.vary_disturbance {
        h.push("disturbance_amplitude_n");
    }
    if spec.vary_friction {
        h.extend(["coulomb_friction_n", "viscous_friction_n_s_per_m"]);
    }
    h.extend([
        "cart_mass_ratio",
        "pendulum_length_ratio",
        "final_xe_rms_m",
        "min_xe_rms_m",
        "first_below_1e-3",
        "first_below_1e-4",
        "diverged",
        "reason",
    ]);
    h
}

/// The drawn columns of a sample's row (index, true parameters, ratios): a function of (seed, index) alone.
fn drawn_fields(spec: &SweepSpec, e: &CartPoleExperiment, d: &Draw) -> Vec<String> {
    let p = &e.plant;
    let mut f = vec![
        d.index.to_string(),
        num(p.parameters.cart_mass_kg),
        num(p.parameters.pendulum_mass_kg),
        num(p.parameters.pendulum_length_m),
    ];
    if spec.vary_disturbance {
        f.push(num(p.disturbance_amplitude_n));
    }
    if spec.vary_friction {
        f.extend([num(p.coulomb_friction_n), num(p.viscous_friction_n_s_per_m)]);
    }
    f.extend([num(d.ratios.cart_mass), num(d.ratios.pendulum_length)]);
    f
}

fn sample_row(mut f: Vec<String>, index: u64, ratios: [f64; 2], o: &Outcome) -> SampleRow {
    f.extend([
        finite(o.final_xe_rms_m),
        finite(o.min_xe_rms_m),
        opt(o.first_below_1e3),
        opt(o.first_below_1e4),
        o.diverged.to_string(),
        o.reason.clone().unwrap_or_default(),
    ]);
    SampleRow {
        index,
        line: 0,
        fields: f,
        final_xe_rms_m: o.final_xe_rms_m,
        diverged: o.diverged,
        ratio_l: ratios[0],
        ratio_mc: ratios[1],
    }
}

/// Checks a row of a resumed `samples.csv` against the campaign: its index is one of the shard's samples,
/// and its drawn columns equal a re-draw from (seed, index).
fn check_resumed_row(
    header: &[String],
    spec: &SweepSpec,
    plant: &SweepPlant,
    samples: u64,
    (shard_index, shard_count): (u64, u64),
    row: &SampleRow,
) -> Result<()> {
    let i = row.index;
    if i >= samples || i % shard_count != shard_index - 1 {
        bail!("row {}: sample {i} is not one of the {samples} samples of shard {shard_index}/{shard_count}", row.line);
    }
    let (expected, _, _) = plant.sample(spec, i)?;
    if row.fields.get(..expected.len()) != Some(&expected[..]) {
        let column = (0..expected.len())
            .find(|&k| row.fields.get(k) != Some(&expected[k]))
            .and_then(|k| header.get(k).map(|h| format!(", column {h}")))
            .unwrap_or_default();
        bail!(
            "row {}{column}: the drawn values of sample {i} are not those of seed {} (row {:?})",
            row.line,
            spec.seed,
            row.fields
        );
    }
    check_result_columns(header, row)
}

/// The result columns of a row read back: final_xe_rms_m and min_xe_rms_m finite numbers (or empty: no
/// iteration completed), first_below_* whole numbers or empty, diverged true or false.
fn check_result_columns(header: &[String], row: &SampleRow) -> Result<()> {
    for (k, name) in header.iter().enumerate() {
        let v = row.fields.get(k).map_or("", String::as_str);
        let ok = match name.as_str() {
            "final_xe_rms_m" | "min_xe_rms_m" => v.is_empty() || v.parse::<f64>().is_ok_and(f64::is_finite),
            "first_below_1e-3" | "first_below_1e-4" => v.is_empty() || v.parse::<usize>().is_ok(),
            "diverged" => matches!(v, "true" | "false"),
            _ => true,
        };
        if !ok {
            let want = match name.as_str() {
                "diverged" => "true or false",
                "final_xe_rms_m" | "min_xe_rms_m" => "a finite number or empty",
                _ => "a whole number or empty",
            };
            bail!("row {}, column {name}: {v:?} is not {want}", row.line);
        }
    }
    Ok(())
}

/// The column of the k-th drawn ratio of a named sweep (the first one again when there is one).
fn nth_ratio(header: &[String], k: usize, path: &Path) -> Result<usize> {
    let ratios: Vec<usize> = (0..header.len()).filter(|&i| header[i].ends_with("_ratio")).collect();
    ratios.get(k).or(ratios.first()).copied().with_context(|| format!("{} has no ratio column", path.display()))
}

/// Reads a `samples.csv` back.
fn read_samples(path: &Path) -> Result<(Vec<String>, Vec<SampleRow>)> {
    let mut r = csv::Reader::from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    let header: Vec<String> = r
        .headers()
        .with_context(|| format!("{}: cannot read its header line (not a samples.csv?)", path.display()))?
        .iter()
        .map(str::to_string)
        .collect();
    let col = |name: &str| {
        header.iter().position(|h| h == name).with_context(|| format!("{} has no column {name}", path.display()))
    };
    let (ci, cf, cd, cl, cm) = (
        col("sample")?,
        col("final_xe_rms_m")?,
        col("diverged")?,
        col("pendulum_length_ratio").or_else(|_| nth_ratio(&header, 0, path))?,
        col("cart_mass_ratio").or_else(|_| nth_ratio(&header, 1, path))?,
    );
    let mut rows = Vec::new();
    for (line, rec) in r.records().enumerate() {
        let rec =
            rec.with_context(|| format!("{}: malformed row {} (not a samples.csv?)", path.display(), line + 2))?;
        let parse = |c: usize| -> Result<f64> {
            match rec.get(c).unwrap_or("") {
                "" => Ok(f64::NAN), // a case that completed no iteration
                field => {
                    field.parse::<f64>().with_context(|| format!("{}: bad number in row {}", path.display(), line + 2))
                }
            }
        };
        rows.push(SampleRow {
            index: rec
                .get(ci)
                .unwrap_or("")
                .parse()
                .with_context(|| format!("{}: bad sample index in row {}", path.display(), line + 2))?,
            line: line + 2,
            fields: rec.iter().map(str::to_string).collect(),
            final_xe_rms_m: parse(cf)?,
            diverged: rec.get(cd) == Some("true"),
            ratio_l: parse(cl)?,
            ratio_mc: parse(cm)?,
        });
    }
    Ok((header, rows))
}

fn write_samples(dir: &Path, header: &[&str], rows: &BTreeMap<u64, SampleRow>) -> Result<()> {
    output::write_csv(&dir.join("samples.csv"), header, rows.values().map(|r| r.fields.clone()))
}

/// `sweep-summary.json`.
#[derive(Debug, Serialize)]
struct SweepSummary {
    count: usize,
    #[serde(rename = "fraction_below_1e-3")]
    fraction_below_1e3: f64,
    #[serde(rename = "fraction_below_1e-4")]
    fraction_below_1e4: f64,
    fraction_diverged: f64,
    percentiles_of: &'static str,
    final_xe_rms_m_p5: Option<f64>,
    final_xe_rms_m_p50: Option<f64>,
    final_xe_rms_m_p95: Option<f64>,
    complete: bool,
    samples_expected: u64,
}

fn percentile(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let pos = p / 100.0 * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    Some(sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64))
}

fn summarize(rows: &BTreeMap<u64, SampleRow>, expected: u64) -> SweepSummary {
    let n = rows.len();
    let frac = |f: &dyn Fn(&SampleRow) -> bool| {
        if n == 0 { 0.0 } else { rows.values().filter(|r| f(r)).count() as f64 / n as f64 }
    };
    let mut finals: Vec<f64> =
        rows.values().filter(|r| !r.diverged && r.final_xe_rms_m.is_finite()).map(|r| r.final_xe_rms_m).collect();
    finals.sort_by(f64::total_cmp);
    SweepSummary {
        count: n,
        fraction_below_1e3: frac(&|r| !r.diverged && r.final_xe_rms_m < 1e-3),
        fraction_below_1e4: frac(&|r| !r.diverged && r.final_xe_rms_m < 1e-4),
        fraction_diverged: frac(&|r| r.diverged),
        percentiles_of: "final_xe_rms_m of the samples that did not diverge",
        final_xe_rms_m_p5: percentile(&finals, 5.0),
        final_xe_rms_m_p50: percentile(&finals, 50.0),
        final_xe_rms_m_p95: percentile(&finals, 95.0),
        complete: n as u64 == expected,
        samples_expected: expected,
    }
}

fn write_sweep_outputs(
    dir: &Path,
    header: &[&str],
    rows: &BTreeMap<u64, SampleRow>,
    expected: u64,
    labels: &[(String, String); 2],
) -> Result<()> {
    write_samples(dir, header, rows)?;
    let summary = summarize(rows, expected);
    output::write_json(&dir.join("sweep-summary.json"), &summary)?;
    let points: Vec<plots::SweepPoint> = rows
        .values()
        .map(|r| plots::SweepPoint {
            final_xe_rms_m: r.final_xe_rms_m,
            pendulum_length_ratio: r.ratio_l,
            cart_mass_ratio: r.ratio_mc,
            diverged: r.diverged,
        })
        .collect();
    let labels = [(labels[0].0.as_str(), labels[0].1.as_str()), (labels[1].0.as_str(), labels[1].1.as_str())];
    plots::sweep_figures_named(dir, &points, labels)?;
    Ok(())
}

/// Most worker threads a sweep starts.
const MAX_THREADS: usize = 512;
/// The most samples a sweep takes (`--samples`): 1e9, already years of computing at ~100 samples/s.
pub const MAX_SAMPLES: u64 = 1_000_000_000;

pub fn sweep(args: &SweepArgs) -> Result<(), Failure> {
    let bad = |e: anyhow::Error| Failure::BadInput(e);
    let (setup, name) = args.source.resolve()?;
    let setup = args.options.with_stop_below(setup)?;
    args.options.check()?;
    let base = setup.experiment;
    if setup.equations.is_some() && (args.vary_disturbance || args.vary_friction) {
        return Err(bad(anyhow::anyhow!(
            "--vary-disturbance and --vary-friction are cart-pole options; for an equations plant name the \
             parameters to draw with --vary"
        )));
    }
    if setup.equations.is_none() && args.vary.is_some() {
        return Err(bad(anyhow::anyhow!(
            "--vary names parameters of an equations plant; the cart-pole's sweep draws m_c, m_p, l (add \
             --vary-disturbance, --vary-friction)"
        )));
    }
    let samples = args.samples.ok_or_else(|| bad(anyhow::anyhow!("--samples N is required")))?;
    if samples == 0 {
        return Err(bad(anyhow::anyhow!("invalid --samples 0: need at least one sample")));
    }
    if samples > MAX_SAMPLES {
        return Err(bad(anyhow::anyhow!(
            "invalid --samples {samples}: at most {MAX_SAMPLES} (1e9) samples per campaign"
        )));
    }
    let distribution = Distribution::from_name(&args.distribution).ok_or_else(|| {
        bad(anyhow::anyhow!("invalid --distribution {:?}: must be uniform or normal", args.distribution))
    })?;
    let (shard_index, shard_count) = match &args.shard {
        Some(s) => parse_shard(s).map_err(bad)?,
        None => (1, 1),
    };
    if let Some(k) = args.threads
        && !(1..=MAX_THREADS).contains(&k)
    {
        return Err(bad(anyhow::anyhow!("invalid --threads {k}: must be between 1 and {MAX_THREADS}")));
    }
    let spec = SweepSpec {
        spread: args.options.spread_for(&setup),
        distribution,
        seed: args.seed,
        vary_disturbance: args.vary_disturbance,
        vary_friction: args.vary_friction,
    };
    let base = with_growth(&base, args.options.growth_factor);
    let record = SweepRecord {
        name: name.clone(),
        samples,
        spread: spec.spread,
        distribution: distribution.name().into(),
        seed: spec.seed,
        vary_disturbance: spec.vary_disturbance,
        vary_friction: spec.vary_friction,
        vary: Vec::new(),
        growth_factor: args.options.growth_factor,
        shard_index,
        shard_count,
        config_toml: nmp_ilc_config::config::to_toml(&Setup { experiment: base, ..setup.clone() }, &name),
    };
    let mut record = record;
    let plant = match &setup.equations {
        None => SweepPlant::CartPole(Box::new(base)),
        Some(eq) => {
            let names = args.vary.clone().unwrap_or_else(|| setup.robust_parameters());
            let mut case_setup = setup.clone();
            case_setup.experiment.simulation.divergence_factor = Some(args.options.growth_factor);
            // Every corner of the box [1 - s, 1 + s]^k is checked now (as for the cart-pole below).
            campaign_cases(&case_setup, spec.spread, true, args.options.growth_factor)
                .map_err(|f| match f {
                    Failure::BadInput(e) => bad(e.context("--vary")),
                    other => other,
                })
                .and_then(|_| {
                    if names.is_empty() { Err(bad(anyhow::anyhow!("--vary names no parameter"))) } else { Ok(()) }
                })?;
            let values = names
                .iter()
                .map(|n| {
                    eq.plant.parameter(n).with_context(|| {
                        format!(
                            "invalid --vary {n:?}: not a parameter of the plant ({})",
                            eq.plant.parameters.iter().map(|p| p.0.as_str()).collect::<Vec<_>>().join(", ")
                        )
                    })
                })
                .collect::<Result<Vec<f64>>>()
                .map_err(bad)?;
            let mut check = case_setup.clone();
            check.robustness.parameters = Some(names.clone());
            campaign_cases(&check, spec.spread, true, args.options.growth_factor)?;
            record.vary = names.clone();
            SweepPlant::Named { setup: Box::new(case_setup), names, values }
        }
    };
    let record = record;
    let header_owned = plant.header(&spec);
    let header: Vec<&str> = header_owned.iter().map(String::as_str).collect();
    // The draws can only land in the box [1 - s, 1 + s] of every ratio: check its corners now, so that no
    // sample fails as bad input once the campaign has started.
    let (lo, hi) = (1.0 - spec.spread, 1.0 + spec.spread);
    let extremes = (0..64u32).map(|bits| {
        let pick = |k: u32| if bits & (1 << k) == 0 { lo } else { hi };
        let draw = Draw {
            index: 0,
            ratios: campaign::ParameterRatios { cart_mass: pick(0), pendulum_mass: pick(1), pendulum_length: pick(2) },
            disturbance_ratio: if spec.vary_disturbance { pick(3) } else { 1.0 },
            coulomb_ratio: if spec.vary_friction { pick(4) } else { 1.0 },
            viscous_ratio: if spec.vary_friction { pick(5) } else { 1.0 },
        };
        spec.apply(&base, &draw)
    });
    if matches!(plant, SweepPlant::CartPole(_)) {
        check_cases(extremes)?;
    }
    let threads = args.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start worker threads")
        .map_err(Failure::Other)?;
    let mut done: BTreeMap<u64, SampleRow> = BTreeMap::new();
    let out = args
        .resume
        .clone()
        .unwrap_or_else(|| args.out.clone().unwrap_or_else(|| Path::new("results").join(format!("{name}-sweep"))));
    if let Some(dir) = &args.resume
        && !dir.join("sweep.json").is_file()
    {
        return Err(bad(anyhow::anyhow!("--resume {}: no sweep.json there (not a sweep folder?)", dir.display())));
    }
    // Everything is checked: lock the folder for the whole campaign.
    let folder = output::OutputDir::lock(&out)?;
    if let Some(dir) = &args.resume {
        let text = std::fs::read_to_string(dir.join("sweep.json"))
            .with_context(|| format!("--resume {}: cannot read sweep.json", dir.display()))
            .map_err(bad)?;
        let previous: SweepRecord = serde_json::from_str(&text)
            .with_context(|| format!("--resume {}: unreadable sweep.json", dir.display()))
            .map_err(bad)?;
        if previous != record {
            return Err(bad(anyhow::anyhow!(
                "--resume {}: that sweep was started with other settings (seed, spread, samples, shard, flags or config); \
                 give the same arguments as the interrupted run",
                dir.display()
            )));
        }
        if dir.join("samples.csv").exists() {
            let (h, rows) = read_samples(&dir.join("samples.csv")).map_err(bad)?;
            if h != header {
                return Err(bad(anyhow::anyhow!("--resume {}: samples.csv has other columns", dir.display())));
            }
            for row in rows {
                check_resumed_row(&h, &spec, &plant, samples, (shard_index, shard_count), &row)
                    .with_context(|| {
                        format!(
                            "--resume {}: samples.csv does not belong to the campaign of sweep.json; start a new sweep \
                             (without --resume) or use another folder",
                            dir.display()
                        )
                    })
                    .map_err(bad)?;
                let index = row.index;
                if done.insert(index, row).is_some() {
                    return Err(bad(anyhow::anyhow!(
                        "--resume {}: samples.csv holds sample {index} twice",
                        dir.display()
                    )));
                }
            }
        }
    } else {
        // A new campaign: the earlier files go now, and its settings and an empty samples.csv are written
        // before the first sample, so the folder never pairs one campaign's settings with another's samples.
        folder.remove_previous()?;
    }
    output::write_json(&out.join("sweep.json"), &record)?;
    write_samples(&out, &header, &done)?;

    // The shard's samples, i = shard_index - 1 + j * shard_count, counted and visited without listing them all.
    let first = shard_index - 1;
    let shard_total = if first < samples { (samples - 1 - first) / shard_count + 1 } else { 0 };
    let already = done.len() as u64;
    let to_run = shard_total - already;
    output::finish_on_interrupt();
    println!(
        "nmp-ilc sweep: {name}, {} samples ({} in shard {shard_index}/{shard_count}, {} to run), spread +-{:.0} % {}, seed {}, {threads} threads -> {}",
        samples,
        shard_total,
        to_run,
        100.0 * spec.spread,
        distribution.name(),
        spec.seed,
        out.display()
    );
    let progress = Progress::new(to_run);
    let start = Instant::now();
    // Workers send each finished sample to this thread, which checkpoints samples.csv every few seconds
    // (no barrier between samples, so both cores stay busy). A failed checkpoint stops the workers at once.
    let stop = AtomicBool::new(false);
    let mut failure: Option<Failure> = None;
    let (tx, rx) = std::sync::mpsc::channel::<Result<SampleRow, Failure>>();
    std::thread::scope(|scope| {
        let (spec, plant, setup, stop, pool) = (&spec, &plant, &setup, &stop, &pool);
        let skip: std::collections::BTreeSet<u64> = done.keys().copied().collect();
        scope.spawn(move || {
            let halted = || output::interrupted() || stop.load(Ordering::SeqCst);
            for_each_index(pool, shard_total, &halted, |j| {
                let i = first + j * shard_count;
                if skip.contains(&i) {
                    return;
                }
                let row = plant.sample(spec, i).map_err(Failure::BadInput).and_then(|(fields, ratios, case)| {
                    SweepPlant::run(setup, &case).map(|r| sample_row(fields, i, ratios, &Outcome::from(&r)))
                });
                let _ = tx.send(row);
            });
            drop(tx);
        });
        let mut last_checkpoint = Instant::now();
        for message in rx {
            match message {
                Ok(row) => {
                    done.insert(row.index, row);
                    progress.tick();
                    if last_checkpoint.elapsed() >= Duration::from_secs(2) {
                        if let Err(e) = write_samples(&out, &header, &done) {
                            stop.store(true, Ordering::SeqCst);
                            failure = Some(Failure::Other(e.context(format!(
                                "checkpoint failed: the sweep stopped; {}/samples.csv keeps the samples of the \
                                 last checkpoint, continue with --resume {} once the folder is writable",
                                out.display(),
                                out.display()
                            ))));
                            break;
                        }
                        last_checkpoint = Instant::now();
                    }
                }
                Err(f) => {
                    stop.store(true, Ordering::SeqCst);
                    failure.get_or_insert(f);
                }
            }
        }
    });
    if let Some(f) = failure {
        progress.finish();
        return Err(f);
    }
    progress.finish();
    let wall_s = start.elapsed().as_secs_f64();
    write_sweep_outputs(&out, &header, &done, shard_total, &plant.labels())?;
    let s = summarize(&done, shard_total);
    let ran = done.len() as u64;
    if ran == shard_total {
        folder.finish()?;
    }
    let ran = done.len() as u64;
    let unit = nmp_ilc_config::config::after_number(&setup.output_unit());
    println!(
        "---\n{} samples: {:.1} % below 1e-3{unit}, {:.1} % below 1e-4{unit}, {:.1} % diverged; median final error {}",
        s.count,
        100.0 * s.fraction_below_1e3,
        100.0 * s.fraction_below_1e4,
        100.0 * s.fraction_diverged,
        s.final_xe_rms_m_p50.map_or("n/a".into(), |v| format!("{v:.3e}{unit}"))
    );
    println!(
        "wall time {wall_s:.2} s ({:.1} samples/s); results in {}",
        (ran - already) as f64 / wall_s.max(1e-9),
        out.display()
    );
    if ran < shard_total {
        let mut cmd: Vec<String> = std::env::args().collect();
        if let Some(pos) = cmd.iter().position(|a| a == "--out") {
            cmd.drain(pos..(pos + 2).min(cmd.len()));
        }
        if !cmd.iter().any(|a| a == "--resume") {
            cmd.push("--resume".into());
            cmd.push(out.display().to_string());
        }
        println!(
            "interrupted: {ran} of {shard_total} samples are in {}/samples.csv; resume with:\n  {}",
            out.display(),
            cmd.join(" ")
        );
        return Err(Failure::Interrupted);
    }
    Ok(())
}

/// Calls `f(j)` for j = 0, 1, ..., total - 1 on the pool's threads, each taking the next index from a shared
/// counter, until `halted()` says stop. Once it does, every worker ends after its current `f`: the indices
/// left are never visited, so the time to stop does not depend on how many remain (a parallel iterator over
/// `0..total` would still hand every remaining index to a closure that returns at once).
fn for_each_index(pool: &rayon::ThreadPool, total: u64, halted: &(dyn Fn() -> bool + Sync), f: impl Fn(u64) + Sync) {
    let next = std::sync::atomic::AtomicU64::new(0);
    let (next, f) = (&next, &f);
    pool.scope(|s| {
        for _ in 0..pool.current_num_threads() {
            s.spawn(move |_| {
                while !halted() {
                    let j = next.fetch_add(1, Ordering::SeqCst);
                    if j >= total {
                        break;
                    }
                    f(j);
                }
            });
        }
    });
}

/// A progress bar on a terminal, plain periodic lines otherwise.
struct Progress {
    bar: Option<ProgressBar>,
    total: u64,
    count: AtomicUsize,
    last_line: Mutex<Instant>,
    start: Instant,
}

impl Progress {
    fn new(total: u64) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = ProgressBar::new(total);
            if let Ok(style) = ProgressStyle::with_template("{bar:40} {pos}/{len} samples  {per_sec}  ETA {eta}") {
                b.set_style(style);
            }
            b
        });
        Self { bar, total, count: AtomicUsize::new(0), last_line: Mutex::new(Instant::now()), start: Instant::now() }
    }

    fn tick(&self) {
        let n = self.count.fetch_add(1, Ordering::SeqCst) + 1;
        if let Some(b) = &self.bar {
            b.inc(1);
            return;
        }
        if let Ok(mut last) = self.last_line.lock()
            && (last.elapsed() >= Duration::from_secs(5) || n as u64 == self.total)
        {
            *last = Instant::now();
            let el = self.start.elapsed().as_secs_f64();
            let rate = n as f64 / el.max(1e-9);
            let eta = (self.total as f64 - n as f64) / rate.max(1e-9);
            eprintln!("  {n}/{} samples  {rate:.1}/s  ETA {eta:.0} s", self.total);
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish();
        }
    }
}

/// `nmp-ilc merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shard folders (each with samples.csv and sweep.json).
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// Output folder for the merged campaign.
    #[arg(long, value_name = "DIR", default_value = "results/merged-sweep")]
    pub out: PathBuf,
}

pub fn merge(args: &MergeArgs) -> Result<(), Failure> {
    let bad = |e: anyhow::Error| Failure::BadInput(e);
    let canonical = |p: &Path| std::fs::canonicalize(p).ok();
    if let Some(out) = canonical(&args.out)
        && args.dirs.iter().any(|d| canonical(d).as_ref() == Some(&out))
    {
        return Err(bad(anyhow::anyhow!(
            "--out {} is one of the folders to merge: choose a new folder",
            args.out.display()
        )));
    }
    let mut first: Option<(SweepRecord, Vec<String>)> = None;
    let mut rows: BTreeMap<u64, SampleRow> = BTreeMap::new();
    let mut origin: BTreeMap<u64, &Path> = BTreeMap::new();
    let mut shards = std::collections::BTreeSet::new();
    let mut campaign: Option<(SweepSpec, SweepPlant)> = None;
    for dir in &args.dirs {
        let text = std::fs::read_to_string(dir.join("sweep.json"))
            .with_context(|| format!("{}: no sweep.json (not a sweep folder?)", dir.display()))
            .map_err(bad)?;
        let rec: SweepRecord = serde_json::from_str(&text)
            .with_context(|| format!("{}: unreadable sweep.json", dir.display()))
            .map_err(bad)?;
        let csv_path = dir.join("samples.csv");
        let (header, part) = read_samples(&csv_path).map_err(bad)?;
        match &first {
            None => first = Some((rec.clone(), header.clone())),
            Some((r0, h0)) => {
                if let Some(key) = r0.first_difference(&rec) {
                    return Err(bad(anyhow::anyhow!(
                        "{}: a different campaign than {}: sweep.json differs in {key}",
                        dir.display(),
                        args.dirs[0].display()
                    )));
                }
                if *h0 != header {
                    return Err(bad(anyhow::anyhow!(
                        "{}: a different campaign than {}: samples.csv has other columns",
                        dir.display(),
                        args.dirs[0].display()
                    )));
                }
            }
        }
        if campaign.is_none() {
            campaign =
                Some(recorded_campaign(&rec).with_context(|| format!("{}/sweep.json", dir.display())).map_err(bad)?);
        }
        let Some((spec, plant)) = campaign.as_ref() else {
            return Err(bad(anyhow::anyhow!("{}: no campaign read", dir.display())));
        };
        shards.insert((rec.shard_index, rec.shard_count));
        for r in part {
            check_resumed_row(&header, spec, plant, rec.samples, (rec.shard_index, rec.shard_count), &r)
                .with_context(|| format!("{}", csv_path.display()))
                .map_err(bad)?;
            let (index, line) = (r.index, r.line);
            if rows.insert(index, r).is_some() {
                let other = origin.get(&index).map_or_else(|| dir.display().to_string(), |d| d.display().to_string());
                return Err(bad(anyhow::anyhow!(
                    "{}: sample {index} (row {line}) is also in {other}/samples.csv; each sample must be in one folder \
                     only (the same shard given twice?)",
                    csv_path.display()
                )));
            }
            origin.insert(index, dir.as_path());
        }
    }
    let Some((rec, header)) = first else { return Err(bad(anyhow::anyhow!("no folders to merge"))) };
    let folder = output::OutputDir::lock(&args.out)?;
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    let labels = labels_from_header(&header);
    write_sweep_outputs(&args.out, &header, &rows, rec.samples, &labels)?;
    let merged = SweepRecord { shard_index: 1, shard_count: 1, ..rec.clone() };
    output::write_json(&args.out.join("sweep.json"), &merged)?;
    folder.finish()?;
    println!(
        "merged {} folders ({} shards): {} of {} samples -> {}",
        args.dirs.len(),
        shards.len(),
        rows.len(),
        rec.samples,
        args.out.display()
    );
    if (rows.len() as u64) < rec.samples {
        println!("note: {} samples are missing (shards not run or interrupted)", rec.samples - rows.len() as u64);
    }
    Ok(())
}

/// Keeps the growth-factor helper testable.
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse() {
        assert_eq!(parse_shard("2/8").unwrap(), (2, 8));
        for bad in ["3/2", "0/2", "1/0", "a/b", "12", "1/2/3"] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn percentiles_interpolate() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(percentile(&v, 50.0), Some(3.0));
        assert_eq!(percentile(&v, 0.0), Some(1.0));
        assert!((percentile(&v, 95.0).unwrap() - 4.8).abs() < 1e-12);
        assert_eq!(percentile(&[], 50.0), None);
    }

    /// A halt ends the workers at once, however many indices are left (2^64 - 1 here: visiting them would
    /// never end).
    #[test]
    fn a_halt_stops_the_indices_without_visiting_the_rest() {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let visited = std::sync::atomic::AtomicU64::new(0);
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::scope(|s| {
            s.spawn(|| {
                let halted = || visited.load(Ordering::SeqCst) >= 3;
                for_each_index(&pool, u64::MAX, &halted, |_| {
                    visited.fetch_add(1, Ordering::SeqCst);
                });
                tx.send(()).unwrap();
            });
            let ended = rx.recv_timeout(Duration::from_secs(20));
            if ended.is_err() {
                eprintln!("the workers did not stop; aborting");
                std::process::abort();
            }
        });
        assert!((3..=4).contains(&visited.load(Ordering::SeqCst)));
        let all = std::sync::atomic::AtomicU64::new(0);
        for_each_index(&pool, 1000, &|| false, |j| {
            all.fetch_add(j + 1, Ordering::SeqCst);
        });
        assert_eq!(all.into_inner(), 1000 * 1001 / 2, "each index once");
    }
}
