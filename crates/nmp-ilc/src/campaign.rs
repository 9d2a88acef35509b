//! Robustness campaigns as data: the +-spread corners of Fig. 9 and Monte Carlo draws of the true plant,
//! with one outcome per case. Deterministic: sample `i` depends only on `(seed, i)`.

use crate::error::InputError;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::error::{Error, Result};
use crate::experiment::CartPoleExperiment;
use crate::learning::RunReport;

/// Ratios of the true m_c, m_p, l to the experiment's plant values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParameterRatios {
    /// True m_c / base m_c.
    pub cart_mass: f64,
    /// True m_p / base m_p.
    pub pendulum_mass: f64,
    /// True l / base l.
    pub pendulum_length: f64,
}

impl ParameterRatios {
    /// All ratios 1.
    pub const NOMINAL: Self = Self { cart_mass: 1.0, pendulum_mass: 1.0, pendulum_length: 1.0 };
}

/// One named case of a robustness campaign.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// `nominal`, or the signs of the corner, e.g. `m_c+ m_p- l+`.
    pub name: String,
    /// The true-parameter ratios.
    pub ratios: ParameterRatios,
}

/// Checks a relative spread is in (0, 1).
///
/// # Errors
/// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`spread`) otherwise.
pub fn check_spread(spread: f64) -> Result<f64> {
    if spread.is_finite() && spread > 0.0 && spread < 1.0 {
        Ok(spread)
    } else {
        Err(Error::Input(InputError::InvalidParameter {
            name: "spread",
            value: spread,
            requirement: "must be in (0, 1)",
        }))
    }
}

/// The nominal case and the 8 corners of m_c, m_p, l at `1 +- spread` (Fig. 9 speaks of four corners;
/// three parameters have eight).
///
/// # Errors
/// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) if the spread is not in (0, 1).
///
/// # Example
/// ```
/// let cases = nmp_ilc::campaign::corner_cases(0.3)?;
/// assert_eq!(cases.len(), 9);
/// assert_eq!(cases[0].name, "nominal");
/// assert_eq!(cases[8].name, "m_c+ m_p+ l+");
/// assert!((cases[8].ratios.pendulum_length - 1.3).abs() < 1e-15);
/// # Ok::<(), nmp_ilc::Error>(())
/// ```
pub fn corner_cases(spread: f64) -> Result<Vec<Case>> {
    check_spread(spread)?;
    let mut cases = vec![Case { name: "nominal".into(), ratios: ParameterRatios::NOMINAL }];
    let sign = |up: bool| if up { ('+', 1.0 + spread) } else { ('-', 1.0 - spread) };
    for bits in 0..8u8 {
        let (sc, c) = sign(bits & 4 != 0);
        let (sp, p) = sign(bits & 2 != 0);
        let (sl, l) = sign(bits & 1 != 0);
        cases.push(Case {
            name: format!("m_c{sc} m_p{sp} l{sl}"),
            ratios: ParameterRatios { cart_mass: c, pendulum_mass: p, pendulum_length: l },
        });
    }
    Ok(cases)
}

/// One case of a campaign over named parameters: its name and the ratios of the true parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedCase {
    /// `nominal`, or the signs of the corner, e.g. `m_c+ L_1-`.
    pub name: String,
    /// `(parameter name, true / nominal)`.
    pub ratios: Vec<(String, f64)>,
}

/// Most named parameters of a corner campaign (2^10 = 1024 corners).
pub const MAX_CORNER_PARAMETERS: usize = 10;

/// The nominal case and the `2^k` corners of the named parameters at `1 +- spread`, the last name varying
/// fastest; for `["m_c", "m_p", "l"]` the same cases, names and order as [`corner_cases`].
///
/// # Errors
/// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) for a spread outside (0, 1), no names, more than
/// [`MAX_CORNER_PARAMETERS`] or a name given twice.
///
/// # Example
/// ```
/// let names = ["m_c".to_string(), "L_1".to_string()];
/// let cases = nmp_ilc::campaign::named_corner_cases(&names, 0.2)?;
/// assert_eq!(cases.len(), 5);
/// assert_eq!(cases[2].name, "m_c- L_1+");
/// assert!((cases[2].ratios[1].1 - 1.2).abs() < 1e-15);
/// # Ok::<(), nmp_ilc::Error>(())
/// ```
pub fn named_corner_cases(names: &[String], spread: f64) -> Result<Vec<NamedCase>> {
    check_spread(spread)?;
    let k = names.len();
    if k == 0 || k > MAX_CORNER_PARAMETERS {
        return Err(Error::Input(InputError::InvalidParameter {
            name: "parameters",
            value: k as f64,
            requirement: "must name 1 to 10 parameters of the true plant",
        }));
    }
    if (1..k).any(|i| names[..i].contains(&names[i])) {
        return Err(Error::Input(InputError::InvalidParameter {
            name: "parameters",
            value: k as f64,
            requirement: "must not name a parameter twice",
        }));
    }
    let mut cases =
        vec![NamedCase { name: "nominal".into(), ratios: names.iter().map(|n| (n.clone(), 1.0)).collect() }];
    for bits in 0..(1u32 << k) {
        let mut label = Vec::with_capacity(k);
        let mut ratios = Vec::with_capacity(k);
        for (i, n) in names.iter().enumerate() {
            let up = bits & (1 << (k - 1 - i)) != 0;
            label.push(format!("{n}{}", if up { '+' } else { '-' }));
            ratios.push((n.clone(), if up { 1.0 + spread } else { 1.0 - spread }));
        }
        cases.push(NamedCase { name: label.join(" "), ratios });
    }
    Ok(cases)
}

impl CartPoleExperiment {
    /// This experiment with the TRUE plant's m_c, m_p, l scaled by `ratios`; the nominal model (the
    /// controller side) is left as it is.
    pub fn with_true_ratios(&self, ratios: ParameterRatios) -> Self {
        let mut e = *self;
        e.plant.parameters =
            self.plant.parameters.scaled(ratios.cart_mass, ratios.pendulum_mass, ratios.pendulum_length);
        e
    }
}

/// How sweep ratios are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Distribution {
    /// Uniform on `[1 - spread, 1 + spread]`.
    Uniform,
    /// Normal around 1 with standard deviation `spread / 2`, truncated (redrawn) to `[1 - spread, 1 + spread]`.
    Normal,
}

impl Distribution {
    /// Parses `uniform` or `normal`.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "uniform" => Some(Self::Uniform),
            "normal" => Some(Self::Normal),
            _ => None,
        }
    }

    /// The name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Uniform => "uniform",
            Self::Normal => "normal",
        }
    }
}

/// A Monte Carlo sweep: what is drawn and how.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepSpec {
    /// Relative spread in (0, 1).
    pub spread: f64,
    /// Distribution of the ratios.
    pub distribution: Distribution,
    /// Seed; sample `i` uses ChaCha8 stream `i` of this seed.
    pub seed: u64,
    /// Also draw the disturbance amplitude (as a ratio of the config's value).
    pub vary_disturbance: bool,
    /// Also draw the Coulomb and viscous friction coefficients (as ratios of the config's values).
    pub vary_friction: bool,
}

/// The values drawn for one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Draw {
    /// Sample index.
    pub index: u64,
    /// Ratios of m_c, m_p, l.
    pub ratios: ParameterRatios,
    /// Ratio of the disturbance amplitude (1 unless varied).
    pub disturbance_ratio: f64,
    /// Ratio of the Coulomb friction level (1 unless varied).
    pub coulomb_ratio: f64,
    /// Ratio of the viscous friction coefficient (1 unless varied).
    pub viscous_ratio: f64,
}

impl SweepSpec {
    /// Checks the spread.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`spread`).
    pub fn validate(&self) -> Result<()> {
        check_spread(self.spread).map(|_| ())
    }

    /// `count` ratios of sample `index`, for named parameters: the first `count` values of the same stream as
    /// [`SweepSpec::draw`] (so for three names they are its m_c, m_p, l ratios).
    pub fn draw_ratios(&self, index: u64, count: usize) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(index);
        (0..count)
            .map(|_| match self.distribution {
                Distribution::Uniform => 1.0 + self.spread * (2.0 * rng.random::<f64>() - 1.0),
                Distribution::Normal => loop {
                    let z: f64 = rng.sample(StandardNormal);
                    if z.abs() <= 2.0 {
                        break 1.0 + 0.5 * self.spread * z;
                    }
                },
            })
            .collect()
    }

    /// The draw of sample `index`: six ratios from its own random stream, always drawn in the same order
    /// (m_c, m_p, l, disturbance, Coulomb, viscous) so that enabling an option does not change the others.
    pub fn draw(&self, index: u64) -> Draw {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(index);
        let mut next = || -> f64 {
            match self.distribution {
                Distribution::Uniform => 1.0 + self.spread * (2.0 * rng.random::<f64>() - 1.0),
                Distribution::Normal => loop {
                    let z: f64 = rng.sample(StandardNormal);
                    if z.abs() <= 2.0 {
                        break 1.0 + 0.5 * self.spread * z;
                    }
                },
            }
        };
        let ratios = ParameterRatios { cart_mass: next(), pendulum_mass: next(), pendulum_length: next() };
        let (d, c, v) = (next(), next(), next());
        Draw {
            index,
            ratios,
            disturbance_ratio: if self.vary_disturbance { d } else { 1.0 },
            coulomb_ratio: if self.vary_friction { c } else { 1.0 },
            viscous_ratio: if self.vary_friction { v } else { 1.0 },
        }
    }

    /// `base` with the true plant of draw `draw` (the nominal model unchanged).
    pub fn apply(&self, base: &CartPoleExperiment, draw: &Draw) -> CartPoleExperiment {
        let mut e = base.with_true_ratios(draw.ratios);
        e.plant.disturbance_amplitude_n *= draw.disturbance_ratio;
        e.plant.coulomb_friction_n *= draw.coulomb_ratio;
        e.plant.viscous_friction_n_s_per_m *= draw.viscous_ratio;
        e
    }
}

/// The outcome of one case, without time histories.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Iterations completed.
    pub iterations: usize,
    /// ||x_e||_T of the last completed iteration \[m\].
    pub final_xe_rms_m: f64,
    /// The smallest ||x_e||_T \[m\].
    pub min_xe_rms_m: f64,
    /// Its iteration.
    pub min_iteration: usize,
    /// First iteration below 1e-3 m.
    pub first_below_1e3: Option<usize>,
    /// First iteration below 1e-4 m.
    pub first_below_1e4: Option<usize>,
    /// First iteration below 1e-6 m.
    pub first_below_1e6: Option<usize>,
    /// Whether the run stopped early.
    pub diverged: bool,
    /// The iteration it stopped at.
    pub stopped_iteration: Option<usize>,
    /// Why.
    pub reason: Option<String>,
    /// The iteration whose ||x_e||_T fell below the tolerance, if the case stopped converged (not an error).
    pub converged_iteration: Option<usize>,
}

impl From<&RunReport> for Outcome {
    fn from(r: &RunReport) -> Self {
        let best = r.best();
        Self {
            iterations: r.iterations.len(),
            final_xe_rms_m: r.final_xe_rms_m().unwrap_or(f64::NAN),
            min_xe_rms_m: best.map_or(f64::NAN, |m| m.xe_rms_m),
            min_iteration: best.map_or(0, |m| m.iteration),
            first_below_1e3: r.first_iteration_below(1e-3),
            first_below_1e4: r.first_iteration_below(1e-4),
            first_below_1e6: r.first_iteration_below(1e-6),
            diverged: r.diverged(),
            stopped_iteration: r.stop.as_ref().map(|s| s.iteration),
            reason: r.stop.as_ref().map(|s| s.error.to_string()),
            converged_iteration: r.converged.map(|c| c.iteration),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn named_draws_are_the_first_values_of_the_stream() {
        let spec = SweepSpec {
            spread: 0.3,
            distribution: Distribution::Normal,
            seed: 9,
            vary_disturbance: true,
            vary_friction: true,
        };
        let d = spec.draw(17);
        let r = spec.draw_ratios(17, 6);
        let want = [d.ratios.cart_mass, d.ratios.pendulum_mass, d.ratios.pendulum_length, d.disturbance_ratio];
        for (a, b) in r.iter().zip(want) {
            assert!((a - b).abs() < 1e-15);
        }
    }

    #[test]
    fn named_corners_of_the_cart_pole_are_the_corner_cases() {
        let names: Vec<String> = ["m_c", "m_p", "l"].iter().map(|s| s.to_string()).collect();
        let named = named_corner_cases(&names, 0.3).unwrap();
        let old = corner_cases(0.3).unwrap();
        assert_eq!(named.len(), old.len());
        for (a, b) in named.iter().zip(&old) {
            assert_eq!(a.name, b.name);
            let r = [b.ratios.cart_mass, b.ratios.pendulum_mass, b.ratios.pendulum_length];
            for (x, y) in a.ratios.iter().zip(r) {
                assert!((x.1 - y).abs() < 1e-15);
            }
        }
        assert!(named_corner_cases(&[], 0.3).is_err());
        assert!(named_corner_cases(&["a".into(), "a".into()], 0.3).is_err());
    }

    #[test]
    fn draws_depend_only_on_seed_and_index() {
        let spec = SweepSpec {
            spread: 0.3,
            distribution: Distribution::Uniform,
            seed: 7,
            vary_disturbance: false,
            vary_friction: true,
        };
        let a: Vec<Draw> = (0..50).map(|i| spec.draw(i)).collect();
        let b: Vec<Draw> = (0..50).rev().map(|i| spec.draw(i)).collect();
        assert!(a.iter().zip(b.iter().rev()).all(|(x, y)| x == y));
        assert!(
            a.iter().all(|d| (d.ratios.cart_mass - 1.0).abs() <= 0.3 && (d.disturbance_ratio - 1.0).abs() < 1e-300)
        );
        assert_ne!(a[0], a[1]);
        let other_seed = SweepSpec { seed: 8, ..spec };
        assert_ne!(other_seed.draw(0), a[0]);
        // Enabling an option leaves the mass draws unchanged.
        let more = SweepSpec { vary_disturbance: true, ..spec };
        assert_eq!(more.draw(3).ratios, a[3].ratios);
        let normal = SweepSpec { distribution: Distribution::Normal, ..spec };
        assert!((0..200).map(|i| normal.draw(i)).all(|d| (d.ratios.pendulum_length - 1.0).abs() <= 0.3));
    }

    #[test]
    fn spread_is_checked() {
        assert!(corner_cases(0.0).is_err());
        assert!(corner_cases(1.0).is_err());
        assert!(corner_cases(f64::NAN).is_err());
        let e = check_spread(1.5).unwrap_err().to_string();
        assert!(e.contains("spread = 1.5"), "{e}");
    }
}
