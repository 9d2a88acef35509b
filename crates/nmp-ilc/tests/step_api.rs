#![allow(unsafe_code)] // the counting allocator of the allocation tests; the crates themselves forbid unsafe code
//! The step API (`LearningController`): the same numbers as the period-level loop, pinned to the paper run's
//! iterations.csv from before the step API existed; no allocation in `step`; the real-time mode; stop reasons.

use approx::assert_relative_eq;
use nmp_ilc::*;
use nmp_ilc::{InputError, RunError};

#[path = "common/allocations.rs"]
mod counting;
use counting::allocations;

/// The paper run's iterations.csv as written before the step API existed (commit 317a08b).
fn pinned_paper_iterations() -> Vec<Vec<f64>> {
    include_str!("data/paper_iterations.csv")
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().expect("a number")).collect())
        .collect()
}

fn row(m: &IterationMetrics) -> [f64; 8] {
    [
        m.iteration as f64,
        m.error_rms,
        m.redefined_error_rms,
        m.error_max,
        m.excursion_max,
        m.input_max,
        m.feedforward_rms,
        m.psi_rms,
    ]
}

fn assert_matches_pinned(report: &RunReport) {
    let pinned = pinned_paper_iterations();
    assert_eq!(report.iterations.len(), pinned.len());
    for (m, p) in report.iterations.iter().zip(&pinned) {
        for (a, b) in row(m).iter().zip(p) {
            assert_relative_eq!(*a, *b, max_relative = 1e-12, epsilon = 1e-300);
        }
    }
}

fn law(e: &CartPoleExperiment, name: &str) -> Box<dyn LearningLaw + Send> {
    let spec = LawSpec::from_name(name).expect("a law");
    e.build_law(&spec, InitialFeedforward::Zero).expect("builds")
}

#[test]
fn the_loop_reproduces_the_pinned_paper_run() {
    let report = CartPoleExperiment::paper().run(&mut NoObserver).unwrap();
    assert_matches_pinned(&report);
    assert_eq!(report.reason, Some(StopReason::IterationBudget { iterations: 30 }));
}

#[test]
fn the_step_api_reproduces_the_loop_sample_by_sample() {
    let e = CartPoleExperiment::paper();
    let mut controller = e.learning_controller(PaperLaw::new(e.controller.learning_gain).unwrap()).unwrap();
    let mut plant = e.simulated_plant().unwrap();
    let report = controller.run_against(&mut plant, &mut NoObserver);
    assert_matches_pinned(&report);
    let looped = e.run(&mut NoObserver).unwrap();
    assert_eq!(report.iterations, looped.iterations);
    assert_eq!(report.final_feedforward, looped.final_feedforward);
    assert_eq!(report.periods, looped.periods);
    assert_eq!(controller.iteration(), 30);
    assert_eq!(controller.samples_done(), 30 * 3 * 2000);
}

#[test]
fn probing_laws_run_through_the_step_api_as_through_the_loop() {
    let mut e = CartPoleExperiment::paper();
    e.simulation.iterations = 4;
    let looped = e.learning_loop(law(&e, "model-free")).unwrap().run(&mut NoObserver);
    let mut controller = e.learning_controller(law(&e, "model-free")).unwrap();
    let report = controller.run_against(&mut e.simulated_plant().unwrap(), &mut NoObserver);
    assert_eq!(report.iterations, looped.iterations);
    assert_eq!(report.periods, looped.periods);
    // Iteration 0, one adjoint probe and one line-search probe of n_k + 1 periods each, iteration 1, ...
    assert_eq!(report.periods[..2], [3, 3 + 2 * 3 + 3]);
}

#[test]
fn general_plants_step_as_they_loop() {
    let sigma = CartPoleParameters::PAPER;
    let e = GeneralExperiment::paper_with(sigma, sigma, vec![0.13, -0.13, -0.1, 0.2]);
    let spec = LawSpec::from_name("harmonic-newton").unwrap();
    let mut short = e.clone();
    short.simulation.iterations = 5;
    let looped =
        short.learning_loop(short.build_law(&spec, InitialFeedforward::Zero).unwrap()).unwrap().run(&mut NoObserver);
    let mut controller = short.learning_controller(short.build_law(&spec, InitialFeedforward::Zero).unwrap()).unwrap();
    let report = controller.run_against(&mut short.simulated_plant().unwrap(), &mut NoObserver);
    assert_eq!(report.iterations, looped.iterations);
    assert!(report.iterations[4].error_rms < 1e-2 * report.iterations[0].error_rms);
}

/// Steps `iterations` iterations and returns the allocations made inside `step` (on this thread).
fn allocations_in_step<C: SampledController, L: LearningLaw, I: StableInversion, P: SampledPlant>(
    controller: &mut LearningController<C, L, I>,
    plant: &mut P,
    samples: u64,
) -> usize {
    let mut inside = 0;
    for sample in 0..samples {
        let before = allocations();
        let u = controller.step(plant.measurement()).unwrap();
        inside += allocations() - before;
        plant.hold(sample, u).unwrap();
    }
    inside
}

#[test]
fn step_never_allocates_with_the_paper_and_harmonic_newton_laws() {
    let mut e = CartPoleExperiment::paper();
    e.simulation.iterations = 6;
    let samples = 6 * 3 * 2000;
    for name in ["paper", "harmonic-newton"] {
        let mut controller = e.learning_controller(law(&e, name)).unwrap();
        let mut plant = e.simulated_plant().unwrap();
        let inside = allocations_in_step(&mut controller, &mut plant, samples);
        assert_eq!(controller.iteration(), 6, "{name}");
        assert_eq!(inside, 0, "{name}: step allocated {inside} times");
    }
}

#[test]
fn real_time_step_never_allocates_on_the_callers_thread_and_converges() {
    let mut e = CartPoleExperiment::paper();
    e.simulation.iterations = 8;
    for name in ["paper", "harmonic-newton"] {
        let mut controller = e.learning_controller(law(&e, name)).unwrap().real_time().unwrap();
        assert_eq!(controller.mode(), UpdateMode::RealTime);
        let mut plant = e.simulated_plant().unwrap();
        // A generous number of samples: the late periods of the worker add to the n_k + 1 per iteration, and an
        // unpaced simulated period takes a fraction of a millisecond, so on a loaded machine the worker may
        // reply hundreds of periods late.
        let mut inside = 0;
        let mut sample = 0u64;
        while controller.is_learning() && sample < 8 * 2000 * 2000 {
            let before = allocations();
            let u = controller.step(plant.measurement()).unwrap();
            inside += allocations() - before;
            plant.hold(sample, u).unwrap();
            sample += 1;
        }
        assert_eq!(inside, 0, "{name}: step allocated {inside} times");
        let report = controller.finish(&mut NoObserver);
        assert_eq!(report.reason, Some(StopReason::IterationBudget { iterations: 8 }), "{name}");
        let sync = e.learning_loop(law(&e, name)).unwrap().run(&mut NoObserver);
        // One wait period of each iteration runs v^k while v^{k+1} is computed: a slightly different transient,
        // the same contraction.
        let (rt, sy) = (report.iterations[7].error_rms, sync.iterations[7].error_rms);
        assert!(rt < 0.05 * report.iterations[0].error_rms, "{name}: real-time {rt:e}");
        if name == "paper" {
            assert!((rt / sy - 1.0).abs() < 0.5, "real-time {rt:e} vs synchronous {sy:e}");
        }
        // At least n_k + 1 = 3 periods per iteration; more when the worker's reply comes later than one period
        // (a simulated period takes 0.2 ms here; at a rig's pace see `a_late_period_counts_as_a_wait_period`).
        for (k, w) in report.periods.windows(2).enumerate() {
            assert!(w[1] - w[0] >= 3, "{name}: iteration {} took {} periods", k + 1, w[1] - w[0]);
        }
    }
}

/// A worker slower than many periods (a law that sleeps 5 ms against a simulated period of a fraction of a
/// millisecond): only the period in which v^{k+1} arrives counts as a wait, so every recorded period is preceded
/// by n_k - 1 = 1 whole period of the same v, however many periods the update came late.
#[test]
fn a_late_update_still_waits_before_its_record() {
    struct Slow(Box<dyn LearningLaw + Send>);
    impl LearningLaw for Slow {
        fn name(&self) -> &'static str {
            "slow"
        }
        fn update(&mut self, context: &LearningContext, data: &IterationData<'_>, v: &mut [f64]) -> Result<()> {
            std::thread::sleep(std::time::Duration::from_millis(5));
            self.0.update(context, data, v)
        }
    }
    #[derive(Default)]
    struct Periods {
        feedforward: Vec<Vec<f64>>,
        recorded: Vec<usize>,
    }
    impl Observer for Periods {
        fn observe_period(&mut self, _iteration: usize, _period: usize, record: &PeriodRecord) {
            self.feedforward.push(record.feedforward.clone());
        }
        fn observe_iteration(&mut self, record: &IterationRecord<'_>) {
            assert_eq!(self.feedforward.last(), Some(&record.period.feedforward));
            self.recorded.push(self.feedforward.len() - 1);
        }
    }
    let mut e = CartPoleExperiment::paper();
    e.simulation.iterations = 4;
    let mut controller = e.learning_controller(Slow(law(&e, "paper"))).unwrap().real_time().unwrap();
    let mut periods = Periods::default();
    let report = controller.run_against(&mut e.simulated_plant().unwrap(), &mut periods);
    assert_eq!(report.reason, Some(StopReason::IterationBudget { iterations: 4 }));
    assert_eq!(periods.recorded.len(), 4);
    for (k, &p) in periods.recorded.iter().enumerate() {
        let v = &periods.feedforward;
        assert_eq!(v[p - 1], v[p], "iteration {k}: the period before the record ran another v");
        if k > 0 {
            assert_ne!(v[p], v[periods.recorded[k - 1]], "iteration {k}: v^{k} never arrived");
        }
    }
}

/// A plant that answers at once: the late period in which the update arrives counts as a wait period, so with
/// a worker that replies within the period each iteration still takes n_k + 1 periods.
#[test]
fn a_late_period_counts_as_a_wait_period() {
    struct Slow<P>(P);
    impl<P: SampledPlant> SampledPlant for Slow<P> {
        fn state_dim(&self) -> usize {
            self.0.state_dim()
        }
        fn measurement(&self) -> &[f64] {
            self.0.measurement()
        }
        fn hold(&mut self, sample: u64, u: &[f64]) -> Result<()> {
            // Real time at 1/20 of the rig's pace: 50 us per sample, so the update always arrives within the
            // first (late) period.
            std::thread::sleep(std::time::Duration::from_micros(50));
            self.0.hold(sample, u)
        }
    }
    let mut e = CartPoleExperiment::paper();
    e.simulation.iterations = 3;
    let mut controller = e.learning_controller(law(&e, "paper")).unwrap().real_time().unwrap();
    let report = controller.run_against(&mut Slow(e.simulated_plant().unwrap()), &mut NoObserver);
    assert_eq!(report.periods, [3, 6, 9]);
}

#[test]
fn real_time_needs_a_wait_period() {
    let mut e = CartPoleExperiment::paper();
    e.controller.wait_periods = 0;
    let Err(err) = e.learning_controller(law(&e, "paper")).unwrap().real_time() else {
        panic!("real-time mode with n_k = 0 was accepted")
    };
    assert!(err.to_string().contains("wait_periods"), "{err}");
}

#[test]
fn an_observer_can_stop_learning_and_the_controller_goes_on() {
    struct StopAfter(usize, usize);
    impl Observer for StopAfter {
        fn observe_iteration(&mut self, _record: &IterationRecord<'_>) {
            self.1 += 1;
        }
        fn should_stop(&mut self) -> bool {
            self.1 >= self.0
        }
    }
    let e = CartPoleExperiment::paper();
    let mut controller = e.learning_controller(law(&e, "paper")).unwrap();
    let mut plant = e.simulated_plant().unwrap();
    let report = controller.run_against(&mut plant, &mut StopAfter(3, 0));
    assert_eq!(report.reason, Some(StopReason::Requested { iterations: 3 }));
    assert_eq!(report.iterations.len(), 3);
    assert!(report.stop.is_none() && report.converged.is_none());
    // After the stop the controller still controls, with v^3, and records nothing.
    let u = controller.step(plant.measurement()).unwrap();
    assert!(u.iter().all(|x| x.is_finite()));
    assert_eq!(controller.iteration(), 3);
}

#[test]
fn a_wrong_measurement_is_an_error_that_changes_nothing() {
    let e = CartPoleExperiment::paper();
    let mut controller = e.learning_controller(law(&e, "paper")).unwrap();
    let err = controller.step(&[0.0, 0.0]).unwrap_err();
    assert!(matches!(err, Error::Input(InputError::LengthMismatch { expected: 4, got: 2, .. })), "{err}");
    assert_eq!(controller.samples_done(), 0);
    assert!(controller.is_learning());
}

#[test]
fn stop_reasons_are_not_errors_unless_something_failed() {
    // Converged.
    let mut e = CartPoleExperiment::paper();
    e.simulation.stop_below_m = Some(1e-2);
    let mut c = e.learning_controller(law(&e, "paper")).unwrap();
    let report = c.run_against(&mut e.simulated_plant().unwrap(), &mut NoObserver);
    assert!(matches!(report.reason, Some(StopReason::Converged(_))));
    assert!(report.reason.as_ref().unwrap().error().is_none());
    // Left the design region: a state outside the angle limit from the start.
    let mut e = CartPoleExperiment::paper();
    e.plant.initial_state[2] = 2.0;
    let mut c = e.learning_controller(law(&e, "paper")).unwrap();
    let report = c.run_against(&mut e.simulated_plant().unwrap(), &mut NoObserver);
    let reason = report.reason.clone().unwrap();
    assert_eq!(reason.name(), "left-design-region");
    assert!(matches!(reason.error().unwrap().error, Error::Run(RunError::LeftDesignRegion { .. })));
    assert!(report.stop.is_some());
}

/// A plant that reports the cart position as `value` from sample `from` on (a sensor gone wild); from then on
/// its simulated state stays where it was (the inputs are recorded, not applied).
struct Wild<P> {
    inner: P,
    value: f64,
    from: u64,
    sample: u64,
    reported: Vec<f64>,
    inputs: Vec<f64>,
}

impl<P: SampledPlant> Wild<P> {
    fn new(inner: P, value: f64, from: u64) -> Self {
        let reported = inner.measurement().to_vec();
        Self { inner, value, from, sample: 0, reported, inputs: Vec::new() }
    }
}

impl<P: SampledPlant> SampledPlant for Wild<P> {
    fn state_dim(&self) -> usize {
        self.inner.state_dim()
    }
    fn measurement(&self) -> &[f64] {
        &self.reported
    }
    fn hold(&mut self, sample: u64, u: &[f64]) -> Result<()> {
        self.inputs.extend_from_slice(u);
        if sample < self.from {
            self.inner.hold(sample, u)?;
        }
        self.sample = sample + 1;
        self.reported.copy_from_slice(self.inner.measurement());
        if self.sample >= self.from {
            self.reported[0] = self.value;
        }
        Ok(())
    }
}

#[test]
fn a_huge_measurement_stops_the_run_before_a_non_finite_input_is_applied() {
    let mut e = CartPoleExperiment::paper();
    e.simulation.iterations = 2;
    let h = e.simulation.step_s;
    let mut controller = e.learning_controller(law(&e, "paper")).unwrap();
    let mut plant = Wild::new(e.simulated_plant().unwrap(), 1e308, 5);
    let report = controller.run_against(&mut plant, &mut NoObserver);
    assert_eq!(plant.inputs.len(), 5, "only the inputs before the huge measurement were applied");
    assert!(plant.inputs.iter().all(|u| u.is_finite()), "{:?}", plant.inputs);
    let reason = report.reason.clone().unwrap();
    assert_eq!(reason.name(), "left-design-region", "{reason:?}");
    let error = &reason.error().unwrap().error;
    let Error::Run(RunError::NonFiniteInput { t_s, input: 0, value, state: 0, state_value }) = *error else {
        panic!("{error:?}")
    };
    assert_relative_eq!(t_s, 5.0 * h, epsilon = 1e-12);
    assert!(!value.is_finite(), "{error}");
    assert_relative_eq!(state_value, 1e308);
    let message = error.to_string();
    assert!(message.contains("u[0]") && message.contains("z[0] = 1e308") && message.contains("too large"), "{message}");
    // From then on the step refuses the measurement again and keeps its last finite input.
    assert!(matches!(controller.step(plant.measurement()), Err(Error::Run(RunError::NonFiniteInput { .. }))));
    assert!(controller.last_control().iter().all(|u| u.is_finite()));
    assert_eq!(controller.last_control(), &plant.inputs[4..]);
}

#[test]
fn an_iteration_whose_errors_overflow_stops_as_diverged_and_is_not_the_best() {
    let mut e = CartPoleExperiment::paper();
    e.simulation.iterations = 2;
    let mut controller = e.learning_controller(law(&e, "paper")).unwrap();
    let mut plant = Wild::new(e.simulated_plant().unwrap(), 1e160, 5);
    let report = controller.run_against(&mut plant, &mut NoObserver);
    assert!(plant.inputs.iter().all(|u| u.is_finite()));
    let reason = report.reason.clone().unwrap();
    assert_eq!(reason.name(), "diverged", "{reason:?}");
    let error = &reason.error().unwrap().error;
    assert!(
        matches!(error, Error::Run(RunError::NonFiniteMetric { iteration: 0, metric: "error_rms", value }) if value.is_infinite()),
        "{error:?}"
    );
    assert!(error.to_string().contains("error_rms = inf at iteration 0"), "{error}");
    assert_eq!(report.iterations.len(), 1);
}
