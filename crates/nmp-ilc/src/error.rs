//! The crate's one error type.

use thiserror::Error;

/// Everything that can go wrong in `nmp-ilc`: invalid parameters, designs that cannot work, and runs
/// that leave the region where the design holds. Variants carry the numbers involved.
#[non_exhaustive]
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Error {
    /// A parameter is outside its admissible range.
    #[error("invalid {name} = {value}: {requirement}")]
    InvalidParameter {
        /// Parameter name, with its unit suffix (e.g. `cart_mass_kg`).
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// What the value must satisfy.
        requirement: &'static str,
    },
    /// `c0 = q1 = sqrt(g/l)`: the transform xTw (5b) is singular (`l c0^2 = g`).
    #[error(
        "c0 = {c0} is (numerically) equal to q1 = sqrt(g/l) = {q1}: the transform xTw (5b) is singular \
         (l c0^2 - g = {gap:e}); choose c0 away from q1"
    )]
    SingularTransform {
        /// The output-redefinition constant c0 [1/s].
        c0: f64,
        /// The unstable zero-dynamics eigenvalue q1 = sqrt(g/l) [1/s].
        q1: f64,
        /// l c0^2 - g [m/s^2].
        gap: f64,
    },
    /// The linearization does not have the normal-form block structure (8a) the design relies on.
    #[error(
        "the linearization is not in normal form (8a): A[{row}][{col}] = {value:e} should be 0 \
         (the unstable mode eta_1 must couple only to the output)"
    )]
    NotNormalForm {
        /// Row of the offending entry.
        row: usize,
        /// Column of the offending entry.
        col: usize,
        /// Its value.
        value: f64,
    },
    /// The design needs p1 != 0 (eq. (15): s1_bar = -2 q1 q_rho / p1).
    #[error("p1 = {p1:e} is zero: the unstable mode is not driven by the output and (15) has no solution")]
    UnobservableUnstableMode {
        /// The coupling p1 from the output to eta_1.
        p1: f64,
    },
    /// The design needs an unstable internal mode q1 > 0 (a non-minimum-phase plant).
    #[error("q1 = {q1} is not positive: the plant is not non-minimum phase in the sense of (9)")]
    NotNonMinimumPhase {
        /// The internal-mode eigenvalue.
        q1: f64,
    },
    /// The period is not a whole number of integration steps.
    #[error("period {period_s} s is not a whole number of steps of {step_s} s ({ratio} steps)")]
    PeriodNotMultipleOfStep {
        /// Period T \[s\].
        period_s: f64,
        /// Step h \[s\].
        step_s: f64,
        /// T / h.
        ratio: f64,
    },
    /// The period holds too few or too many integration steps.
    #[error("period {period_s} s at step {step_s} s gives {steps} steps per period: must be between {min} and {max}")]
    StepsPerPeriodOutOfRange {
        /// Period T \[s\].
        period_s: f64,
        /// Step h \[s\].
        step_s: f64,
        /// T / h.
        steps: f64,
        /// Fewest steps allowed.
        min: usize,
        /// Most steps allowed.
        max: usize,
    },
    /// A signal has the wrong number of samples.
    #[error("{what} has {got} samples, expected {expected} (one period)")]
    LengthMismatch {
        /// Which signal.
        what: &'static str,
        /// Samples expected.
        expected: usize,
        /// Samples given.
        got: usize,
    },
    /// The state left the region where the design holds.
    #[error("left the design region at t = {t_s:.3} s: |{quantity}| = {value:.4} exceeds the limit {limit}")]
    LeftDesignRegion {
        /// Time \[s\].
        t_s: f64,
        /// What was monitored (e.g. `theta [rad]`).
        quantity: &'static str,
        /// Its magnitude.
        value: f64,
        /// The limit.
        limit: f64,
    },
    /// The state became NaN or infinite.
    #[error("the state became non-finite at t = {t_s:.3} s")]
    NonFiniteState {
        /// Time \[s\].
        t_s: f64,
    },
    /// The tracking error grew by more than the allowed factor over the best iteration so far.
    #[error(
        "diverging: ||x_e||_T = {error_m:e} m at iteration {iteration} is more than {factor} x the best \
         {best_m:e} m (iteration {best_iteration})"
    )]
    ErrorGrowth {
        /// Iteration at which the growth was detected.
        iteration: usize,
        /// Its RMS tracking error \[m\].
        error_m: f64,
        /// Best RMS tracking error so far \[m\].
        best_m: f64,
        /// Iteration of the best error.
        best_iteration: usize,
        /// The allowed growth factor.
        factor: f64,
    },
    /// An iterative computation did not converge within its iteration cap.
    #[error("{what} did not converge in {iterations} iterations: residual {residual:e} > tolerance {tolerance:e}")]
    NotConverged {
        /// What was being computed.
        what: &'static str,
        /// Iterations done.
        iterations: usize,
        /// The last residual (relative change).
        residual: f64,
        /// The tolerance it had to reach.
        tolerance: f64,
    },
    /// The linearized internal (zero) dynamics have a mode on the imaginary axis at a harmonic of T, so the
    /// periodic inverse (18) is not unique.
    #[error(
        "the internal dynamics are singular at harmonic {harmonic} (omega = {omega_rad_s} rad/s): \
         no unique bounded periodic inverse"
    )]
    SingularZeroDynamics {
        /// The harmonic k of the period.
        harmonic: usize,
        /// Its angular frequency 2 pi k / T [rad/s].
        omega_rad_s: f64,
    },
}

/// `Result` with the crate's [`Error`](enum@Error).
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Checks `value` is finite and strictly positive.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(Error::InvalidParameter { name, value, requirement: "must be finite and > 0" })
    }
}

/// Checks `value` is finite and non-negative.
pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(Error::InvalidParameter { name, value, requirement: "must be finite and >= 0" })
    }
}

/// Checks `value` is finite.
pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::InvalidParameter { name, value, requirement: "must be finite" })
    }
}
