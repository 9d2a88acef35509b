//! The subcommands.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use nmp_ilc::{IterationRecord, Observer, RunReport};

use crate::Failure;
use crate::config::{self, Setup};
use crate::external::{ExternalSpec, PlantSource};
use crate::output::{self, DesignSummary, Summary, history::ReferenceSeries, history::RunHistory};

/// The values of `--preset`, from [`config::PRESETS`] (listed in the help, checked by clap).
fn presets() -> clap::builder::PossibleValuesParser {
    clap::builder::PossibleValuesParser::new(config::PRESETS.iter().copied())
}

/// Where an experiment comes from.
#[derive(Debug, Args, Clone)]
pub struct Source {
    /// A named preset (default `paper`).
    #[arg(long, value_name = "NAME", value_parser = presets())]
    pub preset: Option<String>,
    /// A TOML config file; its keys override the preset (`paper` when --preset is not given).
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
}

impl Source {
    /// The resolved setup and a name for it (the preset or the config file's stem).
    pub fn resolve(&self) -> Result<(Setup, String), Failure> {
        self.resolve_with(&config::Overrides::default())
    }

    /// [`Source::resolve`] with command-line `overrides` set before the setup is validated.
    pub fn resolve_with(&self, overrides: &config::Overrides) -> Result<(Setup, String), Failure> {
        let preset_name = self.preset.clone().unwrap_or_else(|| "paper".to_string());
        let mut setup = config::preset(&preset_name).map_err(Failure::BadInput)?;
        let mut name = preset_name;
        if let Some(path) = &self.config {
            let text = config::read_config_file(path).map_err(Failure::BadInput)?;
            setup = config::load_unchecked(&text, &path.display().to_string(), &setup).map_err(Failure::BadInput)?;
            name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or(name);
        }
        overrides.apply(&mut setup).map_err(Failure::BadInput)?;
        config::validate_with(&setup, overrides).map_err(Failure::BadInput)?;
        for w in config::warnings(&setup) {
            eprintln!("warning: {w}");
        }
        Ok((setup, name))
    }
}

/// `nmp-ilc run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub source: Source,
    /// Output folder (default `results/<preset-or-config-name>`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Override `[simulation] iterations`.
    #[arg(long, value_name = "N")]
    pub iterations: Option<usize>,
    /// Stop, converged, once ||x_e||_T falls below TOL (over `[simulation] stop_below_m`).
    #[arg(long, value_name = "TOL", allow_negative_numbers = true)]
    pub stop_below: Option<f64>,
    /// Run against an external plant: start CMD (split as a shell would, with quotes) and speak the
    /// external-plant protocol over its stdin/stdout; the config's `[model]` is the nominal model.
    #[arg(long, value_name = "CMD", conflicts_with = "plant_connect")]
    pub plant_command: Option<String>,
    /// Run against an external plant listening on TCP at HOST:PORT (the same protocol).
    #[arg(long, value_name = "HOST:PORT")]
    pub plant_connect: Option<String>,
    /// Seconds to wait for each answer of an external plant (default 10; over `[plant] timeout_s`).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub plant_timeout_s: Option<f64>,
}

impl RunArgs {
    /// The external plant of the flags (over the config's `[plant] model = "external"`), or None.
    fn external(&self, configured: Option<&ExternalSpec>) -> Result<Option<ExternalSpec>, Failure> {
        let bad = |m: String| Failure::BadInput(anyhow::anyhow!(m));
        let source = match (&self.plant_command, &self.plant_connect) {
            (Some(cmd), _) => {
                let argv = shlex::split(cmd).ok_or_else(|| {
                    bad(format!("invalid --plant-command {cmd:?}: unbalanced quotes or a trailing \\"))
                })?;
                Some(PlantSource::Command(argv))
            }
            (None, Some(addr)) => Some(PlantSource::Connect(addr.clone())),
            (None, None) => None,
        };
        let spec = match (source, configured) {
            (Some(source), c) => {
                ExternalSpec { source, timeout_s: c.map_or(crate::external::DEFAULT_TIMEOUT_S, |c| c.timeout_s) }
            }
            (None, Some(c)) => c.clone(),
            (None, None) => {
                if let Some(t) = self.plant_timeout_s {
                    return Err(bad(format!(
                        "--plant-timeout-s {t} needs an external plant (--plant-command, --plant-connect or [plant] \
                         model = \"external\")"
                    )));
                }
                return Ok(None);
            }
        };
        let spec = ExternalSpec { timeout_s: self.plant_timeout_s.unwrap_or(spec.timeout_s), ..spec };
        spec.validate("--plant-command", "--plant-connect", "--plant-timeout-s").map_err(Failure::BadInput)?;
        Ok(Some(spec))
    }
}

/// `nmp-ilc config`.
#[derive(Debug, Args)]
pub struct ConfigArgs {
    /// The preset to print.
    #[arg(long, value_name = "NAME", default_value = "paper", value_parser = presets())]
    pub preset: String,
}

/// Prints one line per iteration as the run goes, in the plant's units (output, input, excursion).
struct Progress {
    units: (String, String, String),
}

impl Observer for Progress {
    fn observe_iteration(&mut self, r: &IterationRecord<'_>) {
        let m = r.metrics;
        let (out, input, excursion) = &self.units;
        println!(
            "k = {:3}  ||x_e||_T = {:.3e}{}  ||y_e||_T = {:.3e}  max|{excursion}| = {}  max|u| = {}{}",
            m.iteration,
            m.xe_rms_m,
            config::after_number(out),
            m.ye_rms,
            fixed_or_short(m.theta_max_rad, 4),
            fixed_or_short(m.u_max_n, 3),
            config::after_number(input)
        );
    }
}

/// `value` with `decimals` decimals while moderate (below 1e6), else in exponential form: a huge input
/// (a plant reporting 1e160) does not print as hundreds of digits.
fn fixed_or_short(value: f64, decimals: usize) -> String {
    if value.is_finite() && value.abs() < 1e6 { format!("{value:.decimals$}") } else { format!("{value:.3e}") }
}

pub fn config(args: &ConfigArgs) -> Result<(), Failure> {
    let setup = config::preset(&args.preset).map_err(Failure::BadInput)?;
    print!("{}", config::to_toml(&setup, &format!("preset {:?}", args.preset)));
    Ok(())
}

pub fn design_summary(setup: &Setup) -> Result<DesignSummary> {
    let e = &setup.experiment;
    let pair = |z: &num_complex::Complex64| [z.re, z.im];
    let general = |d: &nmp_ilc::LinearDesign, names: Vec<String>| {
        let mut poles: Vec<f64> = d.closed_loop_poles().iter().map(|p| p.re).collect();
        poles.sort_by(f64::total_cmp);
        DesignSummary {
            closed_loop_eigenvalues_re: poles,
            b0: d.b0(),
            rho: d.rho(),
            relative_degree: d.relative_degree(),
            feedback_gain_on_state: d.gain().iter().copied().collect(),
            state_names: names,
            zeros: d.zeros().iter().map(pair).collect(),
            unstable_zeros: d.unstable_zeros().iter().map(pair).collect(),
            ..DesignSummary::default()
        }
    };
    match setup.general()? {
        Some(g) => {
            let c = g.controller()?;
            let eq = setup.equations.as_deref().context("equations setup")?;
            let d = c.design();
            let rows = |m: &nmp_ilc::DMatrix<f64>| -> Vec<Vec<f64>> {
                m.row_iter().map(|r| r.iter().copied().collect()).collect()
            };
            let square = eq.plant.inputs.len() > 1;
            Ok(DesignSummary {
                output: eq.plant.outputs.join(", "),
                output_unit: eq.output_unit.clone(),
                input_unit: eq.input_unit.clone(),
                decoupling_matrix: square.then(|| rows(d.decoupling())),
                relative_degrees: square.then(|| d.relative_degrees().to_vec()),
                feedback_gain_matrix: square.then(|| rows(d.gains())),
                output_names: square.then(|| eq.plant.resolved_output_names()),
                input_names: square.then(|| eq.plant.inputs.clone()),
                ..general(d, nmp_ilc::SmoothPlant::state_names(&g.model))
            })
        }
        None => {
            let d = e.design()?;
            let eig: Vec<f64> = d.closed_loop_eigenvalues()?.iter().map(|l| l.re).collect();
            let poles = [num_complex::Complex64::new(-e.controller.c0, 0.0)];
            let c = nmp_ilc::GeneralController::new(e.model, vec![0.0; 4], 0.0, &poles, e.controller.rho)?;
            let names = nmp_ilc::SmoothPlant::state_names(&e.model);
            Ok(DesignSummary {
                q1_rad_s: Some(d.q1()),
                b0_per_kg: Some(d.b0()),
                feedback_gain_k: Some(d.gain().iter().copied().collect()),
                closed_loop_eigenvalues_re: eig,
                s1_bar: Some(d.s1_bar()),
                p1_bar: Some(d.p1_bar()),
                output: "x_c".into(),
                output_unit: "m".into(),
                input_unit: "N".into(),
                ..general(c.design(), names)
            })
        }
    }
}

/// One period of the reference of every tracked output (`reference`, the common one, for the cart-pole),
/// sampled at the setup's step: m values per sample for a plant with m tracked outputs.
pub fn reference_series(
    setup: &Setup,
    reference: &nmp_ilc::PeriodicReference,
    samples: usize,
) -> Result<ReferenceSeries> {
    let h = setup.experiment.simulation.step_s;
    match setup.general()? {
        Some(g) => Ok(ReferenceSeries::sample_many(&g.references()?, h, samples)),
        None => Ok(ReferenceSeries::sample(reference, h, samples)),
    }
}

/// A general plant's names and units for the CSV headers and figures (None: the cart-pole of eq. (2)).
pub fn plant_labels(setup: &Setup) -> Option<output::history::PlantLabels> {
    setup.equations.as_deref().map(|eq| output::history::PlantLabels {
        state_names: eq.plant.state_names(),
        output: eq.plant.outputs.join(", "),
        output_unit: eq.output_unit.clone(),
        input_unit: eq.input_unit.clone(),
        excursion: eq.plant.excursion.join(", "),
        output_names: if eq.plant.outputs.len() > 1 {
            eq.plant.resolved_output_names()
        } else {
            eq.plant.outputs.clone()
        },
        input_names: eq.plant.inputs.clone(),
        output_units: if eq.output_units.is_empty() { vec![eq.output_unit.clone()] } else { eq.output_units.clone() },
        input_units: if eq.input_units.is_empty() { vec![eq.input_unit.clone()] } else { eq.input_units.clone() },
    })
}

pub fn run(args: &RunArgs) -> Result<(), Failure> {
    let overrides = config::Overrides { iterations: args.iterations };
    let (mut setup, name) = args.source.resolve_with(&overrides)?;
    config::set_stop_below(&mut setup, args.stop_below).map_err(Failure::BadInput)?;
    setup.external = args.external(setup.external.as_ref())?;
    if setup.external.is_some() && setup.rig.affects_plant() {
        // The plant's own delay, quantization, noise and rate estimate are its own: only the DAC limit stays.
        eprintln!(
            "warning: with an external plant only [rig] input_limit applies; delay_samples, quantization, noise_std \
             and velocity_estimate are the plant's own and are ignored"
        );
        setup.rig = nmp_ilc::rig::RigEffects {
            input_limit: setup.rig.input_limit,
            input_limits: setup.rig.input_limits.clone(),
            ..Default::default()
        };
    }
    let experiment = setup.experiment;
    // `run` keeps every sample for its figures and CSVs: refuse runs that would not fit.
    let (k, n_k) = (experiment.simulation.iterations as f64, experiment.controller.wait_periods as f64);
    let samples = experiment.reference.period_s / experiment.simulation.step_s;
    let history_gib = k * samples * (3.0 * (n_k + 1.0) + 11.0) * 8.0 * 3.5 / f64::from(1u32 << 30);
    if history_gib > 4.0 {
        return Err(Failure::BadInput(anyhow::anyhow!(
            "{} with [controller] wait_periods = {} and {} steps per period would keep about {} GiB of time \
             histories (in memory and in its CSV files): at most 4 GiB; use fewer iterations or a coarser step, or \
             `nmp-ilc robustness`/`sweep`, which keep none",
            overrides.iterations_label(&setup),
            experiment.controller.wait_periods,
            config::short(samples.round()),
            config::approx(history_gib),
        )));
    }
    let out = args.out.clone().unwrap_or_else(|| Path::new("results").join(&name));
    let reference = experiment.reference().map_err(|e| Failure::BadInput(e.into()))?;
    let n = nmp_ilc::samples_per_period(reference.period_s(), experiment.simulation.step_s)
        .map_err(|e| Failure::BadInput(e.into()))?;
    // Everything is checked: lock the folder for the whole command (a second command into it fails at once).
    let folder = output::OutputDir::lock(&out)?;
    let series = reference_series(&setup, &reference, n).map_err(Failure::BadInput)?;
    let mut history = RunHistory::new(series);
    history.reserve(experiment.simulation.iterations, experiment.controller.wait_periods + 1, n);
    history.labels = plant_labels(&setup);
    let units = match setup.equations.as_deref() {
        Some(eq) => (
            eq.output_unit.clone(),
            eq.input_unit.clone(),
            if eq.plant.excursion.is_empty() { "excursion".to_string() } else { eq.plant.excursion.join(", ") },
        ),
        None => ("m".to_string(), "N".to_string(), "theta".to_string()),
    };
    println!(
        "nmp-ilc run: {name}, law {}{}, {} iterations x {} periods of {} s, h = {} s -> {}",
        setup.law,
        if setup.initial == nmp_ilc::InitialFeedforward::ModelInverse { " from the model inverse" } else { "" },
        experiment.simulation.iterations,
        experiment.controller.wait_periods + 1,
        experiment.reference.period_s,
        experiment.simulation.step_s,
        out.display()
    );
    let start = Instant::now();
    let mut observer = (&mut history, Progress { units });
    let (report, plant_end) = match &setup.external {
        None => (setup.run_on(&experiment, &mut observer).map_err(Failure::BadInput)?, None),
        Some(spec) => {
            let mut controller = setup.learning_controller().map_err(Failure::BadInput)?;
            println!("plant: external, {} (timeout {} s)", spec.describe(), spec.timeout_s);
            let mut plant = spec
                .open(experiment.simulation.step_s, &setup.state_names())
                .map_err(|e| Failure::PlantFailed(format!("{e} (nothing was run; no results written)")))?;
            let report = controller.run_against(&mut plant, &mut observer);
            let samples = plant.lines_read().saturating_sub(1);
            let end = if matches!(report.reason, Some(nmp_ilc::StopReason::PlantFailed(_))) {
                drop(plant); // killed and reaped
                None
            } else {
                plant.finish(samples).err()
            };
            let elapsed = start.elapsed().as_secs_f64();
            if samples > 0 {
                println!(
                    "plant: {samples} samples in {elapsed:.3} s, {:.1} us per sample (round trip and controller step)",
                    elapsed / samples as f64 * 1e6
                );
            }
            (report, end)
        }
    };
    let compute_s = start.elapsed().as_secs_f64();

    write_run(&out, &name, &setup, &report, &history, compute_s)?;
    folder.finish()?;
    let what = if setup.external.is_some() { "external plant and learning" } else { "simulation and learning" };
    print_summary(&report, compute_s, &out, &setup.output_unit(), what);
    match (&report.reason, &report.stop, plant_end) {
        (Some(nmp_ilc::StopReason::PlantFailed(stop)), _, _) => {
            Err(Failure::PlantFailed(format!("iteration {}: {}", stop.iteration, stop.error)))
        }
        (_, Some(stop), _) => Err(Failure::Diverged(format!("iteration {}: {}", stop.iteration, stop.error))),
        (_, None, Some(e)) => Err(Failure::PlantFailed(format!("after the run (results written): {e}"))),
        (_, None, None) => Ok(()),
    }
}

fn write_run(
    out: &Path,
    name: &str,
    setup: &Setup,
    report: &RunReport,
    history: &RunHistory,
    compute_s: f64,
) -> Result<()> {
    let e = &setup.experiment;
    output::write_atomic(&out.join("config.toml"), config::to_toml(setup, name).as_bytes())?;
    let output_names = history.labels.as_ref().map_or(Vec::new(), |l| l.output_names.clone());
    output::write_iterations(out, report, &output_names)?;
    let summary = Summary::new(name, setup.law, e.simulation.iterations, report, compute_s, design_summary(setup)?);
    output::write_json(&out.join("summary.json"), &summary)?;
    output::write_time_histories(out, history)?;
    output::plots::write_all(out, history)?;
    Ok(())
}

fn print_summary(report: &RunReport, compute_s: f64, out: &Path, unit: &str, what: &str) {
    let unit = &config::after_number(unit);
    let fmt = |x: Option<usize>| x.map_or("never".to_string(), |k| format!("iteration {k}"));
    println!("---");
    if let (Some(first), Some(last)) = (report.iterations.first(), report.iterations.last()) {
        println!(
            "||x_e||_T: {:.3e}{unit} at iteration 0 -> {:.3e}{unit} at iteration {}",
            first.xe_rms_m, last.xe_rms_m, last.iteration
        );
    }
    println!(
        "below 1e-3{unit}: {}; below 1e-4{unit}: {}",
        fmt(report.first_iteration_below(1e-3)),
        fmt(report.first_iteration_below(1e-4))
    );
    println!("compute: {:.1} ms ({what})", compute_s * 1e3);
    if let Some(stop) = &report.stop {
        println!("STOPPED at iteration {}: {}", stop.iteration, stop.error);
    }
    if let Some(c) = &report.converged {
        println!(
            "converged at iteration {}: ||x_e||_T = {:.3e} is below the tolerance {:e}",
            c.iteration, c.xe_rms_m, c.tolerance_m
        );
    }
    println!("results and figures in {}", out.display());
}

#[cfg(test)]
mod tests {
    #[test]
    fn progress_numbers_stay_short() {
        assert_eq!(super::fixed_or_short(1.5, 3), "1.500");
        assert_eq!(super::fixed_or_short(1.378e162, 3), "1.378e162");
        assert_eq!(super::fixed_or_short(f64::NAN, 4), "NaN");
    }
}
