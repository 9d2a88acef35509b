//! The crate's error: [`Error`] has one variant per layer ([`InputError`], [`DesignError`],
//! [`EquationsError`], [`RunError`], [`PlantError`], [`LawError`]), each a `thiserror` enum whose variants carry
//! the numbers; `?` joins them (`#[from]`). A front end maps the layer to its exit code.

use thiserror::Error;

/// Everything that can go wrong in `nmp-ilc`, by layer: what the caller gave, the design, the equations, the
/// run, an outside plant, a learning law. Match a layer (`Error::Run(_)`) or a variant
/// (`Error::Run(RunError::LeftDesignRegion { .. })`); the messages are the variants' own.
#[non_exhaustive]
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Error {
    /// A parameter, size or sampling given wrong.
    #[error(transparent)]
    Input(#[from] InputError),
    /// A design that cannot work.
    #[error(transparent)]
    Design(#[from] DesignError),
    /// Malformed equations, or equations not defined where evaluated.
    #[error(transparent)]
    Equations(#[from] EquationsError),
    /// A run that cannot go on.
    #[error(transparent)]
    Run(#[from] RunError),
    /// A plant outside the process failed.
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// A learning law that cannot be built or updated.
    #[error(transparent)]
    Law(#[from] LawError),
}

/// A parameter, a size or a sampling that the caller gave wrong (exit 2 in the front ends).
#[non_exhaustive]
#[derive(Debug, Clone, PartialEq, Error)]
pub enum InputError {
    /// A parameter is outside its admissible range.
    #[error("invalid {name} = {}: {requirement}", short_number(*.value))]
    InvalidParameter {
        /// Parameter name, with its unit suffix (e.g. `cart_mass_kg`).
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// What the value must satisfy.
        requirement: &'static str,
    },
    /// The period is not a whole number of integration steps.
    #[error(
        "period {} s is not a whole number of steps of {} s ({} steps)",
        short_number(*.period_s),
        short_number(*.step_s),
        short_number(*.ratio)
    )]
    PeriodNotMultipleOfStep {
        /// Period T \[s\].
        period_s: f64,
        /// Step h \[s\].
        step_s: f64,
        /// T / h.
        ratio: f64,
    },
    /// The period holds too few or too many integration steps.
    #[error(
        "period {} s at step {} s gives {} steps per period: must be between {min} and {max}",
        short_number(*.period_s),
        short_number(*.step_s),
        short_number(*.steps)
    )]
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
    /// A matrix argument has the wrong shape.
    #[error("{what} is {rows}x{cols}, expected {expected_rows}x{expected_cols}")]
    DimensionMismatch {
        /// Which matrix (e.g. `B`).
        what: &'static str,
        /// Rows given.
        rows: usize,
        /// Columns given.
        cols: usize,
        /// Rows expected.
        expected_rows: usize,
        /// Columns expected.
        expected_cols: usize,
    },
    /// A matrix argument has a NaN or infinite entry.
    #[error("{what}[{row}][{col}] = {} is not finite", short_number(*.value))]
    NonFiniteEntry {
        /// Which matrix.
        what: &'static str,
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
        /// The entry.
        value: f64,
    },
    /// A harmonic outside 0..=samples/2, or fewer than 2 samples per period.
    #[error("harmonic {harmonic} of a period of {samples} samples: need samples >= 2 and harmonic <= samples / 2")]
    InvalidHarmonic {
        /// Samples per period.
        samples: usize,
        /// The harmonic asked for.
        harmonic: usize,
    },
    /// A reference shape is not smooth enough for the plant's relative degree.
    #[error(
        "reference shape {shape:?} has continuous derivatives up to order {has}, but the plant's relative degree \
         needs order {needed}: use \"smooth\" (C^4) or \"sine\""
    )]
    ReferenceTooRough {
        /// The shape's config name.
        shape: &'static str,
        /// The derivative order needed (r - 1).
        needed: usize,
        /// The shape's continuity.
        has: usize,
    },
}

/// A nominal design that cannot work: the normal form, the feedback, the output poles, the unstable zeros and
/// their stable inversion (exit 2).
#[non_exhaustive]
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DesignError {
    /// `c0 = q1 = sqrt(g/l)`: the transform xTw (5b) is singular (`l c0^2 = g`).
    #[error(
        "c0 = {} is (numerically) equal to q1 = sqrt(g/l) = {}: the transform xTw (5b) is singular \
         (l c0^2 - g = {gap:e}); choose c0 away from q1",
        short_number(*.c0),
        short_number(*.q1)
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
    #[error(
        "p1 = {p1:e} is zero or not finite: the unstable mode is not driven by the output and (15) has no solution"
    )]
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
    /// A single-input entry point (`LinearDesign::new`, the single-output normal form) was given a B with
    /// more columns: square plants (m inputs, m tracked outputs) go through `LinearDesign::square`.
    #[error(
        "B has {inputs} columns where this single-input design takes one: a plant with m inputs and m tracked \
         outputs is designed by the square design (LinearDesign::square, GeneralController::square)"
    )]
    UnsupportedInputCount {
        /// Columns of B.
        inputs: usize,
    },
    /// The plant has more inputs (= tracked outputs) than the learning loop's channels.
    #[error("the plant has {inputs} inputs (= tracked outputs): at most {max} are supported")]
    TooManyInputs {
        /// m, the plant's inputs.
        inputs: usize,
        /// The most channels ([`crate::MAX_CHANNELS`]).
        max: usize,
    },
    /// The plant is not square: the design needs as many inputs as tracked outputs.
    #[error(
        "the plant has {inputs} inputs (columns of B) but {outputs} tracked outputs (rows of C_p): the design \
         needs a square plant, as many inputs as outputs"
    )]
    NonSquarePlant {
        /// Columns of B.
        inputs: usize,
        /// Rows of C_p.
        outputs: usize,
    },
    /// The decoupling matrix `D = C_y B` (row i: `C_p,i A^(r_i-1) B`) is singular: some combination of the
    /// inputs reaches no redefined output at its relative degree.
    #[error(
        "the decoupling matrix D = C_y B = [{}] is singular: condition number {} ({} with its rows scaled to \
         unit norm, limit {}); the outputs cannot be decoupled by state feedback",
        .entries.chunks((*.size).max(1)).map(|row| row.iter().map(|v| short_number(*v)).collect::<Vec<_>>()
            .join(", ")).collect::<Vec<_>>().join("; "),
        short_number(*.condition),
        short_number(*.scaled_condition),
        short_number(*.limit)
    )]
    SingularDecoupling {
        /// m, D is m x m.
        size: usize,
        /// The entries of D, row-major.
        entries: Vec<f64>,
        /// Its 2-norm condition number (infinite if exactly singular).
        condition: f64,
        /// The condition number of D with each row divided by its 2-norm (the quantity tested).
        scaled_condition: f64,
        /// The largest accepted `scaled_condition`.
        limit: f64,
    },
    /// The number of output-pole lists differs from the number of tracked outputs.
    #[error("{lists} output-pole lists given for {outputs} tracked outputs: give one list (r_i - 1 poles) per output")]
    OutputPoleLists {
        /// m, the tracked outputs.
        outputs: usize,
        /// Lists given.
        lists: usize,
    },
    /// `C_p A^(k-1) B` vanishes for every k = 1..n: the input never reaches the tracked output.
    #[error(
        "undefined relative degree: |C_p A^(k-1) B| <= {tolerance:e} ||C_p|| ||A^(k-1) B|| for \
         every k = 1..={states}; the input does not reach the tracked output"
    )]
    UndefinedRelativeDegree {
        /// States n.
        states: usize,
        /// The relative tolerance.
        tolerance: f64,
    },
    /// (A, B) is not controllable (orthogonal staircase test).
    #[error(
        "(A, B) is not controllable: the controllable subspace has dimension {controllable} of {states} \
         (orthogonal staircase test, new directions below {tolerance:e} ||A||_F are taken as zero)"
    )]
    Uncontrollable {
        /// Dimension of the controllable subspace found.
        controllable: usize,
        /// States n.
        states: usize,
        /// The relative tolerance of the staircase rank decisions.
        tolerance: f64,
    },
    /// The number of output poles does not match the relative degree.
    #[error("{got} output poles given, but the relative degree {relative_degree} needs r - 1 = {expected}")]
    OutputPoleCount {
        /// The relative degree r of p.
        relative_degree: usize,
        /// r - 1.
        expected: usize,
        /// Poles given.
        got: usize,
    },
    /// An output pole is not finite or not in the open left half-plane.
    #[error(
        "output pole {} + {}i is not finite and in the open left half-plane (Re < 0)",
        short_number(*.re),
        short_number(*.im)
    )]
    OutputPoleNotStable {
        /// Real part [1/s].
        re: f64,
        /// Imaginary part [rad/s].
        im: f64,
    },
    /// A complex output pole has no conjugate partner, so the output polynomial would not be real.
    #[error(
        "output pole {} + {}i has no complex-conjugate partner: the output polynomial must be real",
        short_number(*.re),
        short_number(*.im)
    )]
    OutputPolesNotConjugate {
        /// Real part [1/s].
        re: f64,
        /// Imaginary part [rad/s].
        im: f64,
    },
    /// A transmission zero of (A, B, C_y) is too close to the imaginary axis for a bounded stable inversion.
    #[error(
        "zero {} + {}i of (A, B, C_y) has |Re| < {margin:e} 1/s: too close to the imaginary axis to split \
         the zero dynamics into stable and unstable parts",
        short_number(*.re),
        short_number(*.im)
    )]
    ZeroNearImaginaryAxis {
        /// Real part [1/s].
        re: f64,
        /// Imaginary part [rad/s].
        im: f64,
        /// The required margin |Re| >= margin.
        margin: f64,
    },
    /// The matrix Qu handed to the stable inversion has an eigenvalue that is not unstable.
    #[error(
        "Qu has the eigenvalue {} + {}i: the stable inversion needs every eigenvalue of Qu with Re > {margin:e}",
        short_number(*.re),
        short_number(*.im)
    )]
    NotAntiStable {
        /// Real part [1/s].
        re: f64,
        /// Imaginary part [rad/s].
        im: f64,
        /// The required margin Re > margin.
        margin: f64,
    },
    /// The unstable zero dynamics are not reachable from the output: Y of `Qu Y + Y Qu^T = P P^T` is singular.
    #[error(
        "an unstable zero is not reachable from the output xi: Y solving Qu Y + Y Qu^T = P P^T is singular \
         (smallest/largest eigenvalue {ratio:e})"
    )]
    UnreachableUnstableZeros {
        /// Smallest over largest eigenvalue of Y.
        ratio: f64,
    },
    /// A matrix that must be inverted is (numerically) singular.
    #[error("{what} is singular")]
    SingularMatrix {
        /// Which matrix.
        what: &'static str,
    },
    /// The stable/unstable split of the zero dynamics is inconsistent.
    #[error(
        "the zero dynamics split is inconsistent: {eigenvalues} eigenvalues with Re > 0 but the sign function \
         gives an unstable subspace of dimension {sign_function:.3}"
    )]
    SplitMismatch {
        /// Unstable eigenvalues counted from the Schur form.
        eigenvalues: usize,
        /// (d + trace sign(Q)) / 2.
        sign_function: f64,
    },
    /// The given point is not an equilibrium of the nominal model.
    #[error(
        "the equilibrium (equilibrium_state, equilibrium_input) is not one: the rate of {state} is {rate:e}, not 0"
    )]
    NotAnEquilibrium {
        /// The state whose rate does not vanish.
        state: String,
        /// Its rate there.
        rate: f64,
    },
    /// The sampled (zero-order hold) closed loop of the nominal design is not stable at this step.
    #[error(
        "the sampled closed loop (input held over each step of {step_s} s) has spectral radius {spectral_radius} >= 1: \
         the design is unstable at this step (a fast pole or stable zero); use a smaller step_s"
    )]
    SampledLoopUnstable {
        /// Largest |eigenvalue| of the sampled closed loop.
        spectral_radius: f64,
        /// The step h \[s\].
        step_s: f64,
    },
    /// The sampled nominal loop is unstable with the rig's input delay.
    #[error(
        "the sampled nominal loop is unstable with the input {delay_samples} samples late (spectral radius \
         {spectral_radius:.4} >= 1 at step_s = {step_s} s): lower [rig] delay_samples or slow the design \
         (smaller c0 / rho, output poles nearer 0)"
    )]
    DelayedLoopUnstable {
        /// Largest |eigenvalue| of the sampled closed loop with the delay line.
        spectral_radius: f64,
        /// The step h \[s\].
        step_s: f64,
        /// d.
        delay_samples: usize,
    },
}

/// Equations of a plant that are malformed, or not defined where they are evaluated (exit 2 at setup; during a
/// run the mass matrix singular at a state reached).
#[non_exhaustive]
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EquationsError {
    /// An expression of the equations format could not be compiled (the key, what and where).
    #[error(transparent)]
    Expression(#[from] crate::expr::ExprError),
    /// The equations of a plant are malformed (wrong sizes, names used twice, ...).
    #[error("{key}: {message}")]
    InvalidEquations {
        /// The config key (e.g. `plant.mass_matrix`).
        key: String,
        /// What is wrong.
        message: String,
    },
    /// An entry of a plant's equations is not finite at a point: its value, or its derivative in a state or
    /// input (the Jacobian of the linearization).
    #[error("{key} = {text:?} is not finite at {at}: its {quantity} is {}", short_number(*.value))]
    NonFiniteEquation {
        /// The entry (e.g. `[plant] forces[1]`).
        key: String,
        /// Its expression.
        text: String,
        /// `value`, or `derivative in NAME (Jacobian)`.
        quantity: String,
        /// The non-finite number.
        value: f64,
        /// Where (e.g. `t = 0.120 s`, `the equilibrium`).
        at: String,
    },
    /// The mass matrix M(q) of a plant is singular (t_s is NaN when no time applies, e.g. at the design).
    #[error("the mass matrix is singular at t = {t_s:.3} s (pivot {pivot:e} against entries of size {scale:e})")]
    SingularMassMatrix {
        /// Time \[s\].
        t_s: f64,
        /// The smallest pivot of the elimination.
        pivot: f64,
        /// The size of the matrix entries.
        scale: f64,
    },
}

/// A run that cannot go on: the state left the design region or became non-finite, the input or a metric is not
/// finite, the error grew, the input gain lost its sign (a stop of the learning loop; exit 3).
#[non_exhaustive]
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RunError {
    /// The state left the region where the design holds.
    #[error("left the design region at t = {t_s:.3} s: {}", region_detail(.quantity, *.value, *.limit))]
    LeftDesignRegion {
        /// Time \[s\].
        t_s: f64,
        /// What was monitored (e.g. `theta [rad]`).
        quantity: String,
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
    /// A computed input is NaN or infinite: the measurement is too large for the controller (u = K z + v
    /// overflowed). The input is not applied.
    #[error(
        "the input u[{input}] computed at t = {t_s:.3} s is {}: the measurement is too large for the controller \
         (its largest entry is z[{state}] = {}); the input was not applied",
        short_number(*.value),
        short_number(*.state_value)
    )]
    NonFiniteInput {
        /// Time \[s\].
        t_s: f64,
        /// Which input (0 for a single-input plant).
        input: usize,
        /// The computed value (NaN or infinite).
        value: f64,
        /// The index of the measurement's largest entry (in magnitude).
        state: usize,
        /// That entry.
        state_value: f64,
    },
    /// The tracking error grew by more than the allowed factor over the best iteration so far.
    #[error(
        "diverging: ||x_e||_T = {error_m:e} (the output's unit) at iteration {iteration} is more than {factor} x \
         the best {best_m:e} (iteration {best_iteration})"
    )]
    ErrorGrowth {
        /// Iteration at which the growth was detected.
        iteration: usize,
        /// Its RMS tracking error \[the output's unit: m for the cart-pole\].
        error_m: f64,
        /// Best RMS tracking error so far \[the output's unit\].
        best_m: f64,
        /// Iteration of the best error.
        best_iteration: usize,
        /// The allowed growth factor.
        factor: f64,
    },
    /// A metric of an iteration is NaN or infinite: the errors grew too large to measure.
    #[error(
        "diverging: {metric} = {} at iteration {iteration} is not finite (the errors are too large to measure)",
        short_number(*.value)
    )]
    NonFiniteMetric {
        /// The iteration k.
        iteration: usize,
        /// Which metric (e.g. `error_rms`).
        metric: &'static str,
        /// Its value (NaN or infinite).
        value: f64,
    },
    /// The input gain of the redefined output, L_g L_f^(r-1) h, vanished or changed sign: the relative degree
    /// is not constant there and the output cannot be controlled as designed.
    #[error(
        "the input gain of the redefined output, L_g L_f^(r-1) h = {gain:e}, vanished or changed sign at \
         t = {t_s:.3} s (b0 = {nominal:e} at the equilibrium): the relative degree is not constant there"
    )]
    RelativeDegreeLost {
        /// Time \[s\].
        t_s: f64,
        /// The gain at that state.
        gain: f64,
        /// b0, its value at the equilibrium.
        nominal: f64,
    },
    /// The determinant of the decoupling matrix of the redefined outputs, `det D(z)` (`D_ij = L_(g_j)
    /// L_f^(r_i-1) h_i`), vanished or changed sign against the design's: the outputs cannot be controlled
    /// independently there (m > 1; for one input see [`Error::RelativeDegreeLost`](crate::RunError::RelativeDegreeLost)).
    #[error(
        "det D(z) = {determinant:e}, the determinant of the input gain matrix of y (the decoupling matrix), \
         vanished or changed sign at t = {t_s:.3} s (det D = {nominal:e} at the equilibrium): the outputs \
         cannot be decoupled there"
    )]
    DecouplingLost {
        /// Time \[s\].
        t_s: f64,
        /// det D(z) at that state.
        determinant: f64,
        /// det D at the equilibrium (the design's).
        nominal: f64,
    },
}

/// A plant outside the process failed (an external process: a bad line, end of file, no answer in time; exit 4).
#[non_exhaustive]
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlantError {
    /// The plant side failed: an external plant process sent a bad line, exited, or did not answer.
    #[error("the plant failed at sample {sample}: {message}")]
    PlantFailed {
        /// The sample index (from t = 0) at which it failed.
        sample: u64,
        /// What went wrong, with the offending line.
        message: String,
    },
}

/// A learning law that cannot be built or updated (its map, its probes, its channels).
#[non_exhaustive]
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LawError {
    /// The model-inverse feedforward of a general plant could not be learned on its nominal model.
    #[error("the model inverse could not be learned on the simulated nominal model: {reason}")]
    ModelInverseFailed {
        /// Why the nominal run stopped.
        reason: String,
    },
    /// A law that learns from extra experiments was updated without the probe API.
    #[error("law {law:?} needs probe experiments (LearningLaw::update_probing), but was updated without them")]
    ProbeRequired {
        /// The law's config name.
        law: &'static str,
    },
    /// A probe experiment measured nothing to learn from (e.g. the error and the feedforward are both zero).
    #[error("law {law:?}: the probe after iteration {iteration} is degenerate ({reason})")]
    DegenerateProbe {
        /// The law's config name.
        law: &'static str,
        /// The iteration k the probe followed.
        iteration: usize,
        /// What was zero or not finite, with the number.
        reason: String,
    },
    /// The nominal map is zero or not finite where a law needs to divide by it.
    #[error("the nominal plant map is {value} at {frequency_hz} Hz: {law:?} cannot take its default {key} from it")]
    DegenerateNominalMap {
        /// The law's config name.
        law: &'static str,
        /// The key whose default needs the map.
        key: &'static str,
        /// Frequency \[Hz\].
        frequency_hz: f64,
        /// |G| there.
        value: f64,
    },
    /// A law that handles one input only was given a square plant with m > 1 inputs.
    #[error(
        "law {law:?} supports single-input plants only; this plant has {channels} inputs: use paper, naive, \
         harmonic-inverse or harmonic-newton"
    )]
    SingleChannelLaw {
        /// The law's config name.
        law: &'static str,
        /// m, the plant's inputs (= tracked outputs).
        channels: usize,
    },
    /// A law built for m channels runs in a loop with another number of channels.
    #[error("law {law:?} was built for {law_channels} channels but the loop has {channels}")]
    ChannelMismatch {
        /// The law's config name.
        law: &'static str,
        /// m the law was built for.
        law_channels: usize,
        /// m of the loop ([`crate::LearningContext::channels`]).
        channels: usize,
    },
}

impl From<crate::expr::ExprError> for Error {
    fn from(e: crate::expr::ExprError) -> Self {
        Self::Equations(e.into())
    }
}

impl Error {
    /// The same error with its time set to `t_s` where it carries a time that is not known yet (NaN).
    pub fn at_time(self, t_s: f64) -> Self {
        match self {
            Self::Equations(EquationsError::SingularMassMatrix { t_s: old, pivot, scale }) if old.is_nan() => {
                EquationsError::SingularMassMatrix { t_s, pivot, scale }.into()
            }
            other => other,
        }
    }
}

/// `Result` with the crate's [`Error`](enum@Error).
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Why an excursion left the design region: beyond the limit, or not finite (NaN: not defined there).
fn region_detail(quantity: &str, value: f64, limit: f64) -> String {
    if value.is_nan() {
        format!("the excursion {quantity} is not finite (NaN) (limit {})", short_number(limit))
    } else {
        format!("|{quantity}| = {} exceeds the limit {}", excursion_value(value), short_number(limit))
    }
}

/// An excursion in messages: four decimals as before (`1.0137`) while it is moderate, else in short form.
fn excursion_value(value: f64) -> String {
    if value.is_finite() && value.abs() < 1e4 { format!("{value:.4}") } else { short_number(value) }
}

/// `value` in a short form for messages: plain for moderate magnitudes (`10`, `0.5`), exponential for the others
/// (`1e308`, `1e-300`), so that a message never holds hundreds of digits.
pub fn short_number(value: f64) -> String {
    let a = value.abs();
    if value == 0.0 || !value.is_finite() || (1e-4..1e15).contains(&a) {
        format!("{value}")
    } else {
        format!("{value:e}")
    }
}

/// Checks `value` is finite and in `[lo, hi]`; `requirement` states the range (and its unit) for the message.
pub(crate) fn in_range(name: &'static str, value: f64, lo: f64, hi: f64, requirement: &'static str) -> Result<f64> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(value)
    } else {
        Err(Error::Input(InputError::InvalidParameter { name, value, requirement }))
    }
}

/// Checks `value` is finite and strictly positive.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(Error::Input(InputError::InvalidParameter { name, value, requirement: "must be finite and > 0" }))
    }
}

/// Checks `value` is finite and non-negative.
pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(Error::Input(InputError::InvalidParameter { name, value, requirement: "must be finite and >= 0" }))
    }
}

/// Checks `value` is finite.
pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::Input(InputError::InvalidParameter { name, value, requirement: "must be finite" }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{CartPoleParameters, GeneralExperiment, InitialFeedforward, LawSpec, NoObserver, StopReason};

    /// Each layer's errors come out as that layer, with the variant's own message.
    #[test]
    fn errors_come_out_by_layer_with_their_messages() {
        let p = CartPoleParameters::PAPER;
        // c0 = q1 = sqrt(g/l): xTw (5b) is singular, a design error.
        let e = crate::normal_form::CartPoleNormalForm::new(p, p.q1()).unwrap_err();
        assert!(matches!(e, Error::Design(DesignError::SingularTransform { .. })), "{e:?}");
        assert!(e.to_string().starts_with("c0 = "), "{e}");
        // A negative step: bad input.
        assert!(matches!(
            positive("step_s", -1.0),
            Err(Error::Input(InputError::InvalidParameter { name: "step_s", .. }))
        ));
        // An expression that does not parse: the equations layer, through `?` from the expression error.
        let spec = crate::EquationsSpec { outputs: vec!["x1 +".into()], ..crate::EquationsSpec::cart_pole(&p) };
        let e = crate::EquationsPlant::new(&spec, "plant", true).unwrap_err();
        assert!(matches!(e, Error::Equations(_)), "{e:?}");
        // A run that leaves the design region: the run layer, a stop of the loop that keeps its iterations.
        // theta starts at the region's edge and moves out of it.
        let mut run = GeneralExperiment::paper_with(p, p, vec![0.13, -0.13, -0.1, -2.0]);
        run.simulation.max_angle_rad = 0.1001;
        let report = run.run_with_law(&LawSpec::default(), InitialFeedforward::Zero, &mut NoObserver).unwrap();
        match &report.reason {
            Some(StopReason::LeftDesignRegion(stop) | StopReason::Diverged(stop)) => {
                assert!(matches!(stop.error, Error::Run(_)), "{:?}", stop.error);
            }
            other => panic!("expected a run error, got {other:?}"),
        }
    }
}
