//! Unit tests of the harmonic laws.
use super::*;
use crate::design::StateFeedback;
use crate::error::InputError;
use crate::learning::{LearningLaw, SampledLearningMap};
use crate::{CartPoleNormalForm, CartPoleParameters, NormalForm};
use approx::assert_relative_eq;
use std::f64::consts::PI;

const N: usize = 64;
const CTX: LearningContext = LearningContext { step_s: 0.01, samples: N, b0: 0.5, rho: 4.0, channels: 1 };

fn harmonic(k: usize, phase: f64) -> Vec<f64> {
    (0..N).map(|i| (2.0 * PI * (k * i) as f64 / N as f64 + phase).cos()).collect()
}

fn step(law: &mut impl LearningLaw, psi: &[f64]) -> Vec<f64> {
    let mut v = vec![0.0; N];
    law.initialize(&CTX, &mut v).unwrap();
    let applied = v.clone();
    let data = IterationData { iteration: 0, output_error: psi, psi, feedforward: &applied, control: &applied };
    law.update(&CTX, &data, &mut v).unwrap();
    v
}

#[test]
fn harmonic_inverse_divides_each_harmonic_by_the_nominal_map() {
    let mut law = HarmonicInverseLaw::new(HarmonicInverseSettings { gamma: 0.5, max_harmonic: 5 }).unwrap();
    // DC: dv = -gamma psi rho / b0.
    let dv = step(&mut law, &[1.0; N]);
    for x in &dv {
        assert_relative_eq!(*x, -0.5 * 4.0 / 0.5, epsilon = 1e-12);
    }
    // Harmonic 3: dv = -gamma Re(e^{j(w t + phase)} (j w + rho) / b0).
    let phase = 0.3;
    let dv = step(&mut law, &harmonic(3, phase));
    let w = 2.0 * PI * 3.0 / CTX.period_s();
    let gain = Complex64::new(CTX.rho, w) / CTX.b0;
    for (i, x) in dv.iter().enumerate() {
        let t = i as f64 * CTX.step_s;
        let expected = -0.5 * (gain * Complex64::from_polar(1.0, w * t + phase)).re;
        assert_relative_eq!(*x, expected, epsilon = 1e-11);
    }
    // Above max_harmonic: no step (the Q-filter).
    let dv = step(&mut law, &harmonic(6, 0.1));
    assert!(dv.iter().all(|x| x.abs() < 1e-12), "{dv:?}");
}

#[test]
fn max_harmonic_must_be_below_nyquist() {
    let mut law = HarmonicInverseLaw::new(HarmonicInverseSettings { gamma: 1.0, max_harmonic: N / 2 }).unwrap();
    let e = law.initialize(&CTX, &mut [0.0; N]).unwrap_err();
    assert!(matches!(e, Error::Input(InputError::InvalidParameter { name: "max_harmonic", .. })), "{e}");
    let mut law = HarmonicInverseLaw::new(HarmonicInverseSettings { gamma: 1.0, max_harmonic: N / 2 - 1 }).unwrap();
    assert!(law.initialize(&CTX, &mut [0.0; N]).is_ok());
}

#[test]
fn parameters_are_validated_with_their_keys() {
    let hi = |gamma, max_harmonic| HarmonicInverseLaw::new(HarmonicInverseSettings { gamma, max_harmonic });
    for (bad, key) in
        [(hi(0.0, 5), "gamma"), (hi(1.01, 5), "gamma"), (hi(f64::NAN, 5), "gamma"), (hi(1.0, 0), "max_harmonic")]
    {
        let e = bad.unwrap_err();
        assert!(matches!(e, Error::Input(InputError::InvalidParameter { name, .. }) if name == key), "{e}");
    }
    assert!(hi(1.0, 1).is_ok());
    let d = HarmonicNewtonSettings::default();
    let cases = [
        (HarmonicNewtonSettings { gamma: -0.5, ..d }, "gamma"),
        (HarmonicNewtonSettings { max_harmonic: 0, ..d }, "max_harmonic"),
        (HarmonicNewtonSettings { regularization: 0.0, ..d }, "regularization"),
        (HarmonicNewtonSettings { regularization: f64::INFINITY, ..d }, "regularization"),
        (HarmonicNewtonSettings { forgetting: 0.0, ..d }, "forgetting"),
        (HarmonicNewtonSettings { forgetting: 1.5, ..d }, "forgetting"),
        (HarmonicNewtonSettings { max_step_ratio: 0.5, ..d }, "max_step_ratio"),
        (HarmonicNewtonSettings { max_step_ratio: f64::NAN, ..d }, "max_step_ratio"),
        (HarmonicNewtonSettings { backtracking: 0.0, ..d }, "backtracking"),
        (HarmonicNewtonSettings { backtracking: 2.0, ..d }, "backtracking"),
    ];
    for (settings, key) in cases {
        let e = HarmonicNewtonLaw::new(settings).unwrap_err();
        assert!(matches!(e, Error::Input(InputError::InvalidParameter { name, .. }) if name == key), "{key}: {e}");
        assert!(e.to_string().contains(key), "{e}");
    }
    assert!(HarmonicNewtonLaw::new(d).is_ok());
}

/// A linear "plant" whose map is exactly `ratio * H(j w)` at every harmonic: the data-driven estimate
/// must find the ratio from one pair of iterations and then step on it.
#[test]
fn newton_estimates_a_scaled_map_from_one_pair() {
    let ratio = Complex64::from_polar(2.5, 1.2); // harmonic-inverse would diverge: |1 - ratio| > 1
    let settings =
        HarmonicNewtonSettings { max_harmonic: 8, regularization: 1e-9, ..HarmonicNewtonSettings::default() };
    let mut law = HarmonicNewtonLaw::new(settings).unwrap();
    let mut spectrum = Spectrum::new(N);
    let target: Vec<f64> = (0..N).map(|i| harmonic(1, 0.2)[i] + 0.5 * harmonic(3, 1.0)[i] - 0.3).collect();
    let mut target_bins = vec![Complex64::default(); 9];
    spectrum.analyze(&target, &mut target_bins);
    let nominal = HarmonicMap::of_loop(&CTX).unwrap().scalar_harmonics(N, CTX.step_s, 8).unwrap();
    // psi = ratio H (v - v_target), per harmonic.
    let psi_of = |v: &[f64], spectrum: &mut Spectrum| {
        let mut bins = vec![Complex64::default(); 9];
        spectrum.analyze(v, &mut bins);
        let out: Vec<Complex64> =
            bins.iter().zip(&target_bins).zip(&nominal).map(|((b, t), h)| ratio * h * (b - t)).collect();
        let mut psi = vec![0.0; N];
        spectrum.add_synthesis(&out, &mut psi);
        psi
    };
    let mut v = vec![0.0; N];
    law.initialize(&CTX, &mut v).unwrap();
    let mut norms = Vec::new();
    for k in 0..5 {
        let psi = psi_of(&v, &mut spectrum);
        norms.push(crate::learning::executor::rms(&psi));
        let applied = v.clone();
        let data =
            IterationData { iteration: k, output_error: &psi, psi: &psi, feedforward: &applied, control: &applied };
        law.update(&CTX, &data, &mut v).unwrap();
    }
    assert_eq!(law.data_points(), 4);
    for (m, h) in [1usize, 3].iter().map(|&m| (m, law.estimate()[m])) {
        assert_relative_eq!((h / law.nominal()[m]).re, ratio.re, epsilon = 1e-6);
        assert_relative_eq!((h / law.nominal()[m]).im, ratio.im, epsilon = 1e-6);
    }
    // Iteration 1 overshoots (nominal step, |1 - ratio| = 2.3); from then on the error collapses.
    assert!(norms[1] > norms[0], "{norms:?}");
    assert!(norms[3] < 1e-6 * norms[0], "{norms:?}");
}

#[test]
fn sampled_map_tends_to_the_continuous_one_with_the_hold_delay() {
    let nf = CartPoleNormalForm::new(CartPoleParameters::PAPER, 10.0).unwrap();
    let design = StateFeedback::new(&nf.linearization(), 10.0).unwrap();
    let h = 1e-3;
    let map = SampledLearningMap::new(&design, h).unwrap();
    let samples = 2000;
    for k in [0usize, 1, 5, 20] {
        let w = 2.0 * PI * k as f64 / (samples as f64 * h);
        let sampled = map.at_harmonic(samples, k).unwrap();
        let delayed = design.learning_map(w) * Complex64::from_polar(1.0, -w * h / 2.0);
        // O((w h)^2) apart, plus the O(h) of the inversion's piecewise-linear quadrature at DC.
        assert!((sampled / delayed - 1.0).norm() < 1e-3 + (w * h).powi(2), "k = {k}: {sampled} vs {delayed}");
    }
}
