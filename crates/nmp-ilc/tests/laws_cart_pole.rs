//! The learning laws on the cart-pole: the paper preset, the +-30 % corners, and the exact model inverse.

use nalgebra::SVector;
use nmp_ilc::*;
use nmp_ilc::{InputError, RunError};

fn corner(ratios: (f64, f64, f64), coulomb_n: f64) -> CartPoleExperiment {
    let mut e = CartPoleExperiment::paper();
    e.plant.parameters = CartPoleParameters::PAPER.scaled(ratios.0, ratios.1, ratios.2);
    e.plant.disturbance_amplitude_n = 0.5;
    e.plant.disturbance_frequency_hz = 1.0;
    e.plant.viscous_friction_n_s_per_m = 0.05;
    e.plant.coulomb_friction_n = coulomb_n;
    e.plant.coulomb_smoothing_m_s = 0.0;
    e.simulation.iterations = 30;
    e
}

fn corners() -> Vec<(f64, f64, f64)> {
    let mut v = Vec::new();
    for a in [0.7, 1.3] {
        for b in [0.7, 1.3] {
            for c in [0.7, 1.3] {
                v.push((a, b, c));
            }
        }
    }
    v
}

fn law(name: &str) -> LawSpec {
    LawSpec::from_name(name).unwrap()
}

fn run(e: &CartPoleExperiment, name: &str) -> RunReport {
    e.run_with_law(&law(name), InitialFeedforward::Zero, &mut NoObserver).unwrap()
}

#[test]
fn naive_ilc_diverges_and_the_loop_reports_it() {
    let e = CartPoleExperiment::paper();
    let report = run(&e, "naive");
    // The pendulum falls: a reported stop, not a crash, with the iterations before it kept.
    let stop = report.stop.as_ref().expect("naive must not converge");
    assert!(matches!(stop.error, Error::Run(RunError::LeftDesignRegion { .. })), "{}", stop.error);
    assert!(report.iterations.len() >= 3);
    let xe: Vec<f64> = report.iterations.iter().map(|m| m.error_rms).collect();
    assert!(xe.windows(2).all(|w| w[1] > w[0]), "grows every iteration: {xe:?}");
    // With a divergence factor the loop stops on the growth itself.
    let mut e = e;
    e.simulation.divergence_factor = Some(3.0);
    let report = run(&e, "naive");
    let stop = report.stop.expect("detected");
    assert!(matches!(stop.error, Error::Run(RunError::ErrorGrowth { factor: 3.0, .. })), "{}", stop.error);
    // The same holds for any gain sign: Re G changes sign along the harmonics.
    let spec = LawSpec::Naive { gain: LearningGain::Gain(8.0) };
    let report = CartPoleExperiment::paper().run_with_law(&spec, InitialFeedforward::Zero, &mut NoObserver).unwrap();
    assert!(report.stop.is_some() || report.final_error_rms().unwrap() > report.iterations[0].error_rms);
}

#[test]
fn model_inverse_tracks_the_nominal_plant_without_learning() {
    let e = CartPoleExperiment::paper();
    let report = run(&e, "model-inverse");
    assert!(report.stop.is_none());
    for m in &report.iterations {
        assert!(m.error_rms < 1e-5, "iteration {}: {:e}", m.iteration, m.error_rms);
    }
    // No learning: the feedforward is the model inverse's.
    assert_eq!(report.final_feedforward, e.model_inverse().unwrap().feedforward());
}

#[test]
fn the_midpoint_rule_makes_the_held_inverse_second_order() {
    let xe = |h: f64, rule: HoldRule| {
        let mut e = CartPoleExperiment::paper();
        e.simulation.step_s = h;
        e.simulation.iterations = 2;
        let v = e.model_inverse().unwrap().feedforward_with(rule);
        e.learning_loop(ModelInverseLaw::new(v).unwrap()).unwrap().run(&mut NoObserver).iterations[1].error_rms
    };
    let (sample_1, sample_2) = (xe(1e-3, HoldRule::Sample), xe(2e-3, HoldRule::Sample));
    let (mid_1, mid_2) = (xe(1e-3, HoldRule::Midpoint), xe(2e-3, HoldRule::Midpoint));
    // O(h): halving h halves the error; O(h^2): it quarters it.
    assert!((sample_2 / sample_1 - 2.0).abs() < 0.1, "{sample_1:e} {sample_2:e}");
    assert!((mid_2 / mid_1 - 4.0).abs() < 0.5, "{mid_1:e} {mid_2:e}");
    assert!(mid_1 < sample_1 / 50.0, "{mid_1:e} vs {sample_1:e}");
    assert!(mid_1 < 1e-6);
}

/// eta_d solves eta' = q(y_d, eta) between every pair of grid points, including the step from the last
/// one back to the first (periodicity, eta_d(T) = eta_d(0)), and stays bounded.
#[test]
fn model_inverse_internal_trajectory_is_periodic_and_bounded() {
    let e = CartPoleExperiment::paper();
    let model = e.nominal_model().unwrap();
    let reference = e.reference().unwrap();
    let inverse = e.model_inverse().unwrap();
    let states = inverse.desired_states();
    let dt = inverse.grid_step_s();
    let f = |t: f64, eta: &SVector<f64, 4>| {
        let r = reference.sample(t);
        let mut x = *eta;
        x[0] = model.desired_output(r.position, r.velocity);
        let mut d = model.vector_field(&x, 0.0);
        d[0] = 0.0;
        d
    };
    let scale = states.iter().fold(0.0f64, |m, x| m.max(x[1].abs()).max(x[2].abs()).max(x[3].abs()));
    let mut worst = 0.0f64;
    for j in 0..states.len() {
        let sub = 8;
        let mut eta = states[j];
        for s in 0..sub {
            eta = rk4_step(f, (j as f64 + s as f64 / sub as f64) * dt, &eta, dt / sub as f64);
        }
        let next = &states[(j + 1) % states.len()];
        for i in 1..4 {
            worst = worst.max((eta[i] - next[i]).abs());
        }
    }
    // Spectral solution of a forcing whose third derivative jumps (the S-curve jerk): ~5e-10 relative.
    assert!(worst < 1e-8 * scale, "ODE residual {worst:e} (scale {scale:e})");
    // Bounded: the unstable mode eta_1 is the periodic solution, not the runaway one (e^{q1 T} = 4e4).
    let eta1_max = states.iter().fold(0.0f64, |m, x| m.max(x[1].abs()));
    assert!(eta1_max < 0.5, "{eta1_max}");
    assert!(inverse.residual() <= 1e-12 && inverse.iterations() < 20);
    // And y_d on the grid is the desired output.
    let r = reference.sample(0.3);
    let j = (0.3 / dt).round() as usize;
    assert!((states[j][0] - model.desired_output(r.position, r.velocity)).abs() < 1e-12);
}

#[test]
fn harmonic_laws_reach_1e_6_within_10_iterations_on_the_paper_preset() {
    let mut e = CartPoleExperiment::paper();
    e.simulation.iterations = 10;
    for name in ["harmonic-inverse", "harmonic-newton"] {
        let report = run(&e, name);
        let k = report.iterations.iter().find(|m| m.error_rms <= 1e-6).map(|m| m.iteration);
        assert!(k.is_some_and(|k| k <= 3), "{name}: {:?}", report.iterations);
        assert!(report.final_error_rms().unwrap() <= 1e-6, "{name}");
    }
    // The paper's law after the same 10 iterations, for scale.
    assert!(run(&e, "paper").final_error_rms().unwrap() > 1e-4);
}

#[test]
fn harmonic_newton_converges_at_1_3_where_the_paper_law_makes_the_pendulum_fall() {
    let e = corner((1.3, 1.3, 1.3), 0.0);
    let paper = run(&e, "paper");
    let stop = paper.stop.expect("the paper's law falls at this corner");
    assert!(matches!(stop.error, Error::Run(RunError::LeftDesignRegion { .. })), "{}", stop.error);
    let newton = run(&e, "harmonic-newton");
    assert!(newton.stop.is_none(), "{:?}", newton.stop);
    assert!(newton.first_iteration_below(1e-5).is_some_and(|k| k < 30), "{:?}", newton.iterations);
    assert!(newton.final_error_rms().unwrap() < 1e-6);
}

#[test]
fn harmonic_newton_converges_at_every_corner_with_disturbance_and_viscous_friction() {
    for c in corners() {
        let e = corner(c, 0.0);
        for init in InitialFeedforward::ALL {
            let r = e.run_with_law(&law("harmonic-newton"), init.clone(), &mut NoObserver).unwrap();
            assert!(r.stop.is_none(), "{c:?} {init:?}: {:?}", r.stop);
            let k = r.first_iteration_below(1e-5);
            assert!(k.is_some_and(|k| k < 30), "{c:?} {init:?}: {:?}", r.iterations);
        }
    }
}

/// With exact Coulomb friction the premise of every law here, one steady state per feedforward (Theorem 1),
/// fails: the same v settles to different periodic responses depending on the history (the cart sticks
/// at different places during the holds). Without the Coulomb term it is unique.
#[test]
fn exact_coulomb_friction_makes_the_steady_state_depend_on_the_history() {
    // Learns for `learn` iterations, then applies v^2 again and again.
    struct Replay {
        law: Box<dyn LearningLaw + Send>,
        learn: usize,
        saved: Vec<f64>,
    }
    impl LearningLaw for Replay {
        fn name(&self) -> &'static str {
            "replay"
        }
        fn initialize(&mut self, c: &LearningContext, v: &mut [f64]) -> Result<()> {
            self.law.initialize(c, v)
        }
        fn update(&mut self, c: &LearningContext, d: &IterationData<'_>, v: &mut [f64]) -> Result<()> {
            if d.iteration == 2 {
                self.saved = d.feedforward.to_vec();
            }
            if d.iteration + 1 < self.learn {
                self.law.update(c, d, v)
            } else {
                v.copy_from_slice(&self.saved);
                Ok(())
            }
        }
    }
    let spread = |coulomb_n: f64| {
        let mut e = corner((0.7, 0.7, 0.7), coulomb_n);
        e.simulation.iterations = 8;
        let spec = law("harmonic-newton");
        let settled: Vec<f64> = [3, 4, 6]
            .into_iter()
            .map(|learn| {
                let law = Replay { law: e.build_law(&spec, InitialFeedforward::Zero).unwrap(), learn, saved: vec![] };
                e.learning_loop(law).unwrap().run(&mut NoObserver).final_error_rms().unwrap()
            })
            .collect();
        let (lo, hi) = settled.iter().fold((f64::INFINITY, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
        hi / lo - 1.0
    };
    println!(
        "steady-state spread under one v: without Coulomb {:.2e}, with F_c = 0.5 N {:.2e}",
        spread(0.0),
        spread(0.5)
    );
    assert!(spread(0.0) < 1e-6, "{}", spread(0.0));
    assert!(spread(0.5) > 0.1, "{}", spread(0.5));
}

/// Nothing converges under stick-slip, but the new laws' safeguards keep harmonic-newton bounded and
/// standing at every corner (the paper's law falls at two of them).
#[test]
fn harmonic_newton_stays_bounded_under_exact_coulomb_friction() {
    for c in corners() {
        let r = run(&corner(c, 0.5), "harmonic-newton");
        assert!(r.stop.is_none(), "{c:?}: {:?}", r.stop);
        assert!(r.iterations.iter().skip(5).all(|m| m.error_rms < 1e-2), "{c:?}: {:?}", r.iterations);
    }
}

#[test]
fn law_construction_validates_and_names_the_keys() {
    let e = CartPoleExperiment::paper();
    let bad = [
        (LawSpec::Naive { gain: LearningGain::Gain(0.0) }, "learning_gain"),
        (LawSpec::Paper { gain: LearningGain::Gain(f64::NAN) }, "learning_gain"),
        (
            LawSpec::HarmonicInverse {
                settings: HarmonicInverseSettings { gamma: 0.0, max_harmonic: 10 },
                nominal_map: NominalMapKind::Continuous,
            },
            "gamma",
        ),
        (
            LawSpec::HarmonicInverse {
                settings: HarmonicInverseSettings { gamma: 1.0, max_harmonic: 1000 },
                nominal_map: NominalMapKind::Sampled,
            },
            "max_harmonic",
        ),
        (
            LawSpec::HarmonicNewton {
                settings: HarmonicNewtonSettings { max_harmonic: 0, ..HarmonicNewtonSettings::default() },
                nominal_map: NominalMapKind::Continuous,
            },
            "max_harmonic",
        ),
        (
            LawSpec::HarmonicNewton {
                settings: HarmonicNewtonSettings { regularization: -1.0, ..HarmonicNewtonSettings::default() },
                nominal_map: NominalMapKind::Continuous,
            },
            "regularization",
        ),
        (
            LawSpec::HarmonicNewton {
                settings: HarmonicNewtonSettings { forgetting: 0.0, ..HarmonicNewtonSettings::default() },
                nominal_map: NominalMapKind::Continuous,
            },
            "forgetting",
        ),
    ];
    for (spec, key) in bad {
        for init in InitialFeedforward::ALL {
            let err = e.build_law(&spec, init.clone()).err().unwrap_or_else(|| panic!("{spec:?} accepted"));
            assert!(
                matches!(err, Error::Input(InputError::InvalidParameter { name, .. }) if name == key),
                "{key}: {err}"
            );
            assert!(e.run_with_law(&spec, init, &mut NoObserver).is_err());
        }
        assert!(spec.keys().contains(&key), "{key} is not a key of {}", spec.name());
    }
    for name in LawSpec::ALL_NAMES {
        let spec = law(name);
        assert_eq!(spec.name(), name);
        for init in InitialFeedforward::ALL {
            assert_eq!(e.build_law(&spec, init).unwrap().name(), name);
        }
    }
    assert_eq!(LawSpec::from_name("fastest"), None);
    assert_eq!(LawSpec::keys_of("fastest"), None);
    assert_eq!(InitialFeedforward::from_name("model-inverse"), Some(InitialFeedforward::ModelInverse));
    assert_eq!(NominalMapKind::from_name("sampled"), Some(NominalMapKind::Sampled));
    assert_eq!(LawSpec::default(), LawSpec::Paper { gain: LearningGain::Gain(-8.0) });
}

#[test]
fn laws_and_experiments_run_in_parallel() {
    fn send_sync_clone<T: Send + Sync + Clone>() {}
    send_sync_clone::<CartPoleExperiment>();
    send_sync_clone::<LawSpec>();
    send_sync_clone::<HarmonicNewtonLaw>();
    send_sync_clone::<HarmonicInverseLaw>();
    send_sync_clone::<ModelInverse<4>>();
    let mut e = CartPoleExperiment::paper();
    e.simulation.iterations = 3;
    let e = &e;
    let results: Vec<(String, f64)> = std::thread::scope(|s| {
        let handles: Vec<_> = LawSpec::ALL_NAMES
            .iter()
            .map(|name| s.spawn(move || (name.to_string(), run(e, name).iterations[0].error_rms)))
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(results.len(), LawSpec::ALL_NAMES.len());
    // A built law is a Send box that can move into another thread.
    let law = e.build_law(&law("harmonic-newton"), InitialFeedforward::ModelInverse).unwrap();
    let e = *e;
    let report = std::thread::spawn(move || e.learning_loop(law).unwrap().run(&mut NoObserver)).join().unwrap();
    assert!(report.iterations[0].error_rms < 1e-5, "starts from the model inverse");
}

// ---- The standard laws on the paper preset. ----

#[test]
fn norm_optimal_on_the_paper_preset_is_below_1e_6_within_3_iterations() {
    let mut e = CartPoleExperiment::paper();
    e.simulation.iterations = 4;
    let report = run(&e, "norm-optimal");
    assert!(report.stop.is_none(), "{:?}", report.stop);
    let xe: Vec<f64> = report.iterations.iter().map(|m| m.error_rms).collect();
    // Linear theory (continuous G): 7.3e-5 m at iteration 1, 1.1e-7 m at 2; the nonlinear plant and the hold
    // leave 9.0e-5 and 4.7e-7.
    assert!(xe[1] < 1.5e-4, "{xe:?}");
    let first = report.first_iteration_below(1e-6).expect("below 1e-6 m");
    assert!(first <= 3, "{xe:?}");
    // Periods: n_k + 1 = 3 per iteration, no probes.
    assert_eq!(report.periods, vec![3, 6, 9, 12]);
    assert_eq!(report.periods_to(1e-6), Some(3 * (first + 1)));
}

#[test]
fn q_filtered_defaults_come_from_the_nominal_map_and_leave_the_textbook_floor() {
    let e = CartPoleExperiment::paper();
    let g = e.nominal_plant(NominalMapKind::Continuous).unwrap();
    // G(0) = -b0 / rho: the one real unstable zero flips the sign of b0 / rho.
    let d = e.design().unwrap();
    let g0 = g.scalar_at(0.0).unwrap();
    assert!((g0.re + d.b0() / d.rho()).abs() < 1e-12 && g0.im.abs() < 1e-15, "{g0}");
    let cutoff = g.first_sign_change_hz(2.0, 500.0).unwrap().expect("a sign change");
    assert!((cutoff - 0.59).abs() < 0.01, "{cutoff}");
    let report = run(&e, "q-filtered");
    assert!(report.stop.is_none(), "{:?}", report.stop);
    let best = report.best().unwrap().error_rms;
    assert!(best > 5e-3 && best < 3e-2, "a floor near 1e-2 m: {best}");
}

#[test]
fn gradient_and_model_free_converge_on_the_paper_preset_and_probes_count_as_periods() {
    let mut e = CartPoleExperiment::paper();
    e.simulation.iterations = 14;
    let gradient = run(&e, "gradient");
    let model_free = run(&e, "model-free");
    for r in [&gradient, &model_free] {
        assert!(r.stop.is_none(), "{:?}", r.stop);
        assert!(r.final_error_rms().unwrap() < 1e-4, "{:?}", r.iterations.last());
    }
    // gradient: 3 periods an iteration; model-free: 3 more for the adjoint probe, 3 more once (line search).
    assert_eq!(gradient.periods[13], 42);
    assert_eq!(model_free.periods[0], 3);
    assert_eq!(model_free.periods[1], 3 + 6 + 3);
    assert_eq!(model_free.periods[13], 3 + 6 + 3 + 12 * 6);
}
