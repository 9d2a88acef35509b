//! The general path (any plant from its equations) against the cart-pole oracle of the paper.

use approx::assert_relative_eq;
use nmp_ilc::*;
use num_complex::Complex64;

fn cart_pole_spec(disturbance: bool) -> EquationsSpec {
    let d = disturbance.then(|| vec!["0.5*sin(2*pi*t) - 0.05*x_dot".to_string(), "0".to_string()]);
    EquationsSpec { disturbance: d, ..EquationsSpec::cart_pole(&CartPoleParameters::PAPER) }
}

fn general<P: SmoothPlant, M: SmoothPlant>(plant: P, model: M, initial_state: Vec<f64>) -> GeneralExperiment<P, M> {
    GeneralExperiment::paper_with(plant, model, initial_state)
}

fn equations_cart_pole() -> GeneralExperiment<EquationsPlant, EquationsPlant> {
    let spec = cart_pole_spec(false);
    general(
        EquationsPlant::new(&spec, "plant", true).unwrap(),
        EquationsPlant::new(&spec, "model", false).unwrap(),
        // [x, theta, x_dot, theta_dot]
        vec![0.13, -0.1, -0.13, 0.2],
    )
}

#[test]
fn equations_cart_pole_tracks_the_paper_within_one_percent_at_every_iteration() {
    let paper = CartPoleExperiment::paper().run(&mut NoObserver).unwrap();
    let ours =
        equations_cart_pole().run_with_law(&LawSpec::default(), InitialFeedforward::Zero, &mut NoObserver).unwrap();
    assert!(ours.stop.is_none(), "{:?}", ours.stop);
    assert_eq!(ours.iterations.len(), paper.iterations.len());
    for (a, b) in ours.iterations.iter().zip(&paper.iterations) {
        let rel = (a.error_rms - b.error_rms).abs() / b.error_rms;
        assert!(
            rel < 0.01,
            "iteration {}: {} vs paper {} ({:.3} %)",
            a.iteration,
            a.error_rms,
            b.error_rms,
            100.0 * rel
        );
    }
    // The paper law falls by far more than 100x here, as in the paper.
    assert!(ours.iterations[29].error_rms < 2e-4);
}

#[test]
fn the_rust_plant_and_the_equations_plant_give_the_same_run() {
    let sigma = CartPoleParameters::PAPER;
    let rust = general(sigma, sigma, vec![0.13, -0.13, -0.1, 0.2]);
    let mut settings = rust.simulation;
    settings.iterations = 4;
    let rust = GeneralExperiment { simulation: settings, ..rust };
    let eq = GeneralExperiment { simulation: settings, ..equations_cart_pole() };
    let a = rust.run_with_law(&LawSpec::default(), InitialFeedforward::Zero, &mut NoObserver).unwrap();
    let b = eq.run_with_law(&LawSpec::default(), InitialFeedforward::Zero, &mut NoObserver).unwrap();
    for (x, y) in a.iterations.iter().zip(&b.iterations) {
        assert_relative_eq!(x.error_rms, y.error_rms, max_relative = 1e-9);
        assert_relative_eq!(x.redefined_error_rms, y.redefined_error_rms, max_relative = 1e-9);
    }
}

#[test]
fn general_gain_is_the_papers_k_composed_with_the_linear_part_of_xtz() {
    let sigma = CartPoleParameters::PAPER;
    let controller = GeneralController::new(sigma, vec![0.0; 4], 0.0, &[Complex64::new(-10.0, 0.0)], 10.0).unwrap();
    let nf = CartPoleNormalForm::new(sigma, 10.0).unwrap();
    let k_x = StateFeedback::new(&nf.linearization(), 10.0).unwrap();
    // Jacobian of xTz at 0 by central differences (xTz is smooth; h = 1e-6 gives ~1e-10 relative).
    let h = 1e-6;
    for j in 0..4 {
        let mut e = nalgebra::Vector4::zeros();
        e[j] = h;
        let column = (nf.to_normal(&e) - nf.to_normal(&-e)) / (2.0 * h);
        let want = k_x.gain().dot(&column);
        assert_relative_eq!(controller.gain()[j], want, max_relative = 1e-8);
    }
    let rounded = [137.8, 79.765, 226.975, 42.900];
    for (k, r) in controller.gain().iter().zip(rounded) {
        assert_relative_eq!(*k, r, max_relative = 1e-3);
    }
}

#[test]
fn model_inverse_and_harmonic_laws_work_on_a_general_plant() {
    let mut e = equations_cart_pole();
    e.simulation.iterations = 3;
    let sampled = NominalMapKind::Sampled;
    let newton = LawSpec::HarmonicNewton { settings: HarmonicNewtonSettings::default(), nominal_map: sampled };
    let report = e.run_with_law(&newton, InitialFeedforward::Zero, &mut NoObserver).unwrap();
    assert!(report.stop.is_none());
    assert!(report.iterations[2].error_rms < 1e-5, "{:?}", report.iterations);
    let report = e.run_with_law(&LawSpec::ModelInverse, InitialFeedforward::Zero, &mut NoObserver).unwrap();
    assert!(report.iterations[0].error_rms < 1e-5, "{:?}", report.iterations);
}

#[test]
fn a_disturbed_true_plant_differs_from_the_model_and_is_learned() {
    let spec = cart_pole_spec(true);
    let mut e = general(
        EquationsPlant::new(&spec, "plant", true).unwrap(),
        EquationsPlant::new(&spec, "model", false).unwrap(),
        vec![0.13, -0.1, -0.13, 0.2],
    );
    e.simulation.iterations = 10;
    let r = e.run_with_law(&LawSpec::default(), InitialFeedforward::Zero, &mut NoObserver).unwrap();
    assert!(r.stop.is_none());
    assert!(r.iterations[9].error_rms < 0.2 * r.iterations[0].error_rms);
}

#[test]
fn the_standard_laws_work_on_a_general_plant_and_its_nominal_g_matches_the_cart_pole_path() {
    let mut e = equations_cart_pole();
    // The general path's G equals the cart-pole path's (the same design on the same parameters).
    let cart_pole = CartPoleExperiment::paper();
    for kind in NominalMapKind::ALL {
        let (a, b) = (e.nominal_plant(kind).unwrap(), cart_pole.nominal_plant(kind).unwrap());
        for m in [0usize, 1, 7, 50] {
            let w = std::f64::consts::PI * m as f64;
            let (ga, gb) = (a.scalar_at(w).unwrap(), b.scalar_at(w).unwrap());
            assert!((ga - gb).norm() < 1e-9 * gb.norm(), "{kind:?} {m}: {ga} vs {gb}");
        }
    }
    e.simulation.iterations = 8;
    for (name, below) in [("norm-optimal", 1e-6), ("gradient", 1e-3), ("model-free", 1e-3), ("q-filtered", 6.7e-2)] {
        let spec = LawSpec::from_name(name).unwrap();
        let r = e.run_with_law(&spec, InitialFeedforward::Zero, &mut NoObserver).unwrap();
        assert!(r.stop.is_none(), "{name}: {:?}", r.stop);
        let best = r.best().unwrap().error_rms;
        assert!(best < below, "{name}: {:?}", r.iterations);
    }
}
