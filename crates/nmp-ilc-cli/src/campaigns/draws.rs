//! What a sweep draws: the cart-pole's m_c, m_p, l (and optionally disturbance and friction) or named
//! parameters of an equations plant, each sample's plant from (seed, index) alone, and the drawn columns of
//! samples.csv.

use anyhow::Result;
use nmp_ilc::campaign::{Draw, SweepSpec};
use nmp_ilc::{CartPoleExperiment, NoObserver, RunReport};

use super::cases::run_case;
use crate::output::num;
use nmp_ilc_config::Failure;
use nmp_ilc_config::config::Setup;

/// What a sweep draws: the cart-pole's m_c, m_p, l (and optionally disturbance and friction), or named
/// parameters of an equations plant (each sample's true value = the config's value x its drawn ratio).
#[derive(Debug, Clone)]
pub(super) enum SweepPlant {
    CartPole(Box<CartPoleExperiment>),
    Named { setup: Box<Setup>, names: Vec<String>, values: Vec<f64> },
}

/// One sample's plant, ready to run.
pub(super) enum SweepCase {
    CartPole(Box<CartPoleExperiment>),
    Named(Box<Setup>),
}

impl SweepPlant {
    pub(super) fn header(&self, spec: &SweepSpec) -> Vec<String> {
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
    pub(super) fn sample(&self, spec: &SweepSpec, i: u64) -> Result<(Vec<String>, [f64; 2], SweepCase)> {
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

    pub(super) fn run(setup: &Setup, case: &SweepCase) -> Result<RunReport, Failure> {
        match case {
            SweepCase::CartPole(e) => run_case(setup, e),
            SweepCase::Named(s) => s.run(&mut NoObserver).map_err(Failure::BadInput),
        }
    }

    /// The scatter plot's captions and axis labels.
    pub(super) fn labels(&self) -> [(String, String); 2] {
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
pub(super) fn labels_from_header(header: &[&str]) -> [(String, String); 2] {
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
