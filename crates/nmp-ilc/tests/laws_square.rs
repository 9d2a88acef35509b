//! The learning laws for square plants (m inputs, m tracked outputs) on a synthetic exact linear loop in the
//! harmonic domain: `Psi_k = H_true,k (V_k - V_d,k)` per harmonic, `H = (j w + rho)^-1 D`.

use nmp_ilc::{DesignError, InputError, LawError};
use std::f64::consts::PI;

use nalgebra::DMatrix;
use nmp_ilc::*;
use num_complex::Complex64;

const N: usize = 64;
const K: usize = 8;
const H: f64 = 0.01;
const RHO: f64 = 4.0;

fn context(m: usize) -> LearningContext {
    LearningContext { step_s: H, samples: N, b0: 0.5, rho: RHO, channels: m }
}

fn w(k: usize) -> f64 {
    2.0 * PI * k as f64 / (N as f64 * H)
}

fn pvtol() -> DMatrix<f64> {
    DMatrix::from_row_slice(2, 2, &[0.0, 0.1, 1.0, 0.0])
}

fn nominal(d: &DMatrix<f64>, k: usize) -> DMatrix<Complex64> {
    let den = Complex64::new(RHO, w(k));
    d.map(|x| Complex64::new(x, 0.0) / den)
}

/// `X_{j,k} = DFT(x_j)_k / N`, `k = 0 ..= K`, per channel j of the sample-major x.
fn analyze(x: &[f64], m: usize) -> Vec<Vec<Complex64>> {
    (0..=K)
        .map(|k| {
            (0..m)
                .map(|j| {
                    (0..N)
                        .map(|i| x[i * m + j] * Complex64::from_polar(1.0, -2.0 * PI * (k * i) as f64 / N as f64))
                        .sum::<Complex64>()
                        / N as f64
                })
                .collect()
        })
        .collect()
}

/// The real sample-major signal with harmonics `bins[k][j]`, `k = 0 ..= K`.
fn synthesize(bins: &[Vec<Complex64>], m: usize) -> Vec<f64> {
    let mut x = vec![0.0; N * m];
    for i in 0..N {
        for j in 0..m {
            let mut v = bins[0][j].re;
            for (k, b) in bins.iter().enumerate().skip(1) {
                v += 2.0 * (b[j] * Complex64::from_polar(1.0, 2.0 * PI * (k * i) as f64 / N as f64)).re;
            }
            x[i * m + j] = v;
        }
    }
    x
}

/// The exact linear loop: psi = e_y = H_true (v - v_d) per harmonic (harmonics above K carry nothing).
struct Process {
    m: usize,
    truth: Vec<DMatrix<Complex64>>,
    target: Vec<Vec<Complex64>>,
}

impl Process {
    fn new(truth: impl Fn(usize) -> DMatrix<Complex64>, m: usize) -> Self {
        let target = (0..=K)
            .map(|k| {
                (0..m)
                    .map(|j| {
                        if k == 0 {
                            Complex64::new(0.3 - 0.1 * j as f64, 0.0)
                        } else {
                            Complex64::from_polar(1.0 / (k as f64), 0.7 * k as f64 + j as f64)
                        }
                    })
                    .collect()
            })
            .collect();
        Self { m, truth: (0..=K).map(truth).collect(), target }
    }

    fn psi(&self, v: &[f64]) -> Vec<f64> {
        let bins = analyze(v, self.m);
        let out: Vec<Vec<Complex64>> = (0..=K)
            .map(|k| {
                let phi = nalgebra::DVector::from_iterator(self.m, (0..self.m).map(|j| bins[k][j] - self.target[k][j]));
                let psi = &self.truth[k] * phi;
                psi.iter().copied().collect()
            })
            .collect();
        synthesize(&out, self.m)
    }

    /// Runs `iterations` iterations of `law` from v^0 and returns ||psi|| (RMS) of each.
    fn run(&self, law: &mut dyn LearningLaw, iterations: usize) -> (Vec<f64>, Vec<Vec<f64>>) {
        let ctx = context(self.m);
        let mut v = vec![0.0; N * self.m];
        law.initialize(&ctx, &mut v).unwrap();
        let (mut norms, mut psis) = (Vec::new(), Vec::new());
        for k in 0..iterations {
            let psi = self.psi(&v);
            norms.push((psi.iter().map(|x| x * x).sum::<f64>() / psi.len() as f64).sqrt());
            let applied = v.clone();
            let data =
                IterationData { iteration: k, output_error: &psi, psi: &psi, feedforward: &applied, control: &applied };
            law.update(&ctx, &data, &mut v).unwrap();
            psis.push(psi);
        }
        (norms, psis)
    }
}

#[test]
fn paper_law_contracts_every_harmonic_of_every_channel_by_its_rate() {
    for d in [pvtol(), DMatrix::from_row_slice(2, 2, &[0.048, 0.0, 0.0, 0.035])] {
        let kappa = -3.0;
        let process = Process::new(|k| nominal(&d, k), 2);
        let mut law = PaperLaw::square(kappa, &d).unwrap();
        let (_, psis) = process.run(&mut law, 3);
        for pair in psis.windows(2) {
            let (before, after) = (analyze(&pair[0], 2), analyze(&pair[1], 2));
            for k in 0..=K {
                let rate = 1.0 + kappa / Complex64::new(RHO, w(k));
                for j in 0..2 {
                    let err = (after[k][j] - rate * before[k][j]).norm();
                    assert!(err < 1e-10 * (1.0 + before[k][j].norm()), "k {k} j {j}: {err:e}");
                }
            }
        }
    }
}

#[test]
fn naive_law_is_the_same_gain_on_e_y() {
    let d = pvtol();
    let mut law = NaiveLaw::square(-2.0, &d).unwrap();
    let ctx = context(2);
    let mut v = vec![0.0; 2 * N];
    law.initialize(&ctx, &mut v).unwrap();
    let e: Vec<f64> = (0..2 * N).map(|i| (i as f64 * 0.1).sin()).collect();
    let zeros = vec![0.0; 2 * N];
    let data = IterationData { iteration: 0, output_error: &e, psi: &zeros, feedforward: &zeros, control: &zeros };
    law.update(&ctx, &data, &mut v).unwrap();
    // G = -2 D^-1 = -2 [[0, 1], [10, 0]].
    for i in 0..N {
        assert!((v[2 * i] + 2.0 * e[2 * i + 1]).abs() < 1e-12);
        assert!((v[2 * i + 1] + 20.0 * e[2 * i]).abs() < 1e-12);
    }
}

#[test]
fn harmonic_inverse_with_the_exact_map_is_dead_beat() {
    let d = pvtol();
    let process = Process::new(|k| nominal(&d, k), 2);
    let settings = HarmonicInverseSettings { gamma: 1.0, max_harmonic: K };
    let tabulated = HarmonicMap::tabulate(N, K, |k| Ok(nominal(&d, k))).unwrap();
    for map in [tabulated, HarmonicMap::continuous(d.clone(), RHO).unwrap()] {
        let mut law = HarmonicInverseLaw::with_map(settings, map).unwrap();
        let (norms, _) = process.run(&mut law, 3);
        assert!(norms[1] < 1e-10 * norms[0], "{norms:?}");
        assert!(norms[2] < 1e-10 * norms[0], "{norms:?}");
    }
}

#[test]
fn harmonic_newton_learns_a_coupled_model_error_that_breaks_harmonic_inverse() {
    let d = pvtol();
    // H_true = H_nom M: an eigenvalue of M near 2.5 makes |1 - lambda| > 1 for the nominal inverse.
    let mix = DMatrix::from_row_slice(2, 2, &[2.5, 0.3, -0.2, 0.5]).map(|x| Complex64::new(x, 0.0));
    let process = Process::new(|k| nominal(&d, k) * &mix, 2);
    let map = HarmonicMap::continuous(d.clone(), RHO).unwrap();
    let settings = HarmonicNewtonSettings { max_harmonic: K, ..HarmonicNewtonSettings::default() };
    let mut newton = HarmonicNewtonLaw::with_map(settings, map.clone()).unwrap();
    let (newton_norms, _) = process.run(&mut newton, 21);
    let best = newton_norms.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(best < 1e-6 * newton_norms[0], "{newton_norms:?}");
    assert_eq!(newton.estimate().len(), (K + 1) * 4);
    let mut inverse =
        HarmonicInverseLaw::with_map(HarmonicInverseSettings { gamma: 1.0, max_harmonic: K }, map).unwrap();
    let (inverse_norms, _) = process.run(&mut inverse, 21);
    assert!(inverse_norms[20] > 1e3 * best, "{inverse_norms:?}");
}

#[test]
fn one_channel_through_the_square_maps_is_the_scalar_law() {
    let b0 = 0.5;
    let d = DMatrix::from_element(1, 1, b0);
    let process = Process::new(|k| nominal(&d, k) * Complex64::from_polar(1.7, 0.9), 1);
    let settings = HarmonicNewtonSettings { max_harmonic: K, ..HarmonicNewtonSettings::default() };
    let mut scalar = HarmonicNewtonLaw::new(settings).unwrap();
    let mut square = HarmonicNewtonLaw::with_map(settings, HarmonicMap::continuous(d.clone(), RHO).unwrap()).unwrap();
    let (a, _) = process.run(&mut scalar, 6);
    let (b, _) = process.run(&mut square, 6);
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() <= 1e-12 * a[0], "{a:?} vs {b:?}");
    }
    for (x, y) in scalar.estimate().iter().zip(square.estimate()) {
        assert!((x - y).norm() < 1e-12 * x.norm());
    }
    // The paper law: k_l = kappa / b0, the same update.
    let mut gain = PaperLaw::new(-8.0).unwrap();
    let mut rate = PaperLaw::square(-8.0 * b0, &d).unwrap();
    let (a, _) = process.run(&mut gain, 4);
    let (b, _) = process.run(&mut rate, 4);
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() <= 1e-12 * a[0]);
    }
}

#[test]
fn single_channel_laws_refuse_square_plants() {
    let ctx = context(2);
    let mut v = vec![0.0; 2 * N];
    let mut laws: Vec<Box<dyn LearningLaw>> = vec![
        Box::new(QFilteredLaw::new(1.0, 4, 10.0).unwrap()),
        Box::new(ModelFreeLaw::new(ModelFreeSettings::default()).unwrap()),
    ];
    for law in &mut laws {
        let e = law.initialize(&ctx, &mut v).unwrap_err();
        assert!(matches!(e, Error::Law(LawError::SingleChannelLaw { channels: 2, .. })), "{e}");
        assert!(e.to_string().contains("single-input"), "{e}");
    }
    for name in ["norm-optimal", "gradient", "q-filtered", "model-free"] {
        let spec = LawSpec::from_name(name).unwrap();
        let e = build_square_law(&spec, None, &pvtol(), RHO, None).err().unwrap();
        assert!(matches!(e, Error::Law(LawError::SingleChannelLaw { channels: 2, .. })), "{name}: {e}");
    }
    // A scalar law in a two-channel loop, and a buffer of the wrong length.
    let e = PaperLaw::new(-8.0).unwrap().initialize(&ctx, &mut v).unwrap_err();
    assert!(matches!(e, Error::Law(LawError::ChannelMismatch { .. })), "{e}");
    let mut short = vec![0.0; N];
    let e = PaperLaw::square(-1.0, &pvtol()).unwrap().initialize(&ctx, &mut short).unwrap_err();
    assert!(matches!(e, Error::Input(InputError::LengthMismatch { .. })), "{e}");
    let e = NoLearning.initialize(&ctx, &mut short).unwrap_err();
    assert!(matches!(e, Error::Input(InputError::LengthMismatch { .. })), "{e}");
    // The continuous scalar map cannot serve m = 2.
    let mut law = HarmonicInverseLaw::new(HarmonicInverseSettings { gamma: 1.0, max_harmonic: K }).unwrap();
    let e = law.initialize(&ctx, &mut v).unwrap_err();
    assert!(e.to_string().contains("nominal_map"), "{e}");
}

#[test]
fn learning_rate_and_learning_gain_are_validated_by_name() {
    for (spec, key) in [
        (LawSpec::Paper { gain: LearningGain::Rate(0.0) }, "learning_rate"),
        (LawSpec::Paper { gain: LearningGain::Rate(f64::NAN) }, "learning_rate"),
        (LawSpec::Naive { gain: LearningGain::Rate(f64::INFINITY) }, "learning_rate"),
        (LawSpec::Paper { gain: LearningGain::Gain(0.0) }, "learning_gain"),
    ] {
        let e = spec.validate().unwrap_err();
        assert!(matches!(e, Error::Input(InputError::InvalidParameter { name, .. }) if name == key), "{e}");
    }
    assert!(LawSpec::Paper { gain: LearningGain::Rate(-4.0) }.validate().is_ok());
    let rate = LawSpec::from_keys("paper", &|k| (k == "learning_rate").then_some(KeyValue::Real(-4.0))).unwrap();
    assert_eq!(rate, LawSpec::Paper { gain: LearningGain::Rate(-4.0) });
    let both = LawSpec::from_keys("paper", &|_| Some(KeyValue::Real(-4.0))).unwrap_err();
    assert!(both.to_string().contains("not both"), "{both}");
    assert!(LawSpec::keys_of("paper").unwrap().contains(&"learning_rate"));
    // k_l is single-input only; a singular D and a bad kappa are errors.
    let e = build_square_law(&LawSpec::default(), None, &pvtol(), RHO, None).err().unwrap();
    assert!(matches!(e, Error::Input(InputError::InvalidParameter { name: "learning_gain", .. })), "{e}");
    let singular = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
    assert!(matches!(PaperLaw::square(-1.0, &singular), Err(Error::Design(DesignError::SingularMatrix { .. }))));
    assert!(matches!(
        PaperLaw::square(0.0, &pvtol()),
        Err(Error::Input(InputError::InvalidParameter { name: "learning_rate", .. }))
    ));
    assert!((LearningGain::Rate(-4.0).single_input(0.5).unwrap() + 8.0).abs() < 1e-15);
    // "sampled" needs the table.
    let spec = LawSpec::HarmonicInverse {
        settings: HarmonicInverseSettings { gamma: 1.0, max_harmonic: K },
        nominal_map: NominalMapKind::Sampled,
    };
    let e = build_square_law(&spec, None, &pvtol(), RHO, None).err().unwrap();
    assert!(e.to_string().contains("nominal_map"), "{e}");
    let table = HarmonicMap::tabulate(N, K, |k| Ok(nominal(&pvtol(), k))).unwrap();
    assert!(build_square_law(&spec, None, &pvtol(), RHO, Some(table)).is_ok());
}
