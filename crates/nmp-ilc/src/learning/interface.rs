//! What a learning law is and what it sees: the [`LearningLaw`] trait, the loop's [`LearningContext`], one
//! iteration's [`IterationData`], the probe API ([`Probe`], [`UpdateStep`]), and the length check of the
//! signals a law is given.

use crate::error::{Error, InputError, LawError, Result};

/// What a learning law may know about the loop it runs in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LearningContext {
    /// Sample period h \[s\].
    pub step_s: f64,
    /// Samples per period N.
    pub samples: usize,
    /// b0 of the nominal learning map H(s) = b0 / (s + rho) (23).
    pub b0: f64,
    /// rho [1/s] of the nominal learning map (23).
    pub rho: f64,
    /// m: the inputs (= tracked outputs) of a square plant, 1 for a single-input plant. Every per-sample
    /// signal a law sees (e_y, psi, v, u) holds m values per sample, sample-major: `x[i * m + j]` is
    /// channel j at sample i. For m > 1, b0 is not used (the nominal map is (sI + rho)^-1 D, D the
    /// decoupling matrix, which a law is given when it is built).
    pub channels: usize,
}

impl LearningContext {
    /// Period T = N h \[s\].
    pub fn period_s(&self) -> f64 {
        self.samples as f64 * self.step_s
    }
}

/// What one iteration recorded, as a learning law sees it.
#[derive(Debug, Clone, Copy)]
pub struct IterationData<'a> {
    /// Iteration k.
    pub iteration: usize,
    /// The steady-state output error e_y over the recorded period.
    pub output_error: &'a [f64],
    /// psi^k = H_+(e_y) (21).
    pub psi: &'a [f64],
    /// The feedforward v^k that was applied.
    pub feedforward: &'a [f64],
    /// The plant input u over the recorded period (feedback plus feedforward); a scale for probes.
    pub control: &'a [f64],
}

/// Extra experiments a law may ask for between iterations (the probe API, [`LearningLaw::update_probing`]).
///
/// A probe applies a feedforward of the law's choosing to the plant, from wherever the plant is, for a number
/// of periods, and returns the output error e_y of the last. Probe periods are plant periods of operation:
/// they count in [`RunReport::periods`](crate::RunReport::periods) (what a rig pays) but are not iterations
/// (no row, no observer call).
pub trait Probe {
    /// n_k: the periods the loop waits before it records (a probe of `wait_periods() + 1` periods records
    /// the steady state of its input, as an iteration does).
    fn wait_periods(&self) -> usize;

    /// Applies `feedforward` (one period of samples) for `periods` >= 1 periods and returns e_y over the last.
    ///
    /// # Errors
    /// The process's errors (the plant left the design region); [`crate::Error::LengthMismatch`](crate::InputError::LengthMismatch) for a
    /// feedforward of the wrong length.
    fn run(&mut self, feedforward: &[f64], periods: usize) -> Result<Vec<f64>>;
}

/// A learning law: maps what one iteration recorded to the next feedforward, `v^k -> v^{k+1}`.
pub trait LearningLaw {
    /// A short name (`"paper"`).
    fn name(&self) -> &'static str;

    /// Sets v^0; the default is v^0 = 0 (Algorithm 1, S1).
    ///
    /// # Errors
    /// A law that cannot start returns the reason.
    fn initialize(&mut self, _context: &LearningContext, feedforward: &mut [f64]) -> Result<()> {
        feedforward.fill(0.0);
        Ok(())
    }

    /// Updates `feedforward` in place from v^k to v^{k+1} (Algorithm 1, S5).
    ///
    /// # Errors
    /// A law that cannot update (e.g. a singular estimate) returns the reason; the loop stops.
    fn update(&mut self, context: &LearningContext, data: &IterationData<'_>, feedforward: &mut [f64]) -> Result<()>;

    /// The defaults this law computed when it was built (e.g. `gradient`'s `gamma` from the nominal map), as
    /// (config key, value); empty for a law that computes none.
    fn resolved_keys(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }

    /// Starts the update of v^k (Algorithm 1, S5) as a sequence of stages, so that a law may ask for probe
    /// experiments between them without blocking the loop: write v^{k+1} into `feedforward` and return
    /// [`UpdateStep::Done`], or write a probe's feedforward into `probe_feedforward` and return
    /// [`UpdateStep::Probe`]; the loop then applies it for n_k + 1 periods and calls
    /// [`LearningLaw::continue_update`] with e_y of the last. The default is one stage, [`LearningLaw::update`].
    ///
    /// # Errors
    /// As [`LearningLaw::update`].
    fn begin_update(
        &mut self,
        context: &LearningContext,
        data: &IterationData<'_>,
        feedforward: &mut [f64],
        _probe_feedforward: &mut [f64],
    ) -> Result<UpdateStep> {
        self.update(context, data, feedforward)?;
        Ok(UpdateStep::Done)
    }

    /// Continues a staged update after the probe it asked for; `probe_error` is e_y over the probe's last
    /// period. `data` is the iteration's, as in [`LearningLaw::begin_update`].
    ///
    /// # Errors
    /// [`crate::Error::ProbeRequired`](crate::LawError::ProbeRequired) for a law that never probes (the default); the law's errors.
    fn continue_update(
        &mut self,
        _context: &LearningContext,
        _data: &IterationData<'_>,
        _probe_error: &[f64],
        _feedforward: &mut [f64],
        _probe_feedforward: &mut [f64],
    ) -> Result<UpdateStep> {
        Err(Error::Law(LawError::ProbeRequired { law: self.name() }))
    }

    /// The whole staged update with a blocking `probe` ([`LearningLaw::begin_update`], then
    /// [`LearningLaw::continue_update`] after every probe the law asks for).
    ///
    /// # Errors
    /// As [`LearningLaw::update`], and the probe's errors.
    fn update_probing(
        &mut self,
        context: &LearningContext,
        data: &IterationData<'_>,
        probe: &mut dyn Probe,
        feedforward: &mut [f64],
    ) -> Result<()> {
        let mut probe_feedforward = vec![0.0; feedforward.len()];
        let mut step = self.begin_update(context, data, feedforward, &mut probe_feedforward)?;
        while step == UpdateStep::Probe {
            let measured = probe.run(&probe_feedforward, probe.wait_periods() + 1)?;
            step = self.continue_update(context, data, &measured, feedforward, &mut probe_feedforward)?;
        }
        Ok(())
    }
}

/// What a staged update asks for next ([`LearningLaw::begin_update`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UpdateStep {
    /// v^{k+1} is in the feedforward buffer.
    Done,
    /// Apply the probe feedforward for n_k + 1 periods and continue with e_y of the last.
    Probe,
}

macro_rules! forward_law {
    () => {
        fn name(&self) -> &'static str {
            (**self).name()
        }

        fn initialize(&mut self, context: &LearningContext, feedforward: &mut [f64]) -> Result<()> {
            (**self).initialize(context, feedforward)
        }

        fn update(
            &mut self,
            context: &LearningContext,
            data: &IterationData<'_>,
            feedforward: &mut [f64],
        ) -> Result<()> {
            (**self).update(context, data, feedforward)
        }

        fn begin_update(
            &mut self,
            context: &LearningContext,
            data: &IterationData<'_>,
            feedforward: &mut [f64],
            probe_feedforward: &mut [f64],
        ) -> Result<UpdateStep> {
            (**self).begin_update(context, data, feedforward, probe_feedforward)
        }

        fn continue_update(
            &mut self,
            context: &LearningContext,
            data: &IterationData<'_>,
            probe_error: &[f64],
            feedforward: &mut [f64],
            probe_feedforward: &mut [f64],
        ) -> Result<UpdateStep> {
            (**self).continue_update(context, data, probe_error, feedforward, probe_feedforward)
        }

        fn resolved_keys(&self) -> Vec<(&'static str, f64)> {
            (**self).resolved_keys()
        }
    };
}

/// A borrowed law is a law (the loop lends its law to the learning controller for a run).
impl<L: LearningLaw + ?Sized> LearningLaw for &mut L {
    forward_law!();
}

/// A boxed law is a law, so `LearningLoop<_, Box<dyn LearningLaw + Send>>` runs a law chosen at run time.
impl<L: LearningLaw + ?Sized> LearningLaw for Box<L> {
    forward_law!();
}

/// Checks the length of a signal a law is given.
pub(super) fn check_len(what: &'static str, expected: usize, got: usize) -> Result<()> {
    if expected == got { Ok(()) } else { Err(Error::Input(InputError::LengthMismatch { what, expected, got })) }
}
