//! The true plant's named parameters, as the campaigns see them: every plant kind's names and values with the
//! columns the campaign tables give them ([`PlantSetup::named_parameters`]), set by name
//! ([`PlantSetup::set_parameter`]), and the setup with its true parameters scaled by name
//! ([`Setup::with_true_ratios`]): one path for every kind. The cart-pole's names and columns are a table
//! ([`CART_POLE_PARAMETERS`]); an equations plant's are its parameters' own names.

use crate::error::{ConfigError, Result};

use super::setup::{PlantSetup, Setup};

/// When a sweep draws a parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SweepDraw {
    /// When named (`sweep --vary`, else `[robustness] parameters`), in the slots of the order named.
    Named,
    /// Always, in its fixed slot (its place in its plant's table): the cart-pole's m_c, m_p, l.
    Always,
    /// With `sweep --vary-disturbance`, in its fixed slot.
    Disturbance,
    /// With `sweep --vary-friction`, in its fixed slot.
    Friction,
}

/// A named parameter of the true plant and how the campaign tables name it.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedParameter {
    /// Its name (`m_c`; an equations parameter's own name), as `[robustness] parameters` and the case names
    /// give it.
    pub name: String,
    /// The true plant's value (the config's).
    pub value: f64,
    /// The column of its true value in a sweep's samples.csv (`cart_mass_kg`; an equations parameter's name).
    pub value_column: String,
    /// The column of its ratio in the campaign tables (`cart_mass_ratio`; `<name>_ratio`).
    pub ratio_column: String,
    /// Whether a sweep's samples.csv has its ratio column (the cart-pole's has m_c's and l's only).
    pub ratio_in_samples: bool,
    /// When a sweep draws it.
    pub sweep: SweepDraw,
    /// Its panel in a sweep's scatter figure (the cart-pole's l first, m_c second); `None`: the panels show
    /// the first two parameters drawn.
    pub scatter_panel: Option<usize>,
    /// The scatter panel's caption.
    pub caption: String,
    /// The scatter panel's axis label.
    pub axis: String,
}

/// One row of [`CART_POLE_PARAMETERS`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartPoleParameter {
    /// The name (`m_c`).
    pub name: &'static str,
    /// The column of the true value in samples.csv (the config key: `cart_mass_kg`).
    pub value_column: &'static str,
    /// The column of the ratio (`cart_mass_ratio`).
    pub ratio_column: &'static str,
    /// Whether samples.csv has the ratio column.
    pub ratio_in_samples: bool,
    /// When a sweep draws it.
    pub sweep: SweepDraw,
    /// Its scatter panel.
    pub scatter_panel: Option<usize>,
    /// The scatter panel's caption.
    pub caption: &'static str,
    /// The scatter panel's axis label.
    pub axis: &'static str,
}

/// The cart-pole's named parameters, in the slots of a sweep's random stream (slot k is row k): the masses and
/// length of eq. (2), then d(t) = A sin(2 pi f t) and F_fr(v) = F_c sgn(v) + b v of Fig. 9.
pub const CART_POLE_PARAMETERS: [CartPoleParameter; 6] = [
    CartPoleParameter {
        name: "m_c",
        value_column: "cart_mass_kg",
        ratio_column: "cart_mass_ratio",
        ratio_in_samples: true,
        sweep: SweepDraw::Always,
        scatter_panel: Some(1),
        caption: "Cart mass",
        axis: "m_c / m_c,nominal",
    },
    CartPoleParameter {
        name: "m_p",
        value_column: "pendulum_mass_kg",
        ratio_column: "pendulum_mass_ratio",
        ratio_in_samples: false,
        sweep: SweepDraw::Always,
        scatter_panel: None,
        caption: "Pendulum mass",
        axis: "m_p / m_p,nominal",
    },
    CartPoleParameter {
        name: "l",
        value_column: "pendulum_length_m",
        ratio_column: "pendulum_length_ratio",
        ratio_in_samples: true,
        sweep: SweepDraw::Always,
        scatter_panel: Some(0),
        caption: "Pendulum length",
        axis: "l / l_nominal",
    },
    CartPoleParameter {
        name: "A",
        value_column: "disturbance_amplitude_n",
        ratio_column: "disturbance_amplitude_ratio",
        ratio_in_samples: false,
        sweep: SweepDraw::Disturbance,
        scatter_panel: None,
        caption: "Disturbance amplitude",
        axis: "A / A_nominal",
    },
    CartPoleParameter {
        name: "F_c",
        value_column: "coulomb_friction_n",
        ratio_column: "coulomb_friction_ratio",
        ratio_in_samples: false,
        sweep: SweepDraw::Friction,
        scatter_panel: None,
        caption: "Coulomb friction",
        axis: "F_c / F_c,nominal",
    },
    CartPoleParameter {
        name: "b",
        value_column: "viscous_friction_n_s_per_m",
        ratio_column: "viscous_friction_ratio",
        ratio_in_samples: false,
        sweep: SweepDraw::Friction,
        scatter_panel: None,
        caption: "Viscous friction",
        axis: "b / b_nominal",
    },
];

impl PlantSetup {
    /// The true plant's named parameters, in its table's order (the cart-pole's: [`CART_POLE_PARAMETERS`]).
    pub fn named_parameters(&self) -> Vec<NamedParameter> {
        match self {
            Self::CartPole { plant, .. } => {
                let p = &plant.parameters;
                let values = [
                    p.cart_mass_kg,
                    p.pendulum_mass_kg,
                    p.pendulum_length_m,
                    plant.disturbance_amplitude_n,
                    plant.coulomb_friction_n,
                    plant.viscous_friction_n_s_per_m,
                ];
                CART_POLE_PARAMETERS
                    .iter()
                    .zip(values)
                    .map(|(r, value)| NamedParameter {
                        name: r.name.into(),
                        value,
                        value_column: r.value_column.into(),
                        ratio_column: r.ratio_column.into(),
                        ratio_in_samples: r.ratio_in_samples,
                        sweep: r.sweep,
                        scatter_panel: r.scatter_panel,
                        caption: r.caption.into(),
                        axis: r.axis.into(),
                    })
                    .collect()
            }
            Self::Equations(eq) => eq
                .plant
                .parameters
                .iter()
                .map(|(name, value)| NamedParameter {
                    name: name.clone(),
                    value: *value,
                    value_column: name.clone(),
                    ratio_column: format!("{name}_ratio"),
                    ratio_in_samples: true,
                    sweep: SweepDraw::Named,
                    scatter_panel: None,
                    caption: name.clone(),
                    axis: format!("{name} / nominal"),
                })
                .collect(),
        }
    }

    /// Sets the true plant's parameter `name` to `value` (the nominal model is left as it is).
    ///
    /// # Errors
    /// `name` is not one of [`PlantSetup::named_parameters`] (the message lists them).
    pub fn set_parameter(&mut self, name: &str, value: f64) -> Result<()> {
        let known = self.named_parameters();
        if !known.iter().any(|p| p.name == name) {
            let known = known.into_iter().map(|p| p.name).collect();
            return Err(ConfigError::NotAParameter { key: None, name: name.to_string(), known });
        }
        match self {
            Self::CartPole { plant, .. } => match name {
                "m_c" => plant.parameters.cart_mass_kg = value,
                "m_p" => plant.parameters.pendulum_mass_kg = value,
                "l" => plant.parameters.pendulum_length_m = value,
                "A" => plant.disturbance_amplitude_n = value,
                "F_c" => plant.coulomb_friction_n = value,
                "b" => plant.viscous_friction_n_s_per_m = value,
                other => {
                    return Err(ConfigError::Message(format!(
                        "{other:?}: a row of the cart-pole's table without its field"
                    )));
                }
            },
            Self::Equations(eq) => eq.plant = eq.plant.with_parameter(name, value)?,
        }
        Ok(())
    }
}

impl Setup {
    /// Names of the uncertain parameters of robustness and compare --corners: `[robustness] parameters`, else
    /// the plant's first three other than `g` (the cart-pole's m_c, m_p, l).
    pub fn robust_parameters(&self) -> Vec<String> {
        self.robustness.parameters.clone().unwrap_or_else(|| {
            self.plant.named_parameters().into_iter().map(|p| p.name).filter(|n| n != "g").take(3).collect()
        })
    }

    /// This setup with the TRUE plant's named parameters scaled by the ratios (true = config value x ratio;
    /// the model is left nominal).
    ///
    /// # Errors
    /// A name that is not a parameter of the plant, or a ratio that is not finite and > 0 (naming both).
    pub fn with_true_ratios(&self, ratios: &[(String, f64)]) -> Result<Self> {
        let mut s = self.clone();
        let parameters = self.plant.named_parameters();
        for (name, ratio) in ratios {
            if !(ratio.is_finite() && *ratio > 0.0) {
                return Err(ConfigError::InvalidRatio { name: name.clone(), ratio: *ratio });
            }
            let Some(p) = parameters.iter().find(|p| &p.name == name) else {
                let known = parameters.iter().map(|p| p.name.clone()).collect();
                return Err(ConfigError::NotAParameter {
                    key: Some("[robustness] parameters"),
                    name: name.clone(),
                    known,
                });
            };
            s.plant.set_parameter(name, p.value * ratio)?;
        }
        Ok(s)
    }

    /// The column of parameter `name`'s ratio in the campaign tables (`cart_mass_ratio` for the cart-pole's
    /// m_c; `<name>_ratio` otherwise).
    pub fn ratio_column(&self, name: &str) -> String {
        self.plant
            .named_parameters()
            .into_iter()
            .find(|p| p.name == name)
            .map_or_else(|| format!("{name}_ratio"), |p| p.ratio_column)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cart-pole's parameters by name: its table's order, values and columns; set by name.
    #[test]
    #[allow(clippy::float_cmp)] // exact products
    fn the_cart_pole_parameters_are_named() {
        let setup = crate::config::preset("paper-fig9").unwrap();
        let names: Vec<String> = setup.plant.named_parameters().into_iter().map(|p| p.name).collect();
        assert_eq!(names, ["m_c", "m_p", "l", "A", "F_c", "b"]);
        assert_eq!(setup.ratio_column("l"), "pendulum_length_ratio");
        let s = setup.with_true_ratios(&[("l".into(), 1.3), ("F_c".into(), 0.5)]).unwrap();
        let (e, base) = (s.cart_pole().unwrap(), setup.cart_pole().unwrap());
        assert_eq!(e.plant.parameters.pendulum_length_m, base.plant.parameters.pendulum_length_m * 1.3);
        assert_eq!(e.plant.coulomb_friction_n, base.plant.coulomb_friction_n * 0.5);
        assert_eq!(e.model, base.model, "the model stays nominal");
        let err = setup.with_true_ratios(&[("g".into(), 1.1)]).unwrap_err().to_string();
        assert!(err.contains("\"g\"") && err.contains("m_c, m_p, l, A, F_c, b"), "{err}");
        let err = setup.with_true_ratios(&[("l".into(), f64::NAN)]).unwrap_err().to_string();
        assert!(err.contains("NaN") && err.contains("\"l\""), "{err}");
    }

    #[test]
    fn an_equations_plant_names_its_own_parameters() {
        let setup = crate::config::preset("cart-pole-equations").unwrap();
        let p = setup.plant.named_parameters();
        assert!(p.iter().all(|p| p.sweep == SweepDraw::Named && p.value_column == p.name));
        assert_eq!(setup.ratio_column("m_c"), "m_c_ratio");
        let err = setup.with_true_ratios(&[("m_q".into(), 1.1)]).unwrap_err().to_string();
        assert!(err.contains("m_q"), "{err}");
    }
}
