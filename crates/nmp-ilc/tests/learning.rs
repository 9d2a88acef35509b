//! The learning loop of Algorithm 1 on the simulated cart-pole: the paper's run converges monotonically,
//! wrong designs (the sign of k_l, p1 instead of p1_bar in the inversion) diverge and are reported, runs
//! are deterministic, and the sampled-data simulation is converged in its step.

use approx::assert_relative_eq;
use nalgebra::Vector4;
use nmp_ilc::RunError;
use nmp_ilc::{
    CartPoleExperiment, Error, LearningLoop, NoObserver, NormalForm, PaperLaw, PeriodRecord, PeriodicStableInversion,
    Plant, RepetitiveProcess, RunReport, rk4_step,
};

fn run(experiment: &CartPoleExperiment) -> RunReport {
    experiment.run(&mut NoObserver).expect("valid experiment")
}

fn assert_reported_divergence(report: &RunReport, what: &str) {
    let stop = report.stop.as_ref().unwrap_or_else(|| panic!("{what}: no stop reported: {:?}", report.iterations));
    assert!(
        matches!(
            stop.error,
            Error::Run(RunError::LeftDesignRegion { .. })
                | Error::Run(RunError::NonFiniteState { .. })
                | Error::Run(RunError::ErrorGrowth { .. })
        ),
        "{what}: unexpected stop {stop:?}"
    );
    assert!(report.diverged());
    assert!(!report.iterations.is_empty(), "{what}: the iterations before the stop must be kept");
    // The stop happened during the iteration after the last completed one (or during it, for ErrorGrowth,
    // which is detected after the metrics are recorded).
    let last = report.iterations.last().unwrap().iteration;
    assert!(stop.iteration == last + 1 || stop.iteration == last, "{what}: stop {stop:?} after iteration {last}");
    for (k, m) in report.iterations.iter().enumerate() {
        assert_eq!(m.iteration, k);
    }
}

/// The paper's nominal run: ||x_e||_T falls strictly at every iteration and is below 0.2 mm at k = 29.
#[test]
fn paper_preset_converges_monotonically() {
    let report = run(&CartPoleExperiment::paper());
    assert!(report.stop.is_none(), "stop: {:?}", report.stop);
    assert_eq!(report.iterations.len(), 30);
    let xe: Vec<f64> = report.iterations.iter().map(|m| m.error_rms).collect();
    println!("paper preset: ||x_e||_T k=0: {:.4e}, k=29: {:.4e} m", xe[0], xe[29]);
    for k in 1..xe.len() {
        assert!(xe[k] < xe[k - 1], "||x_e||_T rose at iteration {k}: {:e} -> {:e}", xe[k - 1], xe[k]);
    }
    assert!(xe[29] < 2e-4, "final ||x_e||_T = {:e} m", xe[29]);
    // Iteration 0 applies v = 0: the cart rests at the origin while the reference (0.1 m rectangular wave
    // of duty 1/2 with S-curve transitions) moves, so ||x_e||_T is the RMS of the reference.
    assert_relative_eq!(xe[0], 0.0670, max_relative = 0.01);
    assert_eq!(report.final_feedforward.len(), 2000);
    assert!(report.iterations[29].excursion_max < 0.2);
}

/// k_l = +8 (the wrong sign): the feedforward grows until the pendulum leaves the design region; the
/// stop is reported with the iterations before it.
#[test]
fn wrong_sign_of_the_learning_gain_diverges_and_is_reported() {
    let mut experiment = CartPoleExperiment::paper();
    experiment.controller.learning_gain = 8.0;
    experiment.simulation.iterations = 60;
    let report = run(&experiment);
    println!("k_l = +8: {} iterations, stop {:?}", report.iterations.len(), report.stop);
    assert_reported_divergence(&report, "k_l = +8");
    assert!(report.iterations.len() < 60);
    // It got worse, not better, before stopping.
    let first = report.iterations[0].error_rms;
    assert!(report.iterations.iter().skip(1).all(|m| m.error_rms > first) || report.iterations.len() == 1);
}

/// The same with a divergence factor: the growth is caught as ErrorGrowth before the plant falls.
#[test]
fn wrong_sign_is_caught_by_the_divergence_factor() {
    let mut experiment = CartPoleExperiment::paper();
    experiment.controller.learning_gain = 8.0;
    experiment.simulation.iterations = 60;
    experiment.simulation.divergence_factor = Some(3.0);
    let report = run(&experiment);
    println!("k_l = +8 with factor 3: {} iterations, stop {:?}", report.iterations.len(), report.stop);
    assert_reported_divergence(&report, "k_l = +8, factor 3");
    let stop = report.stop.unwrap();
    match stop.error {
        Error::Run(RunError::ErrorGrowth { iteration, error_m, best_m, factor, .. }) => {
            assert_eq!(iteration, stop.iteration);
            assert!(error_m > factor * best_m);
            assert_relative_eq!(error_m, report.iterations.last().unwrap().error_rms, max_relative = 1e-15);
        }
        ref e => panic!("expected ErrorGrowth, got {e:?}"),
    }
}

/// p1 in place of p1_bar in the inversion (the printed (21)): the learning map is no longer b0/(s + rho)
/// (its DC gain is ~2 instead of b0/rho ~ 0.07) and k_l = -8 overshoots: the run diverges and stops.
#[test]
fn inversion_with_p1_instead_of_p1_bar_diverges() {
    let experiment = CartPoleExperiment::paper();
    let design = experiment.design().unwrap();
    let p1 = experiment.nominal_model().unwrap().linearization().p1();
    assert!((p1 - design.p1_bar()).abs() > 0.5 * design.p1_bar().abs());
    let mut settings = experiment.loop_settings();
    settings.iterations = 60;
    let inversion = PeriodicStableInversion::new(design.q1(), p1, design.s1_bar()).unwrap();
    let mut ilc = LearningLoop::new(
        experiment.simulation().unwrap(),
        inversion,
        PaperLaw::new(-8.0).unwrap(),
        (design.b0(), design.rho()),
        settings,
    )
    .unwrap();
    let report = ilc.run(&mut NoObserver);
    let xe: Vec<f64> = report.iterations.iter().map(|m| m.error_rms).collect();
    println!(
        "p1 instead of p1_bar: ||x_e||_T {:?}, stop {:?}",
        xe.iter().map(|v| format!("{v:.3e}")).collect::<Vec<_>>(),
        report.stop
    );
    assert_reported_divergence(&report, "p1 instead of p1_bar");
    // The correct run is at 1e-4 m by now; this one never got below its start.
    assert!(xe.iter().skip(1).all(|&v| v > xe[0]) || xe.len() == 1, "{xe:?}");
}

/// Two runs of the same experiment are bit-identical.
#[test]
fn runs_are_deterministic() {
    let mut experiment = CartPoleExperiment::paper();
    experiment.simulation.iterations = 3;
    let (a, b) = (run(&experiment), run(&experiment));
    assert_eq!(a.iterations.len(), 3);
    for (x, y) in a.iterations.iter().zip(&b.iterations) {
        let bits = |m: &nmp_ilc::IterationMetrics| {
            [
                m.error_rms,
                m.redefined_error_rms,
                m.error_max,
                m.excursion_max,
                m.input_max,
                m.feedforward_rms,
                m.psi_rms,
            ]
            .map(f64::to_bits)
        };
        assert_eq!(bits(x), bits(y));
    }
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.final_feedforward), bits(&b.final_feedforward));
}

/// The whole loop at h = 1 ms against h = 0.125 ms (T still a whole number of steps), three iterations.
///
/// This is not an integration-error test (that is the next one): the sample period is also the
/// controller's, so the runs are different sampled-data controllers (the zero-order hold delays the
/// feedback by about h/2, and each feedforward is learned from differently sampled errors). Their
/// difference is O(h), first order. Measured, relative to the 0.125 ms run: 1e-11 at iteration 0 (v = 0:
/// the plant rests at the origin and ||x_e||_T is the RMS of the reference samples), 2.7e-5 at iteration
/// 1, 2.6e-4 at iteration 2 (it peaks near 1e-3 around iterations 3-10, then falls as both runs converge).
/// Bound: 1e-3 (a margin of ~4x at iteration 2). And the difference is first order in h: with
/// x(h) = x0 + C h, (x(1 ms) - x(h/8)) / (x(0.5 ms) - x(h/8)) = (7/8) / (3/8) = 2.33.
#[test]
fn closed_loop_is_converged_in_the_sample_period() {
    let with_step = |step_s: f64| {
        let mut e = CartPoleExperiment::paper();
        e.simulation.iterations = 3;
        e.simulation.step_s = step_s;
        let report = run(&e);
        assert!(report.stop.is_none());
        assert_eq!(report.iterations.len(), 3);
        report.iterations.iter().map(|m| m.error_rms).collect::<Vec<f64>>()
    };
    let (coarse, half, fine) = (with_step(1e-3), with_step(0.5e-3), with_step(0.125e-3));
    for k in 0..3 {
        let rel = (coarse[k] - fine[k]).abs() / fine[k];
        println!(
            "iteration {k}: ||x_e||_T h=1ms {:.6e}, h=0.5ms {:.6e}, h=0.125ms {:.6e}, rel diff 1 ms vs 0.125 ms {rel:.2e}",
            coarse[k], half[k], fine[k]
        );
        assert_relative_eq!(coarse[k], fine[k], max_relative = 1e-3);
    }
    let ratio = (coarse[2] - fine[2]) / (half[2] - fine[2]);
    println!("first-order check at iteration 2: ratio {ratio:.3} (7/3 = 2.333 for O(h))");
    assert!((1.9..2.8).contains(&ratio), "not first order in h: ratio {ratio}");
}

/// Isolates the integration error: one period of the plant under a fixed input sequence held over 1 ms
/// samples (the control the closed loop applied in its first period under v = 2 sin(2 pi t / T)), with RK4 at h = 1 ms and
/// with 16 RK4 substeps per sample. The input is the same, so the difference is RK4's error alone.
#[test]
fn rk4_with_held_input_is_converged_at_one_millisecond() {
    let experiment = CartPoleExperiment::paper();
    let mut sim = experiment.simulation().unwrap();
    let plant = *sim.plant();
    let n = sim.samples_per_period();
    let h = sim.step_s();
    // A first period with a non-zero feedforward, so the input is rich: v = 2 sin(2 pi t / T).
    let v: Vec<f64> = (0..n).map(|i| 2.0 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).sin()).collect();
    let mut record = PeriodRecord::default();
    sim.run_period(&v, &mut record).unwrap();
    let z_end = Vector4::from_column_slice(sim.state());
    let u = record.control.clone();
    let z0 = Vector4::from_column_slice(record.state(0));

    let replay = |substeps: usize| {
        let hs = h / substeps as f64;
        let mut z = z0;
        let mut states = Vec::with_capacity(n + 1);
        states.push(z);
        for (i, &ui) in u.iter().enumerate() {
            for s in 0..substeps {
                let t = i as f64 * h + s as f64 * hs;
                z = rk4_step(|t, z| plant.derivative(t, z, ui), t, &z, hs);
            }
            states.push(z);
        }
        states
    };
    let coarse = replay(1);
    let halved = replay(2);
    let fine = replay(16);
    // The replay at h reproduces the closed loop's own states (same input, same integrator).
    for (i, zc) in coarse.iter().take(n).enumerate() {
        let zi = Vector4::from_column_slice(record.state(i));
        assert_relative_eq!(*zc, zi, epsilon = 1e-12);
    }
    assert_relative_eq!(coarse[n], z_end, epsilon = 1e-12);
    // Local error: one 1 ms RK4 step from the accurate state, against 16 substeps over the same sample.
    let hs = h / 16.0;
    let mut local: f64 = 0.0;
    for (i, &ui) in u.iter().enumerate() {
        let f = |t: f64, z: &Vector4<f64>| plant.derivative(t, z, ui);
        let t = i as f64 * h;
        let one = rk4_step(f, t, &fine[i], h);
        let mut many = fine[i];
        for s in 0..16 {
            many = rk4_step(f, t + s as f64 * hs, &many, hs);
        }
        local = local.max((one - many).amax());
    }
    let global = |a: &[Vector4<f64>]| a.iter().zip(&fine).map(|(a, b)| (a - b).amax()).fold(0.0, f64::max);
    let (worst, worst_halved) = (global(&coarse), global(&halved));
    let size = fine.iter().map(|z| z.amax()).fold(0.0, f64::max);
    println!(
        "held input, RK4 vs 16 substeps: local (one sample) {local:.3e}; over the period h = 1 ms {worst:.3e}, \
         h/2 {worst_halved:.3e} (ratio {:.1}); state size {size:.3}",
        worst / worst_halved
    );
    // Per sample the 1 ms step is accurate to ~1e-12.
    assert!(local < 1e-10, "local RK4 error at h = 1 ms: {local:e}");
    // Over the period the plant runs open loop under the recorded input, and its unstable mode
    // (sqrt((m_c + m_p) g / (m_c l)) = 5.37 1/s) amplifies early local errors by up to e^{5.37 T} ~ 5e4:
    // the global difference is ~1e-7, not 1e-9. It is the integration error: it falls 2^4 = 16x when h halves.
    assert!(worst < 1e-6, "global RK4 error at h = 1 ms: {worst:e}");
    assert!((12.0..20.0).contains(&(worst / worst_halved)), "RK4 order: ratio {}", worst / worst_halved);
    // The input is not trivial: theta moves, the cart moves.
    assert!(size > 0.05, "{size}");
}

/// What a period record means: sample i holds the state before the step at t = start + i h, the control
/// u = K xTz(z) + v applied over that step, e_y = y - y_d and x_e = x_c - x_cd at that instant; the plant
/// runs on without reset, time continuing (checked with a disturbance whose period is not T).
#[test]
fn period_records_continue_in_time_without_reset() {
    let mut experiment = CartPoleExperiment::paper();
    experiment.plant.disturbance_amplitude_n = 0.5;
    experiment.plant.disturbance_frequency_hz = 0.3;
    let mut sim = experiment.simulation().unwrap();
    let plant = *sim.plant();
    let model = *sim.controller().model().normal_form();
    let gain = *experiment.design().unwrap().gain();
    let mut controller = sim.controller().clone();
    let reference = experiment.reference().unwrap();
    let (n, h) = (sim.samples_per_period(), sim.step_s());
    let period = n as f64 * h;
    let v: Vec<f64> = (0..n).map(|i| 0.3 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos()).collect();
    let mut record = PeriodRecord::default();
    sim.run_period(&v, &mut record).unwrap();
    let mut z = Vector4::from_column_slice(sim.state());
    sim.run_period(&v, &mut record).unwrap();
    assert_eq!(record.len(), n);
    assert_relative_eq!(record.start_time_s, period, max_relative = 1e-12);
    #[allow(clippy::needless_range_loop)] // i indexes the record, the reference time and v alike
    for i in 0..n {
        let zi = Vector4::from_column_slice(record.state(i));
        assert_relative_eq!(zi, z, epsilon = 1e-12);
        let t = period + i as f64 * h;
        assert_relative_eq!(record.time_s(i), t, max_relative = 1e-12);
        let r = reference.sample(t);
        let mut u = [0.0];
        controller.control(z.as_slice(), &[v[i]], &mut u);
        let u = u[0];
        assert_relative_eq!(u, gain.dot(&model.to_normal(&z)) + v[i], epsilon = 1e-12);
        assert_relative_eq!(record.control[i], u, epsilon = 1e-12);
        assert_relative_eq!(record.feedforward[i], v[i], epsilon = 0.0);
        assert_relative_eq!(
            record.output_error[i],
            model.output(&z) - (model.c0() * r.position + r.velocity),
            epsilon = 1e-12
        );
        assert_relative_eq!(record.tracking_error[i], z[0] - r.position, epsilon = 1e-12);
        // The excursion is the magnitude that bounds the design region, |theta| for the cart-pole.
        assert_relative_eq!(record.excursion[i], z[2].abs(), epsilon = 1e-12);
        z = rk4_step(|t, z| plant.derivative(t, z, u), t, &z, h);
    }
    assert_relative_eq!(Vector4::from_column_slice(sim.state()), z, epsilon = 1e-12);
}
