//! Rig effects on the learning: an input delay against delay-aware and delay-blind nominal maps, and the
//! anti-windup projection under an input limit.

use nmp_ilc::DesignError;
use nmp_ilc::rig::{RigEffects, RigPlant};
use nmp_ilc::{
    CartPoleExperiment, InitialFeedforward, LawSpec, LearningController, NoObserver, RunReport, SampledPlant,
};

/// `spec` on the paper preset with the input `delay` samples late; the law's maps delayed by `assumed`.
fn run_delayed(spec: &LawSpec, delay: usize, assumed: usize, iterations: usize) -> RunReport {
    let mut e = CartPoleExperiment::paper();
    e.simulation.iterations = iterations;
    e.check_delay(delay).unwrap();
    let law = e.build_law_delayed(spec, InitialFeedforward::Zero, assumed).unwrap();
    let design = e.design().unwrap();
    let mut controller = LearningController::new(
        e.sampled_controller().unwrap(),
        law,
        design.inversion(),
        (design.b0(), design.rho()),
        e.loop_settings(),
    )
    .unwrap();
    let effects = RigEffects { delay_samples: delay, ..RigEffects::default() };
    let mut plant = RigPlant::new(e.simulated_plant().unwrap(), effects, &[], e.simulation.step_s, &[0.0]).unwrap();
    controller.run_against(&mut plant, &mut NoObserver)
}

fn errors(r: &RunReport) -> Vec<f64> {
    r.iterations.iter().map(|m| m.error_rms).collect()
}

#[test]
fn a_delay_blind_harmonic_law_stops_contracting_where_the_delay_aware_one_converges() {
    // harmonic-inverse, gamma = 1, harmonics up to 200 (100 Hz) of T = 2 s at h = 1 ms, the input 4 samples
    // late: at harmonic k the blind law's error factor is |1 - e^{-j w_k d h}| = 2 |sin(w_k d h / 2)|,
    // above 1 for w_k d h > pi / 3, i.e. above harmonic 42.
    let spec = LawSpec::from_name("harmonic-inverse").unwrap();
    let (d, n) = (4, 12);
    let aware = errors(&run_delayed(&spec, d, d, n));
    let blind = errors(&run_delayed(&spec, d, 0, n));
    println!("aware {aware:?}\nblind {blind:?}");
    let (a, b) = (aware[aware.len() - 1], blind[blind.len() - 1]);
    assert!(aware.len() == n && a < 1e-3 * aware[0], "the delay-aware law converges: {aware:?}");
    assert!(b > 10.0 * a, "the delay-blind law stalls or diverges: {blind:?} vs {aware:?}");
}

#[test]
fn an_unstable_delayed_loop_is_refused() {
    let e = CartPoleExperiment::paper();
    assert!(e.check_delay(1).unwrap() < 1.0);
    let err = e.check_delay(100).unwrap_err();
    assert!(
        matches!(err, nmp_ilc::Error::Design(DesignError::DelayedLoopUnstable { delay_samples: 100, .. })),
        "{err}"
    );
    assert!(err.to_string().contains("delay_samples"), "{err}");
}

#[test]
fn the_input_limit_keeps_the_demanded_input_feasible_after_the_projection() {
    // The paper preset needs about 6 N; a 4.5 N limit saturates. With the projection the demanded input
    // of the next period stays within the limit where the feedback repeats, so the fraction of saturated
    // samples stays small; without it the feedforward winds up.
    let run = |anti_windup: bool| {
        let mut e = CartPoleExperiment::paper();
        e.simulation.iterations = 12;
        let spec = LawSpec::from_name("paper").unwrap();
        let law = e.build_law(&spec, InitialFeedforward::Zero).unwrap();
        let design = e.design().unwrap();
        let controller = LearningController::new(
            e.sampled_controller().unwrap(),
            law,
            design.inversion(),
            (design.b0(), design.rho()),
            e.loop_settings(),
        )
        .unwrap();
        let mut controller = controller.with_input_limit(4.5).unwrap();
        if !anti_windup {
            controller.set_input_limit(None).unwrap();
        }
        let mut plant = e.simulated_plant().unwrap();
        assert_eq!(plant.state_dim(), 4);
        let report = controller.run_against(&mut plant, &mut NoObserver);
        let v_max = report.final_feedforward.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        (report, v_max)
    };
    let (with, v_with) = run(true);
    let (without, v_without) = run(false);
    let sat = |r: &RunReport| r.iterations.iter().map(|m| m.saturated_fraction).collect::<Vec<_>>();
    println!("with {:?} v_max {v_with}\nwithout {:?} v_max {v_without}", sat(&with), sat(&without));
    assert!(with.iterations.iter().all(|m| m.input_max <= 4.5 + 1e-12));
    assert!(sat(&with).iter().any(|&f| f > 0.0), "the limit is reached");
    let last = |r: &RunReport| r.iterations.last().unwrap().saturated_fraction;
    assert!(last(&with) < last(&without), "{} vs {}", last(&with), last(&without));
    // With the projection the demanded input is back within the limit (measured: 0 of 2000 samples
    // saturated at the last iteration, against 6 % without).
    assert!(last(&with) <= 0.005, "{}", last(&with));
    assert!(v_with.is_finite() && v_without.is_finite());
}
