//! A general plant under the general controller, RK4 with the input held between samples (zero-order
//! hold), the plant running without reset from one period into the next.

use super::controller::GeneralController;
use super::smooth_plant::{SmoothPlant, Workspace};
use crate::error::{EquationsError, InputError};
use crate::error::{Error, Result, positive};
use crate::plant::CoulombState;
use crate::reference::PeriodicReference;
use crate::sampled::{Sample, SampledController, SampledPlant, check_region};
use crate::simulation::{PeriodRecord, RepetitiveProcess, SimulationSettings, run_sampled_period, samples_per_period};

/// `[p_d, p_d', .., p_d^(order)]` of the reference at `t_s`.
///
/// # Errors
/// [`Error::ReferenceTooRough`](crate::InputError::ReferenceTooRough) if the shape has no continuous derivative of that order.
pub(crate) fn reference_derivatives(reference: &PeriodicReference, t_s: f64, out: &mut [f64]) -> Result<()> {
    let order = out.len().saturating_sub(1);
    let continuity = reference.shape().continuity();
    if order > continuity {
        return Err(Error::Input(InputError::ReferenceTooRough {
            shape: reference.shape().name(),
            needed: order,
            has: continuity,
        }));
    }
    for (k, o) in out.iter_mut().enumerate() {
        *o = reference.derivative(t_s, k);
    }
    Ok(())
}

/// The input gain of y (`L_g L_f^(r-1) h` of the model; for m > 1 the determinant of the decoupling matrix
/// D(z)) is checked every this many samples (it costs about as much as the rest of a sample; a sign change
/// shows up within this many control periods).
pub const INPUT_GAIN_CHECK_SAMPLES: usize = 50;

/// The controller side of a general plant: `u = u_eq + K (z - z_eq) + v` of the nominal design on the
/// measured state, the redefined outputs from the model's exact Lie derivatives, the tracking errors of the
/// model's output functions and the design-region check on the model's excursion. A square plant has m
/// channels: m inputs, m tracked outputs, each with its own reference.
#[derive(Debug, Clone)]
pub struct SampledGeneralFeedback<M> {
    controller: GeneralController<M>,
    step_s: f64,
    max_excursion: f64,
    excursion_name: String,
    /// p_d of every output, m per sample, sample-major.
    reference_position: Vec<f64>,
    /// y_d of every output, m per sample, sample-major.
    reference_output: Vec<f64>,
    samples: usize,
    workspace: Workspace<f64>,
    /// y(z) at the current sample (m values).
    outputs: Vec<f64>,
    /// p(z) at the current sample (m values).
    tracked: Vec<f64>,
    /// The last sample evaluated and its index in the period ([`Self::index_in_period`]).
    last_index: (u64, usize),
}

impl<M: SmoothPlant> SampledGeneralFeedback<M> {
    /// The controller side tracking `references` (one per tracked output, each its excursion from its
    /// equilibrium value, the same period; one reference for a single-input plant), sampled at
    /// `settings.step_s`.
    ///
    /// # Errors
    /// A bad step or limit; a reference too rough for its output's relative degree;
    /// [`Error::LengthMismatch`](crate::InputError::LengthMismatch) (`references`) unless there is one per output; references of different
    /// periods.
    pub fn new(
        controller: GeneralController<M>,
        references: &[PeriodicReference],
        settings: &SimulationSettings,
    ) -> Result<Self> {
        let m = controller.outputs();
        if references.len() != m {
            return Err(Error::Input(InputError::LengthMismatch {
                what: "references",
                expected: m,
                got: references.len(),
            }));
        }
        let period_s = references[0].period_s();
        if let Some(r) = references.iter().find(|r| (r.period_s() - period_s).abs() > 1e-12 * period_s) {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "period_s",
                value: r.period_s(),
                requirement: "must be the same for every output (one period T)",
            }));
        }
        let n = samples_per_period(period_s, settings.step_s)?;
        positive("max_excursion", settings.max_excursion)?;
        let h = settings.step_s;
        let (mut reference_position, mut reference_output) = (vec![0.0; n * m], vec![0.0; n * m]);
        for (o, reference) in references.iter().enumerate() {
            let mut derivatives = vec![0.0; controller.relative_degrees()[o]];
            for i in 0..n {
                reference_derivatives(reference, i as f64 * h, &mut derivatives)?;
                reference_position[i * m + o] = derivatives[0];
                reference_output[i * m + o] = controller.desired_output(o, &derivatives);
            }
        }
        let excursion_name = controller.model().excursion_name();
        // The excursion's buffers grown once (the step then never allocates for them).
        let mut workspace = Workspace::default();
        controller.model().excursion(controller.equilibrium_state(), &mut workspace);
        Ok(Self {
            controller,
            step_s: h,
            max_excursion: settings.max_excursion,
            excursion_name,
            reference_position,
            reference_output,
            samples: n,
            workspace,
            outputs: vec![0.0; m],
            tracked: vec![0.0; m],
            // No sample yet: the first one takes the division.
            last_index: (u64::MAX, n - 1),
        })
    }

    /// The controller.
    pub fn controller(&self) -> &GeneralController<M> {
        &self.controller
    }

    /// The desired tracked outputs p_d at the samples of one period (about the equilibrium outputs), m per
    /// sample, sample-major.
    pub fn reference_position(&self) -> &[f64] {
        &self.reference_position
    }

    /// The desired redefined outputs y_d at the samples of one period, m per sample, sample-major.
    pub fn reference_output(&self) -> &[f64] {
        &self.reference_output
    }
}

impl<M: SmoothPlant> SampledController for SampledGeneralFeedback<M> {
    fn samples_per_period(&self) -> usize {
        self.samples
    }

    fn channels(&self) -> usize {
        self.controller.outputs()
    }

    fn step_s(&self) -> f64 {
        self.step_s
    }

    fn state_dim(&self) -> usize {
        self.controller.model().state_dim()
    }

    fn evaluate(&mut self, sample: u64, z: &[f64], v: &[f64], out: &mut Sample) -> Result<()> {
        // The body inlined for every state size up to 8: the loops over z unrolled, the controller's
        // fixed-size kernels selected at compile time (the same arithmetic as for any other size).
        macro_rules! fixed {
            ($($n:literal)*) => {
                match z.len() {
                    $($n => if let Ok(z) = <&[f64; $n]>::try_from(z) {
                        return self.evaluate_sized(sample, z, v, out);
                    },)*
                    _ => {}
                }
            };
        }
        fixed!(1 2 3 4 5 6 7 8);
        self.evaluate_sized(sample, z, v, out)
    }

    fn check(&mut self, sample: u64, z: &[f64]) -> Result<()> {
        let t = sample as f64 * self.step_s;
        let excursion = self.controller.model().excursion(z, &mut self.workspace);
        check_region(t, z, excursion, self.max_excursion, &self.excursion_name)
    }

    /// [`SampledGeneralFeedback::evaluate`] refuses a non-finite control (before the model is evaluated).
    fn checks_inputs(&self) -> bool {
        true
    }
}

impl<M: SmoothPlant> SampledGeneralFeedback<M> {
    /// `sample mod N`, without the division when the samples come in order (as in a period's loop).
    #[inline(always)]
    fn index_in_period(&mut self, sample: u64) -> usize {
        let (last_sample, last_index) = self.last_index;
        let i = if sample == last_sample.wrapping_add(1) && last_index + 1 < self.samples {
            last_index + 1
        } else {
            (sample % self.samples as u64) as usize
        };
        self.last_index = (sample, i);
        i
    }

    /// [`SampledController::evaluate`], inlined where `z`'s length is known.
    #[inline(always)]
    fn evaluate_sized(&mut self, sample: u64, z: &[f64], v: &[f64], out: &mut Sample) -> Result<()> {
        let t = sample as f64 * self.step_s;
        let m = self.outputs.len();
        if v.len() != m {
            return Err(Error::Input(InputError::LengthMismatch { what: "feedforward", expected: m, got: v.len() }));
        }
        let excursion = self.controller.model().excursion(z, &mut self.workspace);
        // Also refuses a non-finite state.
        check_region(t, z, excursion, self.max_excursion, &self.excursion_name)?;
        out.resize(m);
        self.controller.control(z, v, &mut out.control);
        if let ([d], [u]) = (&mut out.demanded[..], &out.control[..]) {
            *d = *u;
        } else {
            out.demanded.copy_from_slice(&out.control);
        }
        // A huge but finite state can overflow u: say so before the model is evaluated at it.
        crate::sampled::check_inputs(t, z, out)?;
        self.controller.outputs_at(z, &mut self.outputs, Some(&mut self.tracked)).map_err(|e| e.at_time(t))?;
        if sample.is_multiple_of(INPUT_GAIN_CHECK_SAMPLES as u64) {
            self.controller.check_decoupling(t, z, &out.control)?;
        }
        let i = self.index_in_period(sample);
        let p_eq = self.controller.equilibrium_outputs();
        if let ([e], [x], [y], [p], [p_eq], Some(y_d), Some(p_d)) = (
            &mut out.output_error[..],
            &mut out.tracking_error[..],
            &self.outputs[..],
            &self.tracked[..],
            p_eq,
            self.reference_output.get(i),
            self.reference_position.get(i),
        ) {
            // One channel: the same arithmetic, without the slicing.
            *e = y - y_d;
            *x = p - p_eq - p_d;
            out.excursion = excursion;
            return Ok(());
        }
        let (y_d, p_d) = (&self.reference_output[i * m..(i + 1) * m], &self.reference_position[i * m..(i + 1) * m]);
        for ((e, y), y_d) in out.output_error.iter_mut().zip(&self.outputs).zip(y_d) {
            *e = y - y_d;
        }
        for ((x, p), (p_eq, p_d)) in out.tracking_error.iter_mut().zip(&self.tracked).zip(p_eq.iter().zip(p_d)) {
            *x = p - p_eq - p_d;
        }
        out.excursion = excursion;
        Ok(())
    }
}

/// A simulated general plant: its state, integrated over each control period by `substeps` RK4 steps with
/// the input held (zero-order hold).
#[derive(Debug, Clone)]
pub struct SimulatedSmoothPlant<P> {
    plant: P,
    state: Vec<f64>,
    step_s: f64,
    substeps: usize,
    /// The integration step `step_s / substeps` \[s\].
    substep_s: f64,
    stages: [Vec<f64>; 4],
    trial: Vec<f64>,
    workspace: Workspace<f64>,
    /// The discrete mode of the plant's Coulomb contact ([`SmoothPlant::switched_step`]).
    contact: CoulombState,
}

impl<P: SmoothPlant> SimulatedSmoothPlant<P> {
    /// `plant` at `initial_state` (t = 0).
    ///
    /// # Errors
    /// A state of the wrong length or not finite; a bad step or number of substeps.
    pub fn new(plant: P, initial_state: Vec<f64>, step_s: f64, substeps: usize) -> Result<Self> {
        positive("step_s", step_s)?;
        crate::simulation::check_substeps(substeps)?;
        let dim = plant.state_dim();
        if initial_state.len() != dim {
            return Err(Error::Equations(EquationsError::InvalidEquations {
                key: "initial_state".into(),
                message: format!("has {} values; the plant has {dim} states", initial_state.len()),
            }));
        }
        if let Some(&bad) = initial_state.iter().find(|v| !v.is_finite()) {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "initial_state",
                value: bad,
                requirement: "must be finite",
            }));
        }
        Ok(Self {
            plant,
            state: initial_state,
            step_s,
            substeps,
            substep_s: step_s / substeps as f64,
            stages: [vec![0.0; dim], vec![0.0; dim], vec![0.0; dim], vec![0.0; dim]],
            trial: vec![0.0; dim],
            workspace: Workspace::default(),
            contact: CoulombState::default(),
        })
    }

    /// The true plant.
    pub fn plant(&self) -> &P {
        &self.plant
    }

    /// The current state.
    pub fn state(&self) -> &[f64] {
        &self.state
    }

    /// One RK4 step of the true plant from `t_s` over `h` with `u` held: on stack arrays for up to 8 states
    /// (the loops unrolled, no bounds checks), on the plant's buffers beyond.
    fn rk4_step(&mut self, t_s: f64, u: &[f64], h: f64) -> Result<()> {
        macro_rules! fixed {
            ($($n:literal)*) => {
                match self.state.len() {
                    $($n => return rk4_fixed::<P, $n>(&self.plant, &mut self.workspace, &mut self.state, t_s, u, h),)*
                    _ => {}
                }
            };
        }
        fixed!(1 2 3 4 5 6 7 8);
        let [k1, k2, k3, k4] = &mut self.stages;
        let (plant, ws, z, trial) = (&self.plant, &mut self.workspace, &mut self.state, &mut self.trial);
        // The stages in the arithmetic of `crate::simulation::rk4_step`: z + (h/2) k, z + h k, then
        // z + h/6 (k1 + 2 (k2 + k3) + k4); iterators instead of indices (no bounds checks).
        let stage = |trial: &mut [f64], z: &[f64], k: &[f64], scale: f64| {
            for ((t, &zi), &ki) in trial.iter_mut().zip(z).zip(k) {
                *t = zi + scale * ki;
            }
        };
        plant.vector_field(t_s, z, u, k1, ws)?;
        stage(trial, z, k1, 0.5 * h);
        plant.vector_field(t_s + 0.5 * h, trial, u, k2, ws)?;
        stage(trial, z, k2, 0.5 * h);
        plant.vector_field(t_s + 0.5 * h, trial, u, k3, ws)?;
        stage(trial, z, k3, h);
        plant.vector_field(t_s + h, trial, u, k4, ws)?;
        let sixth = h / 6.0;
        for ((zi, (&a, &b)), (&c, &d)) in z.iter_mut().zip(k1.iter().zip(k2.iter())).zip(k3.iter().zip(k4.iter())) {
            *zi += sixth * (a + 2.0 * (b + c) + d);
        }
        Ok(())
    }
}

impl<P: SmoothPlant> SimulatedSmoothPlant<P> {
    /// `u` has one value per input of the plant.
    #[inline(always)]
    fn check_input(&self, u: &[f64]) -> Result<()> {
        let m = self.plant.input_dim();
        if u.len() != m {
            return Err(Error::Input(InputError::LengthMismatch { what: "input", expected: m, got: u.len() }));
        }
        Ok(())
    }

    /// [`SampledPlant::hold`] on the state `z` of `N` values (the arithmetic of [`rk4_fixed`], without the
    /// dispatch on the state size): `substeps` steps of `h = step_s / substeps` from `t = sample step_s`.
    #[inline(always)]
    fn hold_sized<const N: usize>(&mut self, z: &mut [f64; N], sample: u64, u: &[f64]) -> Result<()> {
        let t = sample as f64 * self.step_s;
        self.check_input(u)?;
        self.hold_from(z, t, u)
    }

    /// The substeps of [`SimulatedSmoothPlant::hold_sized`] from `t = sample step_s`, `u` checked.
    #[inline(always)]
    fn hold_from<const N: usize>(&mut self, z: &mut [f64; N], t: f64, u: &[f64]) -> Result<()> {
        let h = self.substep_s;
        for j in 0..self.substeps {
            let tj = t + j as f64 * h;
            if !self.plant.switched_step(tj, z, u, h, &mut self.contact, &mut self.workspace) {
                rk4_fixed::<P, N>(&self.plant, &mut self.workspace, z, tj, u, h).map_err(|e| e.at_time(t))?;
            }
        }
        Ok(())
    }
}

/// The controller side of a [`GeneralClosedLoop`] for `N` states: [`SampledGeneralFeedback`] with the
/// measurement's size known at compile time, so that the period's loop inlines the whole sample.
struct SizedFeedback<'a, M, const N: usize>(&'a mut SampledGeneralFeedback<M>);

impl<M: SmoothPlant, const N: usize> SampledController for SizedFeedback<'_, M, N> {
    #[inline(always)]
    fn samples_per_period(&self) -> usize {
        self.0.samples
    }

    #[inline(always)]
    fn step_s(&self) -> f64 {
        self.0.step_s
    }

    #[inline(always)]
    fn state_dim(&self) -> usize {
        self.0.state_dim()
    }

    #[inline(always)]
    fn channels(&self) -> usize {
        self.0.channels()
    }

    #[inline(always)]
    fn evaluate(&mut self, sample: u64, z: &[f64], v: &[f64], out: &mut Sample) -> Result<()> {
        match <&[f64; N]>::try_from(z) {
            Ok(z) => self.0.evaluate_sized(sample, z, v, out),
            Err(_) => self.0.evaluate(sample, z, v, out),
        }
    }

    #[inline(always)]
    fn check(&mut self, sample: u64, z: &[f64]) -> Result<()> {
        self.0.check(sample, z)
    }

    #[inline(always)]
    fn checks_inputs(&self) -> bool {
        self.0.checks_inputs()
    }
}

/// The plant side of a [`GeneralClosedLoop`] for `N` states: the simulation with its state copied to the
/// stack for the period (written back at its end) and stepped by [`rk4_fixed`] without the dispatch on the
/// state size.
struct SizedPlant<'a, P, const N: usize> {
    simulation: &'a mut SimulatedSmoothPlant<P>,
    z: [f64; N],
}

impl<P: SmoothPlant, const N: usize> SampledPlant for SizedPlant<'_, P, N> {
    #[inline(always)]
    fn state_dim(&self) -> usize {
        N
    }

    #[inline(always)]
    fn measurement(&self) -> &[f64] {
        &self.z
    }

    #[inline(always)]
    fn hold(&mut self, sample: u64, u: &[f64]) -> Result<()> {
        self.simulation.hold_sized(&mut self.z, sample, u)
    }
}

/// [`SimulatedSmoothPlant::rk4_step`] for `N` states, the same arithmetic: the stages `z + (h/2) k`,
/// `z + h k`, then `z + h/6 (k1 + 2 (k2 + k3) + k4)`.
#[inline(always)]
fn rk4_fixed<P: SmoothPlant, const N: usize>(
    plant: &P,
    ws: &mut Workspace<f64>,
    state: &mut [f64],
    t_s: f64,
    u: &[f64],
    h: f64,
) -> Result<()> {
    let Ok(z) = <[f64; N]>::try_from(&*state) else {
        return Err(Error::Input(InputError::LengthMismatch { what: "state", expected: N, got: state.len() }));
    };
    let stage = |k: &[f64; N], scale: f64| -> [f64; N] { std::array::from_fn(|i| z[i] + scale * k[i]) };
    let (mut k1, mut k2, mut k3, mut k4) = ([0.0; N], [0.0; N], [0.0; N], [0.0; N]);
    plant.vector_field(t_s, &z, u, &mut k1, ws)?;
    plant.vector_field(t_s + 0.5 * h, &stage(&k1, 0.5 * h), u, &mut k2, ws)?;
    plant.vector_field(t_s + 0.5 * h, &stage(&k2, 0.5 * h), u, &mut k3, ws)?;
    plant.vector_field(t_s + h, &stage(&k3, h), u, &mut k4, ws)?;
    let sixth = h / 6.0;
    for (i, zi) in state.iter_mut().enumerate() {
        *zi = z[i] + sixth * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
    Ok(())
}

/// One period of a single-channel loop (one input, one tracked output) for `N` states: what
/// [`run_sampled_period`] does over [`SizedFeedback`] and [`SizedPlant`], the same arithmetic and the same
/// checks in the same order (so the same errors at the same samples), with the state on the stack and the
/// record's signals sliced once for the period instead of a [`Sample`] per sample. Per sample i at
/// `t = (first + i) h`: the design-region check on `z`, `u = u_eq + K phi(z) + v_i` (or `K (z - z_eq)`),
/// refused unless finite, `y(z)` and `p(z)`, the input gain every [`INPUT_GAIN_CHECK_SAMPLES`] samples,
/// `e_y = y - y_d,i`, `x_e = p - p_eq - p_d,i`, the record, and the hold of u; at the end, the region check
/// on the state that ends the period. The caller checked `feedforward` has N values and the plant one input.
///
/// # Errors
/// The first error of either side; `record` then holds the samples before it.
fn one_channel_period<P: SmoothPlant, M: SmoothPlant, const N: usize>(
    plant: &mut SimulatedSmoothPlant<P>,
    feedback: &mut SampledGeneralFeedback<M>,
    z: &mut [f64; N],
    first: u64,
    feedforward: &[f64],
    record: &mut PeriodRecord,
) -> Result<()> {
    let n = feedback.samples;
    if record.len() != n || record.state_dim != N || record.channels != 1 || record.states.len() != n * N {
        *record = PeriodRecord::with_channels(n, N, 1);
    }
    let h = feedback.step_s;
    record.start_time_s = first as f64 * h;
    record.step_s = h;
    let stopped = one_channel_samples(plant, feedback, z, first, feedforward, record);
    if let Err((i, error)) = stopped {
        record.truncate(i);
        return Err(error);
    }
    feedback.check(first + n as u64, z)
}

/// The samples of [`one_channel_period`]; an error comes with the index of the sample it stopped at.
#[inline(always)]
fn one_channel_samples<P: SmoothPlant, M: SmoothPlant, const N: usize>(
    plant: &mut SimulatedSmoothPlant<P>,
    feedback: &mut SampledGeneralFeedback<M>,
    z: &mut [f64; N],
    first: u64,
    feedforward: &[f64],
    record: &mut PeriodRecord,
) -> std::result::Result<(), (usize, Error)> {
    let n = feedback.samples;
    let h = feedback.step_s;
    let p_eq = feedback.controller.equilibrium_outputs().first().copied().unwrap_or(0.0);
    let PeriodRecord {
        output_error, tracking_error, excursion, control, feedforward: applied, demanded, states, ..
    } = record;
    // Every signal exactly one period long: the stores below need no bounds checks.
    let signals = (&mut output_error[..n], &mut tracking_error[..n], &mut excursion[..n], &mut control[..n]);
    let (output_error, tracking_error, excursion, control) = signals;
    let (applied, demanded, states) = (&mut applied[..n], &mut demanded[..n], &mut states[..n * N]);
    let (y_d, p_d, feedforward) =
        (&feedback.reference_output[..n], &feedback.reference_position[..n], &feedforward[..n]);
    for i in 0..n {
        let sample = first + i as u64;
        let t = sample as f64 * h;
        let v = feedforward[i];
        let at = |error: Error| (i, error);
        // The controller side ([`SampledGeneralFeedback::evaluate`]).
        let ex = feedback.controller.model().excursion(z, &mut feedback.workspace);
        check_region(t, z, ex, feedback.max_excursion, &feedback.excursion_name).map_err(at)?;
        let mut u = [0.0];
        feedback.controller.control(z, &[v], &mut u);
        if !u[0].is_finite() {
            let sample = Sample { control: u.to_vec(), demanded: u.to_vec(), ..Sample::new(1) };
            crate::sampled::check_inputs(t, z, &sample).map_err(at)?;
        }
        let (mut y, mut p) = ([0.0], [0.0]);
        feedback.controller.outputs_at(z, &mut y, Some(&mut p)).map_err(|e| at(e.at_time(t)))?;
        if sample.is_multiple_of(INPUT_GAIN_CHECK_SAMPLES as u64) {
            feedback.controller.check_decoupling(t, z, &u).map_err(at)?;
        }
        // The record ([`crate::simulation::write_sample`]).
        output_error[i] = y[0] - y_d[i];
        tracking_error[i] = p[0] - p_eq - p_d[i];
        excursion[i] = ex;
        control[i] = u[0];
        applied[i] = v;
        demanded[i] = u[0];
        states[i * N..(i + 1) * N].copy_from_slice(z);
        // The plant side ([`SampledPlant::hold`]; both sides sample at `settings.step_s`, so its t is this t).
        plant.hold_from(z, t, &u).map_err(at)?;
    }
    feedback.last_index = (first + n as u64 - 1, n - 1);
    Ok(())
}

impl<P: SmoothPlant> SampledPlant for SimulatedSmoothPlant<P> {
    fn state_dim(&self) -> usize {
        self.state.len()
    }

    fn measurement(&self) -> &[f64] {
        &self.state
    }

    fn hold(&mut self, sample: u64, u: &[f64]) -> Result<()> {
        let t = sample as f64 * self.step_s;
        self.check_input(u)?;
        let h = self.substep_s;
        for j in 0..self.substeps {
            let tj = t + j as f64 * h;
            if !self.plant.switched_step(tj, &mut self.state, u, h, &mut self.contact, &mut self.workspace) {
                self.rk4_step(tj, u, h).map_err(|e| e.at_time(t))?;
            }
        }
        Ok(())
    }
}

/// The true plant `P` under the controller designed on the nominal model `M`: a [`SimulatedSmoothPlant`]
/// and a [`SampledGeneralFeedback`].
#[derive(Debug, Clone)]
pub struct GeneralClosedLoop<P, M> {
    plant: SimulatedSmoothPlant<P>,
    feedback: SampledGeneralFeedback<M>,
    periods_done: u64,
}

impl<P: SmoothPlant, M: SmoothPlant> GeneralClosedLoop<P, M> {
    /// Starts the plant at `initial_state` at t = 0 (reference phase 0). The reference is the tracked
    /// output's excursion from its equilibrium value.
    ///
    /// # Errors
    /// A bad step, limit or initial state; a reference too rough for the relative degree; a singular mass
    /// matrix at the initial state; the initial state outside the design region.
    pub fn new(
        plant: P,
        mut controller: GeneralController<M>,
        references: &[PeriodicReference],
        initial_state: Vec<f64>,
        settings: SimulationSettings,
    ) -> Result<Self> {
        if let Some(r) = references.first() {
            samples_per_period(r.period_s(), settings.step_s)?;
        }
        positive("max_excursion", settings.max_excursion)?;
        let dim = plant.state_dim();
        if initial_state.len() != dim || controller.model().state_dim() != dim {
            return Err(Error::Equations(EquationsError::InvalidEquations {
                key: "initial_state".into(),
                message: format!(
                    "has {} values; the plant has {dim} states and the model {}",
                    initial_state.len(),
                    controller.model().state_dim()
                ),
            }));
        }
        let plant = SimulatedSmoothPlant::new(plant, initial_state, settings.step_s, settings.substeps)?;
        // The mass matrices must be regular at the initial state (plant and model).
        let mut dz = vec![0.0; dim];
        let mut ws = Workspace::default();
        let z0 = plant.state().to_vec();
        plant.plant().vector_field(0.0, &z0, controller.equilibrium_input(), &mut dz, &mut ws)?;
        let mut outputs = vec![0.0; controller.outputs()];
        controller.redefined_outputs(&z0, &mut outputs)?;
        let mut feedback = SampledGeneralFeedback::new(controller, references, &settings)?;
        // The initial state inside the design region.
        let excursion = plant.plant().excursion(&z0, &mut ws);
        check_region(0.0, &z0, excursion, settings.max_excursion, &feedback.excursion_name)?;
        feedback.workspace = ws;
        Ok(Self { plant, feedback, periods_done: 0 })
    }

    /// The current plant state.
    pub fn state(&self) -> &[f64] {
        self.plant.state()
    }

    /// The controller.
    pub fn controller(&self) -> &GeneralController<M> {
        self.feedback.controller()
    }

    /// The true plant.
    pub fn plant(&self) -> &P {
        self.plant.plant()
    }

    /// The desired tracked output p_d at the samples of one period (about the equilibrium output).
    pub fn reference_position(&self) -> &[f64] {
        self.feedback.reference_position()
    }

    /// The desired redefined output y_d at the samples of one period.
    pub fn reference_output(&self) -> &[f64] {
        self.feedback.reference_output()
    }

    /// The two sides: the controller side and the simulated plant.
    pub fn into_parts(self) -> (SampledGeneralFeedback<M>, SimulatedSmoothPlant<P>) {
        (self.feedback, self.plant)
    }
}

impl<P: SmoothPlant, M: SmoothPlant> RepetitiveProcess for GeneralClosedLoop<P, M> {
    fn samples_per_period(&self) -> usize {
        self.feedback.samples_per_period()
    }

    fn step_s(&self) -> f64 {
        self.feedback.step_s
    }

    fn state_dim(&self) -> usize {
        self.plant.state_dim()
    }

    fn channels(&self) -> usize {
        self.feedback.channels()
    }

    fn run_period(&mut self, feedforward: &[f64], record: &mut PeriodRecord) -> Result<()> {
        let first = self.periods_done * self.feedback.samples_per_period() as u64;
        // Up to 8 states: the period's loop for the state size (no dispatch per sample), the state on the
        // stack for the period and written back at its end (also when it stops early).
        // One channel (every single-input plant): the period's kernel, [`one_channel_period`].
        let one_channel = self.feedback.channels() == 1
            && self.plant.plant.input_dim() == 1
            && feedforward.len() == self.feedback.samples_per_period();
        macro_rules! fixed {
            ($($n:literal)*) => {
                match self.plant.state.len() {
                    $($n => if let Ok(&z) = <&[f64; $n]>::try_from(&self.plant.state[..]) {
                        if one_channel {
                            let mut z = z;
                            let result = one_channel_period(&mut self.plant, &mut self.feedback, &mut z, first, feedforward, record);
                            self.plant.state.copy_from_slice(&z);
                            result?;
                            self.periods_done += 1;
                            return Ok(());
                        }
                        let mut plant = SizedPlant::<P, $n> { simulation: &mut self.plant, z };
                        let mut feedback = SizedFeedback::<M, $n>(&mut self.feedback);
                        let result = run_sampled_period(&mut feedback, &mut plant, first, feedforward, record);
                        plant.simulation.state.copy_from_slice(&plant.z);
                        result?;
                        self.periods_done += 1;
                        return Ok(());
                    },)*
                    _ => {}
                }
            };
        }
        fixed!(1 2 3 4 5 6 7 8);
        run_sampled_period(&mut self.feedback, &mut self.plant, first, feedforward, record)?;
        self.periods_done += 1;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::{GeneralClosedLoop, SmoothPlant};
    use crate::sampled::{Sample, SampledController};
    use crate::simulation::{PeriodRecord, RepetitiveProcess, run_sampled_period};
    use crate::{CartPole, CartPoleModel, CartPoleParameters, Friction, GeneralExperiment, InputDisturbance};

    /// Two periods of `fast` by its `run_period` (the one-channel kernel) and of `slow` by the generic driver on
    /// the unsized sides (the path of more than 8 states): the same records (to the bit, `-0` included), the
    /// same errors at the same sample, the same state after.
    fn same_periods<P: SmoothPlant, M: SmoothPlant>(mut fast: GeneralClosedLoop<P, M>, v: &[f64]) -> bool {
        let mut slow = fast.clone();
        let n = fast.samples_per_period() as u64;
        let mut stopped = false;
        for period in 0..2 {
            let (mut a, mut b) = (PeriodRecord::default(), PeriodRecord::default());
            let fast_result = fast.run_period(v, &mut a);
            let slow_result = run_sampled_period(&mut slow.feedback, &mut slow.plant, period * n, v, &mut b);
            slow.periods_done += 1;
            assert_eq!(fast_result, slow_result, "period {period}");
            assert_eq!(format!("{a:?}"), format!("{b:?}"), "period {period}");
            assert_eq!(format!("{:?}", fast.state()), format!("{:?}", slow.state()), "period {period}");
            stopped |= fast_result.is_err();
            if stopped {
                break;
            }
        }
        stopped
    }

    /// The one-channel kernel is the generic period: on the plant as the nominal model (feedback on z - z_eq),
    /// on the one stack (feedback coordinates) with a disturbance and viscous and exact Coulomb friction (the
    /// switched step), for a quiet feedforward, a pushing one, and one that throws the pendulum out of the
    /// design region.
    #[test]
    fn the_one_channel_kernel_gives_the_generic_periods_bits_and_errors() {
        let sigma = CartPoleParameters::PAPER;
        let z0 = vec![0.13, -0.13, -0.1, 0.2];
        let plain = GeneralExperiment::paper_with(sigma, sigma, z0.clone()).simulation().unwrap();
        let forced =
            CartPole::new(sigma, InputDisturbance::sine(0.5, 1.0).unwrap(), Friction::new(0.3, 0.05, 0.0).unwrap())
                .unwrap();
        let model = CartPoleModel::new(sigma, 10.0).unwrap();
        let one_stack = GeneralExperiment::paper_with(forced, model, z0).simulation().unwrap();
        let n = plain.samples_per_period();
        for (amplitude, stops) in [(0.0, false), (2.0, false), (300.0, true)] {
            // A steady push of 300 N throws the pendulum over; the others swing the cart.
            let v: Vec<f64> =
                (0..n).map(|i| if stops { amplitude } else { amplitude * (i as f64 * 0.01).sin() }).collect();
            assert_eq!(same_periods(plain.clone(), &v), stops, "plain, amplitude {amplitude}");
            assert_eq!(same_periods(one_stack.clone(), &v), stops, "one stack, amplitude {amplitude}");
        }
    }

    /// The period index kept between samples gives what `sample mod N` gives, in order, out of order and
    /// across periods (the step API may evaluate any sample).
    #[test]
    fn the_period_index_is_the_sample_mod_n_in_any_order() {
        let sigma = CartPoleParameters::PAPER;
        let e = GeneralExperiment::paper_with(sigma, sigma, vec![0.13, -0.13, -0.1, 0.2]);
        let mut kept = e.sampled_controller().unwrap();
        let n = kept.samples_per_period() as u64;
        let z = [0.01, -0.02, 0.03, 0.01];
        let order = [0, 1, 2, 7, 6, n - 1, n, n + 1, 3 * n - 1, 3 * n, 5, 5, 2 * n + 5];
        let mut seen = Vec::new();
        for sample in order {
            let (mut a, mut b) = (Sample::new(1), Sample::new(1));
            kept.evaluate(sample, &z, &[0.0], &mut a).unwrap();
            let mut fresh = e.sampled_controller().unwrap();
            fresh.evaluate(sample, &z, &[0.0], &mut b).unwrap();
            assert_eq!(a.output_error, b.output_error, "sample {sample}");
            assert_eq!(a.tracking_error, b.tracking_error, "sample {sample}");
            seen.push(a.output_error[0]);
        }
        // The reference moves over the period (7 indices, 0 and N - 1 both at its rest): a wrong index
        // would change the errors.
        seen.sort_by(f64::total_cmp);
        seen.dedup();
        assert!(seen.len() >= 6, "{seen:?}");
    }
}
