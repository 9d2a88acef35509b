//! A general plant under the general controller, RK4 with the input held between samples (zero-order
//! hold), the plant running without reset from one period into the next.

use super::{GeneralController, SmoothPlant, Workspace};
use crate::error::{Error, Result, positive};
use crate::reference::PeriodicReference;
use crate::simulation::{PeriodRecord, RepetitiveProcess, SimulationSettings, samples_per_period};

/// `[p_d, p_d', .., p_d^(order)]` of the reference at `t_s`.
///
/// # Errors
/// [`Error::ReferenceTooRough`] if the shape has no continuous derivative of that order.
pub(crate) fn reference_derivatives(reference: &PeriodicReference, t_s: f64, out: &mut [f64]) -> Result<()> {
    let order = out.len().saturating_sub(1);
    let continuity = reference.shape().continuity();
    if order > continuity {
        return Err(Error::ReferenceTooRough { shape: reference.shape().name(), needed: order, has: continuity });
    }
    for (k, o) in out.iter_mut().enumerate() {
        *o = reference.derivative(t_s, k);
    }
    Ok(())
}

/// The input gain of y (`L_g L_f^(r-1) h` of the model) is checked every this many samples (it costs about
/// as much as the rest of a sample; a sign change shows up within this many control periods).
pub const INPUT_GAIN_CHECK_SAMPLES: usize = 50;

/// The true plant `P` under the controller designed on the nominal model `M`.
#[derive(Debug, Clone)]
pub struct GeneralClosedLoop<P, M> {
    plant: P,
    controller: GeneralController<M>,
    step_s: f64,
    substeps: usize,
    max_excursion: f64,
    reference_position: Vec<f64>,
    reference_output: Vec<f64>,
    true_equilibrium_output: f64,
    state: Vec<f64>,
    stages: [Vec<f64>; 4],
    trial: Vec<f64>,
    workspace: Workspace<f64>,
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
        reference: &PeriodicReference,
        initial_state: Vec<f64>,
        settings: SimulationSettings,
    ) -> Result<Self> {
        let n = samples_per_period(reference.period_s(), settings.step_s)?;
        positive("max_excursion", settings.max_excursion)?;
        if !(1..=crate::simulation::MAX_SUBSTEPS).contains(&settings.substeps) {
            return Err(Error::InvalidParameter {
                name: "substeps",
                value: settings.substeps as f64,
                requirement: "must be an integer in 1 ..= 1000",
            });
        }
        let dim = plant.state_dim();
        if initial_state.len() != dim || controller.model().state_dim() != dim {
            return Err(Error::InvalidEquations {
                key: "initial_state".into(),
                message: format!(
                    "has {} values; the plant has {dim} states and the model {}",
                    initial_state.len(),
                    controller.model().state_dim()
                ),
            });
        }
        if let Some(&bad) = initial_state.iter().find(|v| !v.is_finite()) {
            return Err(Error::InvalidParameter { name: "initial_state", value: bad, requirement: "must be finite" });
        }
        let h = settings.step_s;
        let r = controller.relative_degree();
        let mut derivatives = vec![0.0; r];
        let (mut reference_position, mut reference_output) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for i in 0..n {
            reference_derivatives(reference, i as f64 * h, &mut derivatives)?;
            reference_position.push(derivatives[0]);
            reference_output.push(controller.desired_output(&derivatives));
        }
        let mut workspace = Workspace::default();
        let true_equilibrium_output = plant.tracked_output(controller.equilibrium_state(), &mut workspace);
        // The mass matrices must be regular at the initial state (plant and model).
        let mut dz = vec![0.0; dim];
        plant.vector_field(0.0, &initial_state, controller.equilibrium_input(), &mut dz, &mut workspace)?;
        controller.redefined_output(&initial_state)?;
        let mut sim = Self {
            plant,
            controller,
            step_s: h,
            substeps: settings.substeps,
            max_excursion: settings.max_excursion,
            reference_position,
            reference_output,
            true_equilibrium_output,
            stages: [vec![0.0; dim], vec![0.0; dim], vec![0.0; dim], vec![0.0; dim]],
            trial: vec![0.0; dim],
            state: initial_state,
            workspace,
            periods_done: 0,
        };
        sim.check(0.0)?;
        Ok(sim)
    }

    /// The current plant state.
    pub fn state(&self) -> &[f64] {
        &self.state
    }

    /// The controller.
    pub fn controller(&self) -> &GeneralController<M> {
        &self.controller
    }

    /// The true plant.
    pub fn plant(&self) -> &P {
        &self.plant
    }

    /// The desired tracked output p_d at the samples of one period (about the equilibrium output).
    pub fn reference_position(&self) -> &[f64] {
        &self.reference_position
    }

    /// The desired redefined output y_d at the samples of one period.
    pub fn reference_output(&self) -> &[f64] {
        &self.reference_output
    }

    fn check(&mut self, t_s: f64) -> Result<()> {
        if !self.state.iter().all(|v| v.is_finite()) {
            return Err(Error::NonFiniteState { t_s });
        }
        let ex = self.plant.excursion(&self.state, &mut self.workspace);
        if ex > self.max_excursion {
            return Err(Error::LeftDesignRegion {
                t_s,
                quantity: self.plant.excursion_name(),
                value: ex,
                limit: self.max_excursion,
            });
        }
        Ok(())
    }

    /// One control period of the true plant from `t_s` with `u` held: `substeps` RK4 steps.
    fn advance(&mut self, t_s: f64, u: f64) -> Result<()> {
        let h = self.step_s / self.substeps as f64;
        for j in 0..self.substeps {
            self.rk4_step(t_s + j as f64 * h, u, h)?;
        }
        Ok(())
    }

    /// One RK4 step of the true plant from `t_s` over `h` with `u` held.
    fn rk4_step(&mut self, t_s: f64, u: f64, h: f64) -> Result<()> {
        let n = self.state.len();
        let [k1, k2, k3, k4] = &mut self.stages;
        let (plant, ws, z, trial) = (&self.plant, &mut self.workspace, &mut self.state, &mut self.trial);
        plant.vector_field(t_s, z, u, k1, ws)?;
        for i in 0..n {
            trial[i] = z[i] + 0.5 * h * k1[i];
        }
        plant.vector_field(t_s + 0.5 * h, trial, u, k2, ws)?;
        for i in 0..n {
            trial[i] = z[i] + 0.5 * h * k2[i];
        }
        plant.vector_field(t_s + 0.5 * h, trial, u, k3, ws)?;
        for i in 0..n {
            trial[i] = z[i] + h * k3[i];
        }
        plant.vector_field(t_s + h, trial, u, k4, ws)?;
        for i in 0..n {
            z[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        }
        Ok(())
    }

    fn sample(&mut self, i: usize, t: f64, v: f64, record: &mut PeriodRecord) -> Result<()> {
        self.check(t)?;
        let z = &self.state;
        let u = self.controller.control(z, v);
        let with_time = |e: Error| e.at_time(t);
        let y = self.controller.redefined_output(z).map_err(with_time)?;
        if (self.periods_done as usize * self.reference_output.len() + i).is_multiple_of(INPUT_GAIN_CHECK_SAMPLES) {
            self.controller.check_input_gain(t, &self.state, u)?;
        }
        let z = &self.state;
        let n = z.len();
        record.output_error[i] = y - self.reference_output[i];
        record.tracking_error[i] = self.plant.tracked_output(z, &mut self.workspace)
            - self.true_equilibrium_output
            - self.reference_position[i];
        record.excursion[i] = self.plant.excursion(z, &mut self.workspace);
        record.control[i] = u;
        record.feedforward[i] = v;
        record.states[i * n..(i + 1) * n].copy_from_slice(z);
        self.advance(t, u).map_err(with_time)
    }
}

impl<P: SmoothPlant, M: SmoothPlant> RepetitiveProcess for GeneralClosedLoop<P, M> {
    fn samples_per_period(&self) -> usize {
        self.reference_output.len()
    }

    fn step_s(&self) -> f64 {
        self.step_s
    }

    fn state_dim(&self) -> usize {
        self.state.len()
    }

    fn run_period(&mut self, feedforward: &[f64], record: &mut PeriodRecord) -> Result<()> {
        let n = self.reference_output.len();
        let dim = self.state.len();
        if feedforward.len() != n {
            record.truncate(0);
            return Err(Error::LengthMismatch { what: "feedforward", expected: n, got: feedforward.len() });
        }
        if record.len() != n || record.state_dim != dim || record.states.len() != n * dim {
            *record = PeriodRecord::with_capacity(n, dim);
        }
        let h = self.step_s;
        let first = self.periods_done * n as u64;
        record.start_time_s = first as f64 * h;
        record.step_s = h;
        for (i, &v) in feedforward.iter().enumerate() {
            let t = (first + i as u64) as f64 * h;
            if let Err(e) = self.sample(i, t, v, record) {
                record.truncate(i);
                return Err(e);
            }
        }
        self.periods_done += 1;
        let t_end = self.periods_done as f64 * n as f64 * h;
        self.check(t_end)
    }
}
