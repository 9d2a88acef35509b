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
}

impl ReferenceShape {
    /// The config name (`"s-curve"`, `"quintic"`, `"cubic"`, `"sine"`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::SCurve => "s-curve",
            Self::Quintic => "quintic",
            Self::Cubic => "cubic",
            Self::Sine => "sine",
        }
    }

    /// All shapes.
    pub const ALL: [Self; 4] = [Self::SCurve, Self::Quintic, Self::Cubic, Self::Sine];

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
}

impl PeriodicReference {
    /// A reference of the given shape, period T \[s\], peak-to-peak amplitude \[m\] and transition time \[s\]
    /// (ignored by `Sine`).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if T or the transition is not > 0, the amplitude is not finite, or the
    /// transition is longer than T/2.
    pub fn new(shape: ReferenceShape, period_s: f64, peak_to_peak_m: f64, transition_s: f64) -> Result<Self> {
        positive("period_s", period_s)?;
        crate::error::finite("peak_to_peak_m", peak_to_peak_m)?;
        if shape != ReferenceShape::Sine {
            positive("transition_s", transition_s)?;
            if transition_s > 0.5 * period_s {
                return Err(Error::InvalidParameter {
                    name: "transition_s",
                    value: transition_s,
                    requirement: "must be at most half the period",
                });
            }
        }
        Ok(Self { shape, period_s, peak_to_peak_m, transition_s })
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

    /// x_cd, x_cd', x_cd'' at time `t_s`.
    pub fn sample(&self, t_s: f64) -> ReferenceSample {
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
        let half = 0.5 * self.period_s;
        let (sign, offset, local) = if t < tau {
            (1.0, 0.0, Some(t / tau))
        } else if t < half {
            (1.0, a, None)
        } else if t < half + tau {
            (-1.0, a, Some((t - half) / tau))
        } else {
            (1.0, 0.0, None)
        };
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
}
