//! Input disturbance and friction of the true plant (Fig. 9): the total horizontal force on the cart is
//! `u + d(t) - F_fr(x_c')`.

use crate::error::{Result, non_negative};

/// A periodic input disturbance `d(t) = A sin(2 pi f t)` \[N\], added to the control force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputDisturbance {
    amplitude_n: f64,
    angular_frequency_rad_s: f64,
}

impl InputDisturbance {
    /// No disturbance.
    pub const NONE: Self = Self { amplitude_n: 0.0, angular_frequency_rad_s: 0.0 };

    /// `d(t) = amplitude_n sin(2 pi frequency_hz t)`.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`](crate::InputError::InvalidParameter) if the amplitude or the frequency is negative or not finite.
    pub fn sine(amplitude_n: f64, frequency_hz: f64) -> Result<Self> {
        non_negative("disturbance_amplitude_n", amplitude_n)?;
        non_negative("disturbance_frequency_hz", frequency_hz)?;
        Ok(Self { amplitude_n, angular_frequency_rad_s: 2.0 * std::f64::consts::PI * frequency_hz })
    }

    /// Amplitude A \[N\].
    pub fn amplitude_n(&self) -> f64 {
        self.amplitude_n
    }

    /// Frequency f \[Hz\].
    pub fn frequency_hz(&self) -> f64 {
        self.angular_frequency_rad_s / (2.0 * std::f64::consts::PI)
    }

    /// d(t) \[N\].
    #[inline]
    pub fn force_n(&self, t_s: f64) -> f64 {
        if self.amplitude_n == 0.0 { 0.0 } else { self.amplitude_n * (self.angular_frequency_rad_s * t_s).sin() }
    }
}

impl Default for InputDisturbance {
    fn default() -> Self {
        Self::NONE
    }
}

/// How the exact sign of the Coulomb term (`smoothing_m_s = 0`) is integrated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FrictionModel {
    /// The switched system: stick (v = 0, held by static friction up to F_c) and slip (kinetic friction
    /// `F_c sgn(v)`), every switch located within the step ([`crate::plant::switched_coulomb_step`]).
    /// Independent of the step, up to the integrator's own error.
    #[default]
    Switched,
    /// `sgn(v)` evaluated at the RK4 stages, the switches not located: the velocity chatters around 0
    /// while the cart should stick, and the results depend on the step (the model of earlier versions).
    Sampled,
}

impl FrictionModel {
    /// Every model.
    pub const ALL: [Self; 2] = [Self::Switched, Self::Sampled];
    /// Their config names.
    pub const ALL_NAMES: [&'static str; 2] = ["switched", "sampled"];

    /// The config name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Switched => "switched",
            Self::Sampled => "sampled",
        }
    }

    /// The model of a config name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// Coulomb plus viscous friction on the cart, `F_fr(v) = F_c sgn(v) + b v` \[N\], opposing the motion.
///
/// With `smoothing_m_s = 0` the sign is exact, as in the paper: while the reference holds still the cart
/// then sticks and slips, which is real physics. The [`FrictionModel`] says how that is integrated:
/// `Switched` (the default) as the switched system, stick with `|F_fr| <= F_c` at v = 0 and slip, every
/// switch located; `Sampled` with `sgn(0) = 0` at the RK4 stages ([`Friction::force_n`]).
/// With `smoothing_m_s = eps > 0`, `sgn(v)` is replaced by `tanh(v / eps)`: a smooth model, integrated as
/// it is whatever the [`FrictionModel`] (which then does not matter). With `F_c = 0` neither matters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction {
    coulomb_n: f64,
    viscous_n_s_per_m: f64,
    smoothing_m_s: f64,
    model: FrictionModel,
}

impl Friction {
    /// No friction.
    pub const NONE: Self =
        Self { coulomb_n: 0.0, viscous_n_s_per_m: 0.0, smoothing_m_s: 0.0, model: FrictionModel::Switched };

    /// Coulomb level `F_c` \[N\], viscous coefficient `b` [N s/m] and sign smoothing `eps` [m/s] (0: exact),
    /// with the exact sign integrated as the switched system ([`FrictionModel::Switched`]).
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`](crate::InputError::InvalidParameter) if any value is negative or not finite.
    pub fn new(coulomb_n: f64, viscous_n_s_per_m: f64, smoothing_m_s: f64) -> Result<Self> {
        non_negative("coulomb_friction_n", coulomb_n)?;
        non_negative("viscous_friction_n_s_per_m", viscous_n_s_per_m)?;
        non_negative("coulomb_smoothing_m_s", smoothing_m_s)?;
        Ok(Self { coulomb_n, viscous_n_s_per_m, smoothing_m_s, model: FrictionModel::Switched })
    }

    /// The same friction with the exact sign integrated by `model`.
    pub fn with_model(self, model: FrictionModel) -> Self {
        Self { model, ..self }
    }

    /// How the exact sign is integrated.
    pub fn model(&self) -> FrictionModel {
        self.model
    }

    /// Whether the plant must be integrated as a switched system: an exact sign (`eps = 0`) with
    /// `F_c > 0` under [`FrictionModel::Switched`].
    pub fn is_switched(&self) -> bool {
        self.model == FrictionModel::Switched && self.coulomb_n > 0.0 && self.smoothing_m_s == 0.0
    }

    /// Coulomb level F_c \[N\].
    pub fn coulomb_n(&self) -> f64 {
        self.coulomb_n
    }

    /// Viscous coefficient b [N s/m].
    pub fn viscous_n_s_per_m(&self) -> f64 {
        self.viscous_n_s_per_m
    }

    /// Sign smoothing eps [m/s]; 0 means the exact sign.
    pub fn smoothing_m_s(&self) -> f64 {
        self.smoothing_m_s
    }

    /// F_fr(v) \[N\] for cart velocity `v` [m/s], with `sgn(0) = 0` (the sampled model; the switched one
    /// uses it only off v = 0).
    #[inline]
    pub fn force_n(&self, velocity_m_s: f64) -> f64 {
        let sign = if self.smoothing_m_s > 0.0 {
            (velocity_m_s / self.smoothing_m_s).tanh()
        } else if velocity_m_s > 0.0 {
            1.0
        } else if velocity_m_s < 0.0 {
            -1.0
        } else {
            0.0
        };
        self.coulomb_n * sign + self.viscous_n_s_per_m * velocity_m_s
    }
}

impl Default for Friction {
    fn default() -> Self {
        Self::NONE
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn friction_opposes_motion_and_sgn_of_zero_is_zero() {
        let f = Friction::new(0.5, 0.05, 0.0).unwrap();
        assert_relative_eq!(f.force_n(2.0), 0.5 + 0.1, epsilon = 1e-15);
        assert_relative_eq!(f.force_n(-2.0), -0.6, epsilon = 1e-15);
        assert!(f.force_n(0.0).abs() < 1e-300);
        let smooth = Friction::new(0.5, 0.0, 0.01).unwrap();
        assert_relative_eq!(smooth.force_n(0.01), 0.5 * 1f64.tanh(), epsilon = 1e-15);
    }

    #[test]
    fn disturbance_is_a_sine() {
        let d = InputDisturbance::sine(0.5, 1.0).unwrap();
        assert_relative_eq!(d.force_n(0.25), 0.5, epsilon = 1e-12);
        assert_relative_eq!(d.frequency_hz(), 1.0, epsilon = 1e-15);
        assert!(InputDisturbance::sine(-1.0, 1.0).is_err());
        assert!(Friction::new(0.0, -0.1, 0.0).is_err());
    }
}
