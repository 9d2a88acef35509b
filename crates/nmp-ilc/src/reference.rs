//! T-periodic references with analytic first and second derivatives.
//!
//! The rectangular wave of amplitude `A` (peak to peak) rises from 0 during `[0, tau]`, holds `A` until
//! `T/2`, falls during `[T/2, T/2 + tau]` and holds 0 until `T`. Its transitions follow a normalized profile
//! `p(s)`, `s in [0, 1]`, `p(0) = 0`, `p(1) = 1`, with zero slope at both ends:
//! - `s-curve` (default): triangular acceleration, piecewise cubic, C^2 (our reading of the paper's
//!   "third-order polynomial approximation of the rectangular waveform, C^2");
//! - `quintic`: `10 s^3 - 15 s^4 + 6 s^5`, C^2;
//! - `cubic`: `3 s^2 - 2 s^3`, C^1 only (the acceleration jumps).
//!
//! The `sine` is `A/2 (1 - cos(2 pi t / T))`: it also starts at 0 with zero slope.

use crate::error::InputError;
use std::f64::consts::PI;

use crate::error::{Error, Result, positive};

/// Shape of a periodic reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ReferenceShape {
    /// Rectangular wave with S-curve (triangular acceleration) transitions, C^2.
    SCurve,
    /// Rectangular wave with quintic transitions, C^2.
    Quintic,
    /// Rectangular wave with cubic transitions, C^1.
    Cubic,
    /// Raised cosine, C^∞.
    Sine,
    /// Rectangular wave with transitions by the degree-9 polynomial whose first four derivatives vanish at
    /// both ends (`126 s^5 - 420 s^6 + 540 s^7 - 315 s^8 + 70 s^9`), C^4: for relative degrees up to 5.
    Smooth,
}

impl ReferenceShape {
    /// The config name (`"s-curve"`, `"quintic"`, `"cubic"`, `"sine"`, `"smooth"`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::SCurve => "s-curve",
            Self::Quintic => "quintic",
            Self::Cubic => "cubic",
            Self::Sine => "sine",
            Self::Smooth => "smooth",
        }
    }

    /// The highest order k for which the k-th derivative is continuous (`usize::MAX` for the sine). A plant
    /// of relative degree r needs `r - 1` (the redefined desired output y_d is then continuous).
    pub fn continuity(&self) -> usize {
        match self {
            Self::Cubic => 1,
            Self::SCurve | Self::Quintic => 2,
            Self::Smooth => 4,
            Self::Sine => usize::MAX,
        }
    }

    /// All shapes.
    pub const ALL: [Self; 5] = [Self::SCurve, Self::Quintic, Self::Cubic, Self::Sine, Self::Smooth];

    /// Parses a config name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// The desired physical output and its derivatives at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReferenceSample {
    /// x_cd \[m\].
    pub position: f64,
    /// x_cd' [m/s].
    pub velocity: f64,
    /// x_cd'' [m/s^2].
    pub acceleration: f64,
}

/// A validated T-periodic reference.
///
/// # Example
/// ```
/// use nmp_ilc::{PeriodicReference, ReferenceShape};
/// let r = PeriodicReference::new(ReferenceShape::SCurve, 2.0, 0.1, 0.5)?;
/// assert_eq!(r.sample(0.0).position, 0.0);
/// assert!((r.sample(0.75).position - 0.1).abs() < 1e-15);
/// assert!((r.sample(2.75).position - 0.1).abs() < 1e-15); // periodic
/// # Ok::<(), nmp_ilc::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodicReference {
    shape: ReferenceShape,
    period_s: f64,
    peak_to_peak_m: f64,
    transition_s: f64,
    delay_s: f64,
}

impl PeriodicReference {
    /// A reference of the given shape, period T \[s\], peak-to-peak amplitude \[m\] and transition time \[s\]
    /// (ignored by `Sine`).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) if T or the transition is not > 0, the amplitude is not finite, or the
    /// transition is longer than T/2.
    pub fn new(shape: ReferenceShape, period_s: f64, peak_to_peak_m: f64, transition_s: f64) -> Result<Self> {
        positive("period_s", period_s)?;
        crate::error::finite("peak_to_peak_m", peak_to_peak_m)?;
        if shape != ReferenceShape::Sine {
            positive("transition_s", transition_s)?;
            if transition_s > 0.5 * period_s {
                return Err(Error::Input(InputError::InvalidParameter {
                    name: "transition_s",
                    value: transition_s,
                    requirement: "must be at most half the period",
                }));
            }
        }
        Ok(Self { shape, period_s, peak_to_peak_m, transition_s, delay_s: 0.0 })
    }

    /// The same reference delayed by `delay_s` \[s\]: `r(t - delay_s)` (e.g. a second output's reference a
    /// quarter period behind the first: together a closed path).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) (`delay_s`) unless finite.
    pub fn delayed(mut self, delay_s: f64) -> Result<Self> {
        crate::error::finite("delay_s", delay_s)?;
        self.delay_s = delay_s;
        Ok(self)
    }

    /// The delay \[s\] ([`PeriodicReference::delayed`]; 0 by default).
    pub fn delay_s(&self) -> f64 {
        self.delay_s
    }

    /// The shape.
    pub fn shape(&self) -> ReferenceShape {
        self.shape
    }

    /// Period T \[s\].
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// Peak-to-peak amplitude \[m\].
    pub fn peak_to_peak_m(&self) -> f64 {
        self.peak_to_peak_m
    }

    /// Transition time tau \[s\].
    pub fn transition_s(&self) -> f64 {
        self.transition_s
    }

    /// The k-th time derivative of the reference at `t_s`, for `k <= shape().continuity()` (exact; above
    /// it, for the piecewise shapes, the derivative of the piece `t_s` falls in, 0 in the holds).
    ///
    /// # Example
    /// ```
    /// use nmp_ilc::{PeriodicReference, ReferenceShape};
    /// let r = PeriodicReference::new(ReferenceShape::Sine, 2.0, 0.1, 0.5)?;
    /// assert!((r.derivative(0.3, 2) - r.sample(0.3).acceleration).abs() < 1e-15);
    /// # Ok::<(), nmp_ilc::Error>(())
    /// ```
    pub fn derivative(&self, t_s: f64, k: usize) -> f64 {
        self.undelayed_derivative(t_s - self.delay_s, k)
    }

    fn undelayed_derivative(&self, t_s: f64, k: usize) -> f64 {
        let t = t_s.rem_euclid(self.period_s);
        let a = self.peak_to_peak_m;
        if self.shape == ReferenceShape::Sine {
            if k == 0 {
                return 0.5 * a * (1.0 - (2.0 * PI * t / self.period_s).cos());
            }
            let w = 2.0 * PI / self.period_s;
            return -0.5 * a * w.powi(k as i32) * (w * t + k as f64 * 0.5 * PI).cos();
        }
        if k <= 2 && self.shape != ReferenceShape::Smooth {
            let r = self.undelayed_sample(t_s);
            return [r.position, r.velocity, r.acceleration][k];
        }
        let tau = self.transition_s;
        let (sign, offset, local) = self.phase(t);
        match local {
            None if k == 0 => offset,
            None => 0.0,
            Some(s) => {
                let d = polynomial_profile(self.shape, s, k) * sign * a / tau.powi(k as i32);
                if k == 0 { offset + d } else { d }
            }
        }
    }

    /// Where `t` (in `[0, T)`) falls on the rectangular wave: the transition's sign, the level it starts from, and
    /// the normalized time `s` in `[0, 1)` within a transition (`None` in a hold).
    fn phase(&self, t: f64) -> (f64, f64, Option<f64>) {
        let (tau, half, a) = (self.transition_s, 0.5 * self.period_s, self.peak_to_peak_m);
        if t < tau {
            (1.0, 0.0, Some(t / tau))
        } else if t < half {
            (1.0, a, None)
        } else if t < half + tau {
            (-1.0, a, Some((t - half) / tau))
        } else {
            (1.0, 0.0, None)
        }
    }

    /// x_cd, x_cd', x_cd'' at time `t_s`.
    pub fn sample(&self, t_s: f64) -> ReferenceSample {
        self.undelayed_sample(t_s - self.delay_s)
    }

    fn undelayed_sample(&self, t_s: f64) -> ReferenceSample {
        if self.shape == ReferenceShape::Smooth {
            return ReferenceSample {
                position: self.undelayed_derivative(t_s, 0),
                velocity: self.undelayed_derivative(t_s, 1),
                acceleration: self.undelayed_derivative(t_s, 2),
            };
        }
        let t = t_s.rem_euclid(self.period_s);
        let a = self.peak_to_peak_m;
        if self.shape == ReferenceShape::Sine {
            let w = 2.0 * PI / self.period_s;
            let (s, c) = (w * t).sin_cos();
            return ReferenceSample {
                position: 0.5 * a * (1.0 - c),
                velocity: 0.5 * a * w * s,
                acceleration: 0.5 * a * w * w * c,
            };
        }
        let tau = self.transition_s;
        let (sign, offset, local) = self.phase(t);
        match local {
            None => ReferenceSample { position: offset, velocity: 0.0, acceleration: 0.0 },
            Some(s) => {
                let (p, dp, ddp) = profile(self.shape, s);
                ReferenceSample {
                    position: offset + sign * a * p,
                    velocity: sign * a * dp / tau,
                    acceleration: sign * a * ddp / (tau * tau),
                }
            }
        }
    }
}

/// The k-th derivative of the normalized polynomial transition at s (the cubic, quintic and smooth
/// profiles; the s-curve's pieces; the sine's half wave is handled in closed form by the caller).
fn polynomial_profile(shape: ReferenceShape, s: f64, k: usize) -> f64 {
    // Coefficients c_j of p(s) = sum_j c_j s^j.
    let coefficients: &[f64] = match shape {
        ReferenceShape::Cubic => &[0.0, 0.0, 3.0, -2.0],
        ReferenceShape::Quintic => &[0.0, 0.0, 0.0, 10.0, -15.0, 6.0],
        ReferenceShape::Smooth => &[0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0],
        ReferenceShape::SCurve => {
            // Piecewise cubic: p''' = 32 on [0, 1/4] and [3/4, 1], -32 on [1/4, 3/4].
            return match k {
                0..=2 => {
                    let (p, dp, ddp) = s_curve(s);
                    [p, dp, ddp][k]
                }
                3 if (0.25..0.75).contains(&s) => -32.0,
                3 => 32.0,
                _ => 0.0,
            };
        }
        ReferenceShape::Sine => return 0.0,
    };
    let mut value = 0.0;
    for (j, &c) in coefficients.iter().enumerate().skip(k).rev() {
        let falling: f64 = (0..k).map(|i| (j - i) as f64).product();
        value = value * s + c * falling;
    }
    value
}

/// Normalized transition p(s), p'(s), p''(s) on s in [0, 1].
fn profile(shape: ReferenceShape, s: f64) -> (f64, f64, f64) {
    match shape {
        ReferenceShape::Cubic => (s * s * (3.0 - 2.0 * s), 6.0 * s * (1.0 - s), 6.0 - 12.0 * s),
        ReferenceShape::Quintic => {
            let s2 = s * s;
            (
                s2 * s * (10.0 - 15.0 * s + 6.0 * s2),
                30.0 * s2 * (1.0 - s) * (1.0 - s),
                60.0 * s * (1.0 - s) * (1.0 - 2.0 * s),
            )
        }
        ReferenceShape::SCurve => s_curve(s),
        ReferenceShape::Smooth => {
            (polynomial_profile(shape, s, 0), polynomial_profile(shape, s, 1), polynomial_profile(shape, s, 2))
        }
        // A raised-cosine half wave; `sample` evaluates the sine reference in closed form instead.
        ReferenceShape::Sine => {
            let (sn, cs) = (PI * s).sin_cos();
            (0.5 * (1.0 - cs), 0.5 * PI * sn, 0.5 * PI * PI * cs)
        }
    }
}

/// Triangular acceleration in four quarters: `p'' = 32 s` on [0, 1/4], `32 (1/2 - s)` on [1/4, 1/2], and
/// antisymmetric about s = 1/2; peak p'' = 8, peak p' = 2.
fn s_curve(s: f64) -> (f64, f64, f64) {
    if s > 0.5 {
        let (p, dp, ddp) = s_curve(1.0 - s);
        return (1.0 - p, dp, -ddp);
    }
    if s <= 0.25 {
        (16.0 / 3.0 * s * s * s, 16.0 * s * s, 32.0 * s)
    } else {
        let r = 0.5 - s;
        (0.5 - (2.0 * r - 16.0 / 3.0 * r * r * r), 2.0 - 16.0 * r * r, 32.0 * r)
    }
}

/// One tracked output's reference where it differs from the common one (config
/// `[reference.outputs.NAME]`): every field left `None` keeps the common value; the period is common to all.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OutputReference {
    /// The shape.
    pub shape: Option<ReferenceShape>,
    /// Peak-to-peak amplitude \[output unit\].
    pub peak_to_peak: Option<f64>,
    /// Transition time \[s\].
    pub transition_s: Option<f64>,
    /// Delay \[s\]: this output's reference is r(t - delay_s).
    pub delay_s: Option<f64>,
}

impl OutputReference {
    /// `common` with this output's overrides.
    ///
    /// # Errors
    /// As [`PeriodicReference::new`] and [`PeriodicReference::delayed`].
    pub fn apply(&self, common: &PeriodicReference) -> Result<PeriodicReference> {
        PeriodicReference::new(
            self.shape.unwrap_or(common.shape),
            common.period_s,
            self.peak_to_peak.unwrap_or(common.peak_to_peak_m),
            self.transition_s.unwrap_or(common.transition_s),
        )?
        .delayed(self.delay_s.unwrap_or(common.delay_s))
    }
}

/// The reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceSpec {
    /// Shape.
    pub shape: ReferenceShape,
    /// T \[s\].
    pub period_s: f64,
    /// Peak-to-peak amplitude \[m\].
    pub peak_to_peak_m: f64,
    /// Transition time \[s\] (rectangular shapes).
    pub transition_s: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn derivatives_match_finite_differences_and_are_continuous() {
        for shape in ReferenceShape::ALL {
            let r = PeriodicReference::new(shape, 2.0, 0.1, 0.5).unwrap();
            let h = 1e-6;
            for i in 0..400 {
                let t = i as f64 * 0.005 + 0.0012345;
                let (a, b, c) = (r.sample(t - h), r.sample(t), r.sample(t + h));
                assert_relative_eq!((c.position - a.position) / (2.0 * h), b.velocity, epsilon = 1e-6);
                if shape != ReferenceShape::Cubic {
                    assert_relative_eq!((c.velocity - a.velocity) / (2.0 * h), b.acceleration, epsilon = 1e-4);
                }
            }
            // Continuity of position and velocity at the breakpoints (and acceleration for C^2 shapes).
            for &tb in &[0.0, 0.125, 0.25, 0.375, 0.5, 1.0, 1.5, 2.0] {
                let (a, b) = (r.sample(tb - 1e-9), r.sample(tb + 1e-9));
                assert_relative_eq!(a.position, b.position, epsilon = 1e-9);
                assert_relative_eq!(a.velocity, b.velocity, epsilon = 1e-6);
                if shape != ReferenceShape::Cubic {
                    assert_relative_eq!(a.acceleration, b.acceleration, epsilon = 1e-5);
                }
            }
        }
    }

    #[test]
    fn higher_derivatives_match_finite_differences_up_to_the_continuity() {
        for shape in ReferenceShape::ALL {
            let r = PeriodicReference::new(shape, 2.0, 0.1, 0.5).unwrap();
            let top = shape.continuity().min(5);
            let h = 1e-6;
            for i in 0..200 {
                let t = i as f64 * 0.01 + 0.0012345;
                for k in 1..=top {
                    let fd = (r.derivative(t + h, k - 1) - r.derivative(t - h, k - 1)) / (2.0 * h);
                    let exact = r.derivative(t, k);
                    assert_relative_eq!(fd, exact, epsilon = 1e-6 * 10f64.powi(k as i32), max_relative = 1e-5);
                }
            }
            // Continuity of the derivatives up to the continuity at the breakpoints.
            for &tb in &[0.0, 0.5, 1.0, 1.5] {
                for k in 0..=top {
                    let (a, b) = (r.derivative(tb - 1e-10, k), r.derivative(tb + 1e-10, k));
                    assert_relative_eq!(a, b, epsilon = 1e-6 * 10f64.powi(k as i32));
                }
            }
        }
    }

    #[test]
    fn paper_reference_levels() {
        let r = PeriodicReference::new(ReferenceShape::SCurve, 2.0, 0.1, 0.5).unwrap();
        assert_relative_eq!(r.sample(0.25).position, 0.05, epsilon = 1e-15);
        assert_relative_eq!(r.sample(0.9).position, 0.1, epsilon = 1e-15);
        assert_relative_eq!(r.sample(1.25).position, 0.05, epsilon = 1e-15);
        assert_relative_eq!(r.sample(1.8).position, 0.0, epsilon = 1e-15);
        assert_relative_eq!(r.sample(0.25).velocity, 0.1 * 2.0 / 0.5, epsilon = 1e-12);
    }

    #[test]
    fn rejects_bad_parameters() {
        assert!(PeriodicReference::new(ReferenceShape::SCurve, 0.0, 0.1, 0.5).is_err());
        assert!(PeriodicReference::new(ReferenceShape::SCurve, 2.0, 0.1, 1.5).is_err());
        assert!(PeriodicReference::new(ReferenceShape::Sine, 2.0, 0.1, 0.0).is_ok());
        assert_eq!(ReferenceShape::from_name("quintic"), Some(ReferenceShape::Quintic));
        assert_eq!(ReferenceShape::from_name("square"), None);
    }

    #[test]
    fn a_delayed_reference_is_the_reference_shifted_in_time() {
        for shape in [ReferenceShape::SCurve, ReferenceShape::Smooth, ReferenceShape::Sine] {
            let r = PeriodicReference::new(shape, 4.0, 0.3, 0.8).unwrap();
            let d = r.delayed(1.0).unwrap();
            approx::assert_relative_eq!(d.delay_s(), 1.0);
            for t in [0.0, 0.37, 1.9, 3.2, 5.5] {
                let (a, b) = (d.sample(t + 1.0), r.sample(t));
                for (x, y) in [(a.position, b.position), (a.velocity, b.velocity), (a.acceleration, b.acceleration)] {
                    approx::assert_relative_eq!(x, y, max_relative = 1e-9, epsilon = 1e-9);
                }
                for k in 0..=2 {
                    approx::assert_relative_eq!(
                        d.derivative(t + 1.0, k),
                        r.derivative(t, k),
                        max_relative = 1e-9,
                        epsilon = 1e-9
                    );
                }
            }
        }
        assert!(PeriodicReference::new(ReferenceShape::Sine, 4.0, 0.3, 0.8).unwrap().delayed(f64::NAN).is_err());
    }
}
