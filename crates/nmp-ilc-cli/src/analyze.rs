//! `nmp-ilc analyze`: the linear theory next to the simulation. For the case and each corner, the TRUE plant
//! linearized under the NOMINAL design and inversion, its sampled learning map per harmonic and the paper
//! law's contraction `|1 + k_l H_true(m)|`, and the linear prediction of ||x_e||_T per iteration.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow};
use clap::Args;
use nmp_ilc::{IterationRecord, LawSpec, Observer, SampledMap, linearize_at, samples_per_period};
use num_complex::Complex64;
use rayon::prelude::*;
use rustfft::FftPlanner;

use crate::campaigns::{CampaignCase, CampaignOptions, campaign_cases};
use crate::commands::Source;
use crate::output::{self, num, plots};
use nmp_ilc_config::Failure;
use nmp_ilc_config::config::Setup;

/// `nmp-ilc analyze`.
#[derive(Debug, Args)]
pub struct AnalyzeArgs {
    #[command(flatten)]
    pub source: Source,
    #[command(flatten)]
    pub options: CampaignOptions,
    /// Highest harmonic of T tabulated (the contraction is checked up to it).
    #[arg(long, value_name = "M", default_value_t = 20)]
    pub max_harmonic: usize,
    /// Output folder (default `results/<name>-analyze`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// The analysis of one case.
struct CaseAnalysis {
    /// H_true at harmonics 0 ..= N/2 - 1.
    map: Vec<Complex64>,
    /// |1 + k_l H_true|.
    contraction: Vec<f64>,
    /// ||x_e||_T predicted after the last iteration.
    predicted_final_error_rms: f64,
    /// Spectral radius of the sampled true loop under the nominal design.
    spectral_radius: f64,
}

/// Keeps the recorded x_e of iteration 0.
#[derive(Default)]
struct FirstError(Vec<f64>);

impl Observer for FirstError {
    fn observe_iteration(&mut self, record: &IterationRecord<'_>) {
        if self.0.is_empty() {
            self.0 = record.period.tracking_error.clone();
        }
    }
}

/// The true plant's sampled learning map under the nominal design (linearized at the nominal equilibrium,
/// t = 0, exactly by jets: an exact Coulomb sign has no linearization and drops out, like the disturbance;
/// viscous friction and a smoothed sign stay).
fn true_map(setup: &Setup) -> Result<SampledMap> {
    let g = setup.one_experiment()?;
    let c = g.controller()?;
    let lin = linearize_at(&g.plant, c.equilibrium_state(), c.equilibrium_input(), 0.0, false)?;
    let d = c.design();
    Ok(SampledMap::with_sampled_feedback(&lin.a, &lin.b, d.gain(), d.c_y(), &d.inversion(), setup.simulation.step_s)?)
}

fn analyze_case(case: &CampaignCase) -> Result<CaseAnalysis> {
    let setup = &case.setup;
    let samples = samples_per_period(setup.reference.period_s, setup.simulation.step_s)?;
    let map = true_map(setup)?;
    let top = (samples / 2).saturating_sub(1);
    let values: Vec<Complex64> = (0..=top).map(|m| map.at_harmonic(samples, m)).collect::<nmp_ilc::Result<_>>()?;
    let k_l = setup.controller.learning_gain;
    let contraction: Vec<f64> = values.iter().map(|h| (1.0 + k_l * h).norm()).collect();
    // Iteration 0 (v = 0) on the true plant, then each harmonic of x_e scaled by its contraction per iteration.
    let mut one = setup.clone();
    one.simulation.iterations = 1;
    let mut first = FirstError::default();
    one.run_law(&LawSpec::None, &mut first)?;
    let x0 = first.0;
    let predicted_final_error_rms = if x0.len() == samples {
        let mut buf: Vec<Complex64> = x0.iter().map(|&v| Complex64::new(v, 0.0)).collect();
        FftPlanner::<f64>::new().plan_fft_forward(samples).process(&mut buf);
        let n = samples as f64;
        let steps = setup.simulation.iterations.saturating_sub(1) as i32;
        let mut energy = 0.0;
        for (m, b) in buf.iter().enumerate() {
            let k = m.min(samples - m);
            let rate = contraction.get(k).copied().unwrap_or(1.0);
            energy += (b.norm() / n).powi(2) * rate.powi(2 * steps);
        }
        energy.sqrt()
    } else {
        f64::NAN
    };
    Ok(CaseAnalysis { map: values, contraction, predicted_final_error_rms, spectral_radius: map.spectral_radius() })
}

/// The leading columns of analyze-summary.csv, single-input and square.
const SUMMARY_COLUMNS: [&str; 5] = ["case", "predicted", "max_contraction", "worst_harmonic", "first_growing_harmonic"];

/// The harmonic with the largest contraction and that contraction (0 and 0 for an empty band).
fn worst_harmonic(contraction: impl Iterator<Item = f64>) -> (usize, f64) {
    contraction.enumerate().fold((0, 0.0f64), |(wi, wv), (i, v)| if v > wv { (i, v) } else { (wi, wv) })
}

/// The interval of k_l that contracts every harmonic up to `max_harmonic`: per harmonic
/// `k (k |H|^2 + 2 Re H) < 0`, i.e. `(-2 Re H / |H|^2, 0)` where `Re H > 0`.
fn gain_interval(map: &[Complex64]) -> Option<(f64, f64)> {
    let (mut low, mut high) = (f64::NEG_INFINITY, f64::INFINITY);
    for h in map {
        let bound = -2.0 * h.re / h.norm_sqr();
        if !bound.is_finite() || h.re == 0.0 {
            return None;
        }
        if h.re > 0.0 {
            low = low.max(bound);
            high = high.min(0.0);
        } else {
            low = low.max(0.0);
            high = high.min(bound);
        }
    }
    (low < high).then_some((low, high))
}

/// `--max-harmonic` must be in 1 ..= N/2 - 1 for the setup's N samples per period.
fn check_max_harmonic(args: &AnalyzeArgs, setup: &Setup) -> Result<(), Failure> {
    let samples = samples_per_period(setup.reference.period_s, setup.simulation.step_s)
        .map_err(|x| Failure::BadInput(anyhow!("[simulation] {x}")))?;
    if args.max_harmonic == 0 || 2 * args.max_harmonic >= samples {
        return Err(Failure::BadInput(anyhow!(
            "invalid --max-harmonic {}: must be in 1 ..= {} (below N/2 for N = {samples} samples per period)",
            args.max_harmonic,
            (samples / 2).saturating_sub(1)
        )));
    }
    Ok(())
}

pub fn analyze(args: &AnalyzeArgs) -> Result<(), Failure> {
    let (setup, name) = args.source.resolve()?;
    args.options.check()?;
    if setup.channels() > 1 {
        return analyze_square(args, &setup, &name);
    }
    check_max_harmonic(args, &setup)?;
    let spread = args.options.spread_for(&setup);
    // The corners of the uncertain parameters; the nominal case alone when there are none.
    let corners = !setup.robust_parameters().is_empty();
    let cases = campaign_cases(&setup, spread, corners, args.options.growth_factor_for(&setup))?;
    let out = args.out.clone().unwrap_or_else(|| Path::new("results").join(format!("{name}-analyze")));
    let folder = output::OutputDir::lock(&out)?;
    say!(
        "nmp-ilc analyze: {name}, k_l = {}, {} cases, harmonics 0 ..= {} of T = {} s -> {}",
        setup.controller.learning_gain,
        cases.len(),
        args.max_harmonic,
        setup.reference.period_s,
        out.display()
    );
    let analyses: Vec<CaseAnalysis> = cases
        .par_iter()
        .map(|c| analyze_case(c).with_context(|| format!("case {}", c.name)))
        .collect::<Result<_>>()
        .map_err(Failure::BadInput)?;
    let period = setup.reference.period_s;
    let mh = args.max_harmonic;
    let rows = cases.iter().zip(&analyses).flat_map(|(c, a)| {
        (0..=mh).map(move |m| {
            vec![
                c.name.clone(),
                m.to_string(),
                num(m as f64 / period),
                num(a.map[m].re),
                num(a.map[m].im),
                num(a.contraction[m]),
            ]
        })
    });
    output::write_csv(
        &out.join("analyze.csv"),
        &["case", "harmonic", "frequency_hz", "h_true_re", "h_true_im", "contraction"],
        rows,
    )?;
    let mut printed = Vec::new();
    let summary_rows: Vec<Vec<String>> = cases
        .iter()
        .zip(&analyses)
        .map(|(c, a)| {
            let band = &a.contraction[..=mh];
            let (worst, max) = worst_harmonic(band.iter().copied());
            let growing = a.contraction.iter().position(|&v| v >= 1.0);
            let unstable = a.spectral_radius >= 1.0;
            let predicted = if unstable || max >= 1.0 { "diverges" } else { "converges" };
            let gains = gain_interval(&a.map[..=mh]);
            printed.push((c.name.clone(), predicted, max, worst, growing, gains, a.predicted_final_error_rms));
            vec![
                c.name.clone(),
                predicted.to_string(),
                num(max),
                worst.to_string(),
                growing.map_or(String::new(), |g| g.to_string()),
                gains.map_or(String::new(), |g| num(g.0)),
                gains.map_or(String::new(), |g| num(g.1)),
                if a.predicted_final_error_rms.is_finite() { num(a.predicted_final_error_rms) } else { String::new() },
            ]
        })
        .collect();
    output::write_csv(
        &out.join("analyze-summary.csv"),
        &[&SUMMARY_COLUMNS[..], &["gain_low", "gain_high", "predicted_final_error_rms"]].concat(),
        summary_rows,
    )?;
    output::write_atomic(&out.join("config.toml"), nmp_ilc_config::config::to_toml(&cases[0].setup, &name).as_bytes())?;
    let curves: Vec<plots::Curve> = cases
        .iter()
        .zip(&analyses)
        .map(|(c, a)| plots::Curve {
            label: c.name.clone(),
            points: (0..=mh).map(|m| (m as f64 / period, a.contraction[m])).collect(),
            stopped: false,
        })
        .collect();
    plots::line_curves(
        &out,
        "analyze",
        &format!("Paper law's contraction |1 + k_l H_true| per harmonic ({name})"),
        "frequency [Hz]",
        "|1 + k_l H_true(j w)|",
        &curves,
        1.0,
    )?;
    folder.finish()?;
    say!(
        "{:<24} {:>9} {:>8} {:>6} {:>8} {:>21} {:>12}",
        "case",
        "predicted",
        "max",
        "at m",
        "grows m",
        "k_l interval",
        "final x_e"
    );
    for (case, predicted, max, worst, growing, gains, fin) in printed {
        let gains = gains.map_or("empty".to_string(), |g| {
            format!("({}, {})", nmp_ilc_config::config::approx(g.0), nmp_ilc_config::config::approx(g.1))
        });
        say!(
            "{case:<24} {predicted:>9} {max:>8.4} {worst:>6} {:>8} {gains:>21} {:>12}",
            growing.map_or("-".to_string(), |g| g.to_string()),
            crate::campaigns::table_number(fin)
        );
    }
    say!("---\nresults in {}", out.display());
    Ok(())
}

/// kappa [1/s] of a square setup's paper law: `[controller] learning_rate`, else k_l b0 for one input.
fn learning_rate_of(setup: &Setup) -> Result<f64> {
    match setup.keys.get("learning_rate") {
        Some(nmp_ilc::KeyValue::Real(k)) => Ok(*k),
        _ => Err(anyhow!(
            "[controller] learning_rate (kappa [1/s]) is needed to analyze a plant with several inputs \
             (learning_gain k_l is for single-input plants)"
        )),
    }
}

/// One case of a square plant: per harmonic the true m x m learning map H_true and the paper law's error
/// update `E = I + kappa H_true D^-1` (the feedforward error's `I + kappa D^-1 H_true` has the same
/// eigenvalues): its spectral radius (convergence) and largest singular value (the bound on the error's
/// growth in one iteration).
struct SquareAnalysis {
    /// H_true per harmonic (m x m, row-major).
    maps: Vec<Vec<Complex64>>,
    /// (spectral radius, largest singular value) of E per harmonic.
    contraction: Vec<(f64, f64)>,
    /// Spectral radius of the sampled true loop under the nominal design.
    spectral_radius: f64,
}

fn analyze_square_case(case: &CampaignCase, kappa: f64, max_harmonic: usize) -> Result<SquareAnalysis> {
    let setup = &case.setup;
    let samples = samples_per_period(setup.reference.period_s, setup.simulation.step_s)?;
    let map = true_map(setup)?;
    let g = setup.one_experiment()?;
    let controller = g.controller()?;
    let d_inverse = controller.design().decoupling_inverse().clone();
    let mut maps = Vec::with_capacity(max_harmonic + 1);
    let mut contraction = Vec::with_capacity(max_harmonic + 1);
    for k in 0..=max_harmonic {
        let h = map.at_harmonic_matrix(samples, k)?;
        maps.push((0..h.nrows()).flat_map(|i| (0..h.ncols()).map(move |j| (i, j))).map(|ij| h[ij]).collect());
        let update = map.error_update_at_harmonic(samples, k, kappa, &d_inverse)?;
        let c = nmp_ilc::Contraction::of(&update)?;
        contraction.push((c.spectral_radius, c.largest_singular_value));
    }
    Ok(SquareAnalysis { maps, contraction, spectral_radius: map.spectral_radius() })
}

/// `analyze` of a plant with m > 1 inputs: `analyze.csv` with, per case and harmonic, the spectral radius
/// (`contraction`) and the largest singular value of `I + kappa H_true D^-1` and the entries of H_true;
/// `analyze-summary.csv` with the worst harmonic.
fn analyze_square(args: &AnalyzeArgs, setup: &Setup, name: &str) -> Result<(), Failure> {
    check_max_harmonic(args, setup)?;
    let kappa = learning_rate_of(setup).map_err(Failure::BadInput)?;
    let spread = args.options.spread_for(setup);
    let corners = !setup.robust_parameters().is_empty();
    let cases = campaign_cases(setup, spread, corners, args.options.growth_factor_for(setup))?;
    let out = args.out.clone().unwrap_or_else(|| Path::new("results").join(format!("{name}-analyze")));
    let folder = output::OutputDir::lock(&out)?;
    let m = setup.channels();
    say!(
        "nmp-ilc analyze: {name}, {m} inputs, kappa = {kappa} 1/s, {} cases, harmonics 0 ..= {} of T = {} s -> {}",
        cases.len(),
        args.max_harmonic,
        setup.reference.period_s,
        out.display()
    );
    let mh = args.max_harmonic;
    let analyses: Vec<SquareAnalysis> = cases
        .par_iter()
        .map(|c| analyze_square_case(c, kappa, mh).with_context(|| format!("case {}", c.name)))
        .collect::<Result<_>>()
        .map_err(Failure::BadInput)?;
    let period = setup.reference.period_s;
    let mut header: Vec<String> =
        ["case", "harmonic", "frequency_hz", "contraction", "largest_singular_value"].map(String::from).to_vec();
    for i in 1..=m {
        for j in 1..=m {
            header.push(format!("h_true_{i}{j}_re"));
            header.push(format!("h_true_{i}{j}_im"));
        }
    }
    let rows = cases.iter().zip(&analyses).flat_map(|(c, a)| {
        (0..=mh).map(move |k| {
            let mut row = vec![
                c.name.clone(),
                k.to_string(),
                num(k as f64 / period),
                num(a.contraction[k].0),
                num(a.contraction[k].1),
            ];
            for h in &a.maps[k] {
                row.push(num(h.re));
                row.push(num(h.im));
            }
            row
        })
    });
    let header_refs: Vec<&str> = header.iter().map(String::as_str).collect();
    output::write_csv(&out.join("analyze.csv"), &header_refs, rows)?;
    let mut printed = Vec::new();
    let summary_rows: Vec<Vec<String>> = cases
        .iter()
        .zip(&analyses)
        .map(|(c, a)| {
            let (worst, max) = worst_harmonic(a.contraction.iter().map(|&(r, _)| r));
            let max_sigma = a.contraction.iter().fold(0.0f64, |acc, &(_, s)| acc.max(s));
            let growing = a.contraction.iter().position(|&(r, _)| r >= 1.0);
            let predicted = if a.spectral_radius >= 1.0 || max >= 1.0 { "diverges" } else { "converges" };
            printed.push((c.name.clone(), predicted, max, worst, max_sigma, growing));
            vec![
                c.name.clone(),
                predicted.to_string(),
                num(max),
                worst.to_string(),
                growing.map_or(String::new(), |g| g.to_string()),
                num(max_sigma),
                num(a.spectral_radius),
            ]
        })
        .collect();
    output::write_csv(
        &out.join("analyze-summary.csv"),
        &[&SUMMARY_COLUMNS[..], &["max_singular_value", "loop_spectral_radius"]].concat(),
        summary_rows,
    )?;
    output::write_atomic(&out.join("config.toml"), nmp_ilc_config::config::to_toml(&cases[0].setup, name).as_bytes())?;
    let curves: Vec<plots::Curve> = cases
        .iter()
        .zip(&analyses)
        .map(|(c, a)| plots::Curve {
            label: c.name.clone(),
            points: (0..=mh).map(|k| (k as f64 / period, a.contraction[k].0)).collect(),
            stopped: false,
        })
        .collect();
    plots::line_curves(
        &out,
        "analyze",
        &format!("Paper law's contraction per harmonic: spectral radius of I + kappa H_true D^-1 ({name})"),
        "frequency [Hz]",
        "rho(I + kappa H_true D^-1)",
        &curves,
        1.0,
    )?;
    folder.finish()?;
    say!("{:<24} {:>9} {:>8} {:>6} {:>10} {:>8}", "case", "predicted", "max rho", "at m", "max sigma", "grows m");
    for (case, predicted, max, worst, sigma, growing) in printed {
        say!(
            "{case:<24} {predicted:>9} {max:>8.4} {worst:>6} {sigma:>10.4} {:>8}",
            growing.map_or("-".to_string(), |g| g.to_string())
        );
    }
    say!("---\nresults in {}", out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gain_interval_is_where_every_harmonic_contracts() {
        let map = [Complex64::new(0.1, 0.0), Complex64::new(0.05, -0.05)];
        let (lo, hi) = gain_interval(&map).unwrap();
        assert!((lo - (-20.0)).abs() < 1e-12 && hi.abs() < 1e-15, "{lo} {hi}");
        for k in [lo * 0.99, lo * 0.5, -1e-3] {
            assert!(map.iter().all(|h| (1.0 + k * h).norm() < 1.0), "{k}");
        }
        assert!(map.iter().any(|h| (1.0 + lo * 1.01 * h).norm() >= 1.0));
        assert!(gain_interval(&[Complex64::new(0.1, 0.0), Complex64::new(-0.1, 0.0)]).is_none());
    }
}
