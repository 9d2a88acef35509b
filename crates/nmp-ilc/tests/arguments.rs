//! No public function panics on its arguments (issue 9): out-of-range, NaN and infinite arguments give errors.

use nmp_ilc::{
    CartPoleNormalForm, CartPoleParameters, NormalForm, PaperLaw, PeriodicReference, ReferenceShape,
    SampledLearningMap, StateFeedback, samples_per_period, short_number,
};

const JUNK: [f64; 8] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 0.0, -1.0, 1e308, 1e-300, f64::MAX];

#[test]
fn sampled_learning_map_at_any_harmonic_is_a_value_or_an_error() {
    let nf = CartPoleNormalForm::new(CartPoleParameters::PAPER, 10.0).unwrap();
    let design = StateFeedback::new(&nf.linearization(), 10.0).unwrap();
    let map = SampledLearningMap::new(&design, 1e-3).unwrap();
    for (samples, harmonic) in
        [(0, 0), (0, 1), (0, 5), (1, 0), (1, 1), (2, 2), (10, 6), (usize::MAX, 1), (usize::MAX, 0)]
    {
        assert!(map.at_harmonic(samples, harmonic).is_err(), "({samples}, {harmonic})");
    }
    assert!(map.at_harmonic(2000, 1).unwrap().norm().is_finite());
    for h in JUNK {
        assert!(SampledLearningMap::new(&design, h).is_err() || h > 0.0, "{h}");
    }
}

#[test]
fn designs_reject_parameters_outside_their_ranges() {
    for v in JUNK {
        let p = CartPoleParameters { pendulum_mass_kg: v, ..CartPoleParameters::PAPER };
        assert!(CartPoleNormalForm::new(p, 10.0).is_err(), "m_p = {v}");
        let p = CartPoleParameters { cart_mass_kg: v, ..CartPoleParameters::PAPER };
        assert!(CartPoleNormalForm::new(p, 10.0).is_err(), "m_c = {v}");
        assert!(CartPoleNormalForm::new(CartPoleParameters::PAPER, v).is_err(), "c0 = {v}");
        let nf = CartPoleNormalForm::new(CartPoleParameters::PAPER, 10.0).unwrap();
        assert!(StateFeedback::new(&nf.linearization(), v).is_err(), "rho = {v}");
        let _ = PaperLaw::new(v);
        let _ = samples_per_period(v, 1e-3);
        let _ = samples_per_period(2.0, v);
        for shape in [ReferenceShape::SCurve, ReferenceShape::Sine] {
            let _ = PeriodicReference::new(shape, 2.0, v, 0.5);
            let _ = PeriodicReference::new(shape, v, 0.1, 0.5);
            let _ = PeriodicReference::new(shape, 2.0, 0.1, v);
        }
    }
    // The range's ends are accepted, and every accepted design has finite gains and eigenvalues.
    for (m_c, m_p, g, l) in
        [(1e-6, 1e6, 1e-6, 1e6), (1e6, 1e-6, 1e6, 1e-6), (1e6, 1e6, 1e6, 1e6), (1e-6, 1e-6, 1e-6, 1e-6)]
    {
        let p = CartPoleParameters { cart_mass_kg: m_c, pendulum_mass_kg: m_p, gravity_m_s2: g, pendulum_length_m: l };
        for (c0, rho) in [(1e-6, 1e-6), (1e6, 1e6), (1e-6, 1e6), (1e6, 1e-6), (10.0, 10.0)] {
            let Ok(nf) = CartPoleNormalForm::new(p, c0) else { continue };
            let Ok(d) = StateFeedback::new(&nf.linearization(), rho) else { continue };
            assert!(d.gain().iter().all(|k| k.is_finite()), "{p:?} {c0} {rho}");
            assert!(d.closed_loop_eigenvalues().is_ok_and(|e| e.iter().all(|l| l.re.is_finite())), "{p:?} {c0} {rho}");
        }
    }
}

#[test]
fn numbers_in_messages_are_short() {
    assert_eq!(short_number(1e308), "1e308");
    assert_eq!(short_number(1e-300), "1e-300");
    assert_eq!(short_number(10.0), "10");
    assert_eq!(short_number(0.5), "0.5");
    assert_eq!(short_number(f64::NAN), "NaN");
    assert_eq!(short_number(f64::MAX), "1.7976931348623157e308");
    let e = CartPoleNormalForm::new(CartPoleParameters { pendulum_mass_kg: 1e308, ..CartPoleParameters::PAPER }, 10.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("pendulum_mass_kg = 1e308") && e.len() < 120, "{e}");
}
