//! The subcommands.

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;
use nmp_ilc::{IterationRecord, Observer, RunReport};

use nmp_ilc_config::config::{self, Setup};
use nmp_ilc_config::external::{ExternalSpec, PlantSource};
use nmp_ilc_config::{Failure, RunOutput};

use crate::output;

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
        let mut setup = config::preset(&preset_name).map_err(Failure::from)?;
        let mut name = preset_name;
        if let Some(path) = &self.config {
            setup = config::load_file_unchecked(path, &setup).map_err(Failure::from)?;
            name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or(name);
        }
        overrides.apply(&mut setup).map_err(Failure::from)?;
        config::validate_with(&setup, overrides).map_err(Failure::from)?;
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
    /// Stop, diverged (exit 3), once ||x_e||_T exceeds FACTOR times its best iteration's (over `[simulation]
    /// growth_factor`; default 100).
    #[arg(long, value_name = "FACTOR", allow_negative_numbers = true)]
    pub growth_factor: Option<f64>,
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
    /// The external-plant protocol: 1 (default) or 2 (the plant answers `hello 2` with its capabilities;
    /// over `[plant] protocol`).
    #[arg(long, value_name = "1|2")]
    pub plant_protocol: Option<u32>,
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
            (Some(source), c) => ExternalSpec {
                source,
                timeout_s: c.map_or(nmp_ilc_config::external::DEFAULT_TIMEOUT_S, |c| c.timeout_s),
                protocol: c.map_or(nmp_ilc_config::external::DEFAULT_PROTOCOL, |c| c.protocol),
            },
            (None, Some(c)) => c.clone(),
            (None, None) => {
                if let Some(p) = self.plant_protocol {
                    return Err(bad(format!(
                        "--plant-protocol {p} needs an external plant (--plant-command, --plant-connect or [plant] \
                         model = \"external\")"
                    )));
                }
                if let Some(t) = self.plant_timeout_s {
                    return Err(bad(format!(
                        "--plant-timeout-s {t} needs an external plant (--plant-command, --plant-connect or [plant] \
                         model = \"external\")"
                    )));
                }
                return Ok(None);
            }
        };
        let spec = ExternalSpec {
            timeout_s: self.plant_timeout_s.unwrap_or(spec.timeout_s),
            protocol: self.plant_protocol.unwrap_or(spec.protocol),
            ..spec
        };
        spec.validate(["--plant-command", "--plant-connect", "--plant-timeout-s", "--plant-protocol"])
            .map_err(Failure::from)?;
        Ok(Some(spec))
    }
}

/// `nmp-ilc config`.
#[derive(Debug, Args)]
pub struct ConfigArgs {
    /// The preset to print.
    #[arg(long, value_name = "NAME", default_value = "paper", value_parser = presets())]
    pub preset: String,
    /// Print the reference of every configuration key instead (Markdown: table, type, unit, default, range,
    /// the plants it applies to; the learning laws' keys), as in docs/book/src/configuration-reference.md.
    #[arg(long, conflicts_with = "preset")]
    pub keys: bool,
}

/// Prints one line per iteration as the run goes, in the plant's units (output, input, excursion).
struct Progress {
    units: (String, String, Option<String>),
}

impl Observer for Progress {
    fn observe_iteration(&mut self, r: &IterationRecord<'_>) {
        let m = r.metrics;
        let (out, input, excursion) = &self.units;
        // The excursion only where the plant defines one (else its maximum is a meaningless 0).
        let excursion = excursion
            .as_ref()
            .map_or(String::new(), |e| format!("  max|{e}| = {}", fixed_or_short(m.excursion_max, 4)));
        say!(
            "k = {:3}  ||x_e||_T = {:.3e}{}  ||y_e||_T = {:.3e}{excursion}  max|u| = {}{}",
            m.iteration,
            m.error_rms,
            config::after_number(out),
            m.redefined_error_rms,
            fixed_or_short(m.input_max, 3),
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
    if args.keys {
        say_text!("{}", nmp_ilc_config::keys::reference_markdown());
        return Ok(());
    }
    let setup = config::preset(&args.preset).map_err(Failure::from)?;
    say_text!("{}", config::to_toml(&setup, &format!("preset {:?}", args.preset)));
    Ok(())
}

pub fn run(args: &RunArgs) -> Result<(), Failure> {
    let overrides = config::Overrides { iterations: args.iterations, growth_factor: args.growth_factor };
    let (mut setup, name) = args.source.resolve_with(&overrides)?;
    config::set_stop_below(&mut setup, args.stop_below).map_err(Failure::from)?;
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
    let out = args.out.clone().unwrap_or_else(|| Path::new("results").join(&name));
    let prepared = nmp_ilc_config::prepare(&setup, &name)?;
    // Everything is checked: lock the folder for the whole command (a second command into it fails at once).
    let folder = output::OutputDir::lock(&out)?;
    let units = setup.units();
    say!(
        "nmp-ilc run: {name}, law {}{}, {} iterations x {} periods of {} s, h = {} s -> {}",
        setup.law,
        setup.start_description().map(|s| format!(" {s}")).unwrap_or_default(),
        setup.simulation.iterations,
        setup.controller.wait_periods + 1,
        setup.reference.period_s,
        setup.simulation.step_s,
        out.display()
    );
    if let Some(spec) = &setup.external {
        say!("plant: external, {} (timeout {} s)", spec.describe(), spec.timeout_s);
    }
    if let Some(line) = default_gain_line(&setup) {
        say!("{line}");
    }
    let result = prepared.run(&mut Progress { units })?;
    if let Some(plant) = &result.external
        && !plant.capabilities.is_empty()
    {
        say!("plant: capabilities {} (none used by this version)", plant.capabilities.join(" "));
    }
    if let Some(plant) = &result.external
        && plant.samples > 0
    {
        say!(
            "plant: {} samples in {:.3} s, {:.1} us per sample (round trip and controller step)",
            plant.samples,
            result.compute_s,
            result.compute_s / plant.samples as f64 * 1e6
        );
    }
    write_run(&out, &name, &setup, &result)?;
    folder.finish()?;
    let what = if setup.external.is_some() { "external plant and learning" } else { "simulation and learning" };
    print_summary(&result.report, result.compute_s, &out, &setup.output_unit(), what);
    match result.failure() {
        Some(failure) => Err(failure),
        None => Ok(()),
    }
}

fn write_run(out: &Path, name: &str, setup: &Setup, result: &RunOutput) -> Result<()> {
    let history = &result.history;
    output::write_atomic(&out.join("config.toml"), config::to_toml(setup, name).as_bytes())?;
    output::write_iterations(out, &result.report, &history.labels.output_names)?;
    output::write_json(&out.join("summary.json"), &result.summary)?;
    output::write_time_histories(out, history)?;
    // A run that stopped during iteration 0 has no recorded period to draw: its figures would be empty axes.
    if result.report.iterations.is_empty() {
        say!("no figures: the run stopped during iteration 0 (whole-run.csv has the samples up to the stop)");
    } else {
        output::plots::write_all(out, history)?;
    }
    Ok(())
}

fn print_summary(report: &RunReport, compute_s: f64, out: &Path, unit: &str, what: &str) {
    let unit = &config::after_number(unit);
    let fmt = |x: Option<usize>| x.map_or("never".to_string(), |k| format!("iteration {k}"));
    say!("---");
    if let (Some(first), Some(last)) = (report.iterations.first(), report.iterations.last()) {
        say!(
            "||x_e||_T: {:.3e}{unit} at iteration 0 -> {:.3e}{unit} at iteration {}",
            first.error_rms,
            last.error_rms,
            last.iteration
        );
    }
    say!(
        "below 1e-3{unit}: {}; below 1e-4{unit}: {}",
        fmt(report.first_iteration_below(1e-3)),
        fmt(report.first_iteration_below(1e-4))
    );
    say!("compute: {:.1} ms ({what})", compute_s * 1e3);
    if let Some(stop) = &report.stop {
        say!("STOPPED at iteration {}: {}", stop.iteration, stop.error);
    }
    if let Some(c) = &report.converged {
        say!(
            "converged at iteration {}: ||x_e||_T = {:.3e} is below the tolerance {:e}",
            c.iteration,
            c.error_rms,
            c.tolerance_m
        );
    }
    say!("results and figures in {}", out.display());
}

/// The header line that states a defaulted gain: a config that brought its own plant and gave none takes
/// `learning_rate = -rho` for the paper and naive laws.
pub fn default_gain_line(setup: &Setup) -> Option<String> {
    let uses_rate = matches!(setup.law, "paper" | "naive");
    let Some(nmp_ilc::KeyValue::Real(kappa)) = setup.keys.get("learning_rate") else { return None };
    (setup.gain_from_rho && uses_rate).then(|| {
        format!(
            "gain: learning_rate = {kappa} 1/s, the default -rho for a config with its own plant (dead-beat at DC; \
             give [controller] learning_gain or learning_rate to choose another)"
        )
    })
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
