//! Robustness campaigns as data, over named parameters of the true plant: the +-spread corners (Fig. 9's of
//! m_c, m_p, l) and the Monte Carlo draws (each parameter in a fixed slot of its sample's random stream), with
//! one outcome per case. Deterministic: sample `i` depends only on `(seed, i)`.

use crate::error::InputError;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::error::{Error, Result};
use crate::learning::RunReport;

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
/// fastest (for the cart-pole's `["m_c", "m_p", "l"]`: `nominal`, `m_c- m_p- l-`, `m_c- m_p- l+`, ...,
/// `m_c+ m_p+ l+`, the eight corners of Fig. 9).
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

/// A Monte Carlo sweep: how its ratios are drawn. A sample's parameters take fixed slots of its random
/// stream (slot `k` is the `k`-th value drawn), so that drawing one more parameter does not change the others.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepSpec {
    /// Relative spread in (0, 1).
    pub spread: f64,
    /// Distribution of the ratios.
    pub distribution: Distribution,
    /// Seed; sample `i` uses ChaCha8 stream `i` of this seed.
    pub seed: u64,
}

impl SweepSpec {
    /// Checks the spread.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`spread`).
    pub fn validate(&self) -> Result<()> {
        check_spread(self.spread).map(|_| ())
    }

    /// The ratios in slots `0 .. count` of sample `index`: the first `count` values of its own random stream
    /// (the value in slot `k` does not depend on `count`).
    ///
    /// # Example
    /// ```
    /// use nmp_ilc::campaign::{Distribution, SweepSpec};
    /// let spec = SweepSpec { spread: 0.3, distribution: Distribution::Uniform, seed: 1 };
    /// let (three, six) = (spec.draw_ratios(4, 3), spec.draw_ratios(4, 6));
    /// assert_eq!(three[..], six[..3]);
    /// assert!(six.iter().all(|r| (r - 1.0).abs() <= 0.3));
    /// ```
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
}

/// The outcome of one case, without time histories.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Iterations completed.
    pub iterations: usize,
    /// ||x_e||_T of the last completed iteration (the output's unit).
    pub final_error_rms: f64,
    /// The smallest ||x_e||_T (the output's unit).
    pub min_error_rms: f64,
    /// Its iteration.
    pub min_iteration: usize,
    /// First iteration below 1e-3 (the output's unit).
    pub first_below_1e3: Option<usize>,
    /// First iteration below 1e-4 (the output's unit).
    pub first_below_1e4: Option<usize>,
    /// First iteration below 1e-6 (the output's unit).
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
            final_error_rms: r.final_error_rms().unwrap_or(f64::NAN),
            min_error_rms: best.map_or(f64::NAN, |m| m.error_rms),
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
    fn named_corners_name_each_sign_with_the_last_name_fastest() {
        let names: Vec<String> = ["m_c", "m_p", "l"].iter().map(|s| s.to_string()).collect();
        let cases = named_corner_cases(&names, 0.3).unwrap();
        assert_eq!(cases.len(), 9);
        assert_eq!(cases[0].name, "nominal");
        assert!(cases[0].ratios.iter().all(|r| r.1.to_bits() == 1.0f64.to_bits()));
        assert_eq!(cases[1].name, "m_c- m_p- l-");
        assert_eq!(cases[2].name, "m_c- m_p- l+");
        assert_eq!(cases[5].name, "m_c+ m_p- l-");
        assert_eq!(cases[8].name, "m_c+ m_p+ l+");
        for c in &cases[1..] {
            for ((n, r), sign) in c.ratios.iter().zip(c.name.split(' ')) {
                assert!(sign.starts_with(n.as_str()));
                let want = if sign.ends_with('+') { 1.3 } else { 0.7 };
                assert!((r - want).abs() < 1e-15, "{}: {n} = {r}", c.name);
            }
        }
        assert!(named_corner_cases(&[], 0.3).is_err());
        assert!(named_corner_cases(&["a".into(), "a".into()], 0.3).is_err());
    }

    #[test]
    fn draws_depend_only_on_seed_and_index_and_keep_their_slots() {
        let spec = SweepSpec { spread: 0.3, distribution: Distribution::Uniform, seed: 7 };
        let a: Vec<Vec<f64>> = (0..50).map(|i| spec.draw_ratios(i, 6)).collect();
        let b: Vec<Vec<f64>> = (0..50).rev().map(|i| spec.draw_ratios(i, 6)).collect();
        assert!(a.iter().zip(b.iter().rev()).all(|(x, y)| x == y));
        assert!(a.iter().flatten().all(|r| (r - 1.0).abs() <= 0.3));
        assert_ne!(a[0], a[1]);
        let other_seed = SweepSpec { seed: 8, ..spec };
        assert_ne!(other_seed.draw_ratios(0, 6), a[0]);
        // Fewer slots: the same values in the slots drawn.
        assert!(spec.draw_ratios(3, 3).iter().zip(&a[3]).all(|(x, y)| x.to_bits() == y.to_bits()));
        let normal = SweepSpec { distribution: Distribution::Normal, ..spec };
        assert!((0..200).flat_map(|i| normal.draw_ratios(i, 6)).all(|r| (r - 1.0).abs() <= 0.3));
        assert!(
            normal.draw_ratios(11, 2).iter().zip(normal.draw_ratios(11, 6)).all(|(x, y)| x.to_bits() == y.to_bits())
        );
    }

    #[test]
    fn spread_is_checked() {
        for bad in [0.0, 1.0, f64::NAN] {
            assert!(check_spread(bad).is_err());
            assert!(named_corner_cases(&["m_c".into()], bad).is_err());
        }
        let e = check_spread(1.5).unwrap_err().to_string();
        assert!(e.contains("spread = 1.5"), "{e}");
    }
}
