//! The named presets.

use crate::error::{ConfigError, Result};
use nmp_ilc::CartPoleExperiment;

use super::schema::ConfigFile;
use super::setup::Setup;

/// The named presets.
pub fn preset(name: &str) -> Result<Setup> {
    if let Some(text) = crate::equations::preset_text(name) {
        let base = Setup::paper_law(CartPoleExperiment::paper());
        return ConfigFile::parse(text, name)?
            .apply(&base)
            .map_err(|e| ConfigError::InPreset { name: name.to_string(), source: Box::new(e) });
    }
    preset_experiment(name).map(Setup::paper_law)
}

fn preset_experiment(name: &str) -> Result<CartPoleExperiment> {
    match name {
        "paper" => Ok(CartPoleExperiment::paper()),
        "paper-fig9" => {
            // Fig. 9: the paper preset under d(t) = 0.5 sin(2 pi t) and F_fr = 0.5 sgn(x_c') + 0.05 x_c'
            // (exact sgn); `nmp-ilc robustness` puts the true plant at the corners, the model stays nominal.
            let mut e = CartPoleExperiment::paper();
            e.plant.disturbance_amplitude_n = 0.5;
            e.plant.disturbance_frequency_hz = 1.0;
            e.plant.coulomb_friction_n = 0.5;
            e.plant.viscous_friction_n_s_per_m = 0.05;
            Ok(e)
        }
        "paper-fig9-viscous" => {
            // Fig. 9 without the Coulomb term: d(t) = 0.5 sin(2 pi t), F_fr = 0.05 x_c'.
            let mut e = preset_experiment("paper-fig9")?;
            e.plant.coulomb_friction_n = 0.0;
            Ok(e)
        }
        other => Err(ConfigError::UnknownPreset { name: other.to_string(), available: PRESETS.to_vec() }),
    }
}

/// Names of the presets.
pub const PRESETS: &[&str] = &[
    "paper",
    "paper-fig9",
    "paper-fig9-viscous",
    "cart-pole-equations",
    "furuta",
    "double-cart-pole",
    "ip02",
    "furuta-rig",
    "pvtol",
    "quadruple-tank",
];
