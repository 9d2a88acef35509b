//! The harmonic laws on a linear plant with a known answer: the linearized nominal closed loop (16)
//! `x' = A_c x + B v`, sampled with the zero-order hold, run at its exact periodic steady state.

use nalgebra::{Matrix4, SMatrix, Vector4};
use nmp_ilc::InputError;
use nmp_ilc::*;

/// The linearized closed loop (A_c, b B) with the hold, at its periodic steady state for every period
/// (Theorem 1 exactly: no transient), tracking a given y_d. `b_scale` scales the true input gain.
struct LinearLoop {
    phi: Matrix4<f64>,
    gamma: Vector4<f64>,
    phi_n: Matrix4<f64>,
    reference: Vec<f64>,
    step_s: f64,
}

impl LinearLoop {
    fn new(design: &StateFeedback<4>, b_scale: f64, step_s: f64, reference: Vec<f64>) -> Self {
        let mut aug = SMatrix::<f64, 5, 5>::zeros();
        aug.fixed_view_mut::<4, 4>(0, 0).copy_from(design.closed_loop());
        aug[(0, 4)] = design.b0() * b_scale;
        let e = (aug * step_s).exp();
        let phi: Matrix4<f64> = e.fixed_view::<4, 4>(0, 0).into();
        let gamma: Vector4<f64> = e.fixed_view::<4, 1>(0, 4).into();
        let phi_n = phi.pow(reference.len() as u32);
        Self { phi, gamma, phi_n, reference, step_s }
    }
}

impl RepetitiveProcess for LinearLoop {
    fn samples_per_period(&self) -> usize {
        self.reference.len()
    }
    fn step_s(&self) -> f64 {
        self.step_s
    }
    fn state_dim(&self) -> usize {
        4
    }
    fn run_period(&mut self, feedforward: &[f64], record: &mut PeriodRecord) -> Result<()> {
        let n = self.reference.len();
        if feedforward.len() != n {
            return Err(Error::Input(InputError::LengthMismatch {
                what: "feedforward",
                expected: n,
                got: feedforward.len(),
            }));
        }
        if record.len() != n {
            *record = PeriodRecord::with_capacity(n, 4);
        }
        // x_0 = (I - Phi^N)^{-1} sum_i Phi^{N-1-i} Gamma v_i: the periodic solution.
        let mut forced = Vector4::zeros();
        for &v in feedforward {
            forced = self.phi * forced + self.gamma * v;
        }
        let mut x = (Matrix4::identity() - self.phi_n).try_inverse().expect("stable") * forced;
        record.step_s = self.step_s;
        for (i, (&v, &y_d)) in feedforward.iter().zip(&self.reference).enumerate() {
            let e = x[0] - y_d;
            record.output_error[i] = e;
            record.tracking_error[i] = e;
            record.excursion[i] = x[2];
            record.control[i] = v;
            record.feedforward[i] = v;
            record.states[4 * i..4 * i + 4].copy_from_slice(x.as_slice());
            x = self.phi * x + self.gamma * v;
        }
        Ok(())
    }
}

/// A band-limited y_d: harmonics 0..=5 with arbitrary phases.
fn reference(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| {
            let t = i as f64 / n as f64;
            0.3 + (1..=5)
                .map(|k| (2.0 * std::f64::consts::PI * k as f64 * t + 0.7 * k as f64).cos() / k as f64)
                .sum::<f64>()
        })
        .collect()
}

fn design() -> StateFeedback<4> {
    let e = CartPoleExperiment::paper();
    e.design().unwrap()
}

fn run<L: LearningLaw>(process: LinearLoop, law: L, iterations: usize) -> Vec<f64> {
    let d = design();
    let settings = LoopSettings { iterations, wait_periods: 0, divergence_factor: None, stop_below_m: None };
    let mut ilc = LearningLoop::new(process, d.inversion(), law, (d.b0(), d.rho()), settings).unwrap();
    let report = ilc.run(&mut NoObserver);
    assert!(report.stop.is_none(), "{:?}", report.stop);
    report.iterations.iter().map(|m| m.redefined_error_rms).collect()
}

const H: f64 = 1e-3;
const N: usize = 2000;

/// The closed-form sampled learning map of the paper's design ([`SampledLearningMap`]) tabulated at the
/// harmonics `0 ..= max_harmonic` of a period of N samples.
fn sampled_learning_map(d: &StateFeedback<4>, max_harmonic: usize) -> HarmonicMap {
    let map = SampledLearningMap::new(d, H).unwrap();
    HarmonicMap::tabulate(N, max_harmonic, |k| Ok(DMatrix::from_element(1, 1, map.at_harmonic(N, k)?))).unwrap()
}

#[test]
fn harmonic_inverse_is_dead_beat_on_the_linear_loop() {
    let d = design();
    let settings = HarmonicInverseSettings { gamma: 1.0, max_harmonic: 50 };
    let map = sampled_learning_map(&d, 50);
    let law = HarmonicInverseLaw::with_map(settings, map).unwrap();
    let ye = run(LinearLoop::new(&d, 1.0, H, reference(N)), law, 3);
    // One iteration from e_y = -y_d to rounding level, and it stays there.
    assert!(ye[0] > 0.5, "{ye:?}");
    assert!(ye[1] < 1e-13 * ye[0], "{ye:?}");
    assert!(ye[2] < 1e-13 * ye[0], "{ye:?}");
}

#[test]
fn the_continuous_map_leaves_the_hold_delay_and_still_converges_fast() {
    let d = design();
    let law = HarmonicInverseLaw::new(HarmonicInverseSettings { gamma: 1.0, max_harmonic: 50 }).unwrap();
    let ye = run(LinearLoop::new(&d, 1.0, H, reference(N)), law, 8);
    // |1 - H_h / H| ~ w h / 2 at the 5 harmonics of y_d (w_5 h / 2 = 0.008).
    let first = ye[1] / ye[0];
    assert!(first > 1e-4 && first < 1e-2, "{ye:?}");
    for k in 1..7 {
        assert!(ye[k + 1] < 2e-2 * ye[k] || ye[k + 1] < 1e-13 * ye[0], "{ye:?}");
    }
    assert!(ye[7] < 1e-12 * ye[0], "{ye:?}");
}

#[test]
fn newton_learns_a_wrong_input_gain_where_the_nominal_inverse_diverges() {
    let d = design();
    // The true input gain is 2.5 b0: the nominal dead-beat step overshoots by 1.5 at every harmonic.
    let map = sampled_learning_map(&d, 50);
    let hi =
        HarmonicInverseLaw::with_map(HarmonicInverseSettings { gamma: 1.0, max_harmonic: 50 }, map.clone()).unwrap();
    let ye = run(LinearLoop::new(&d, 2.5, H, reference(N)), hi, 6);
    assert!(ye[5] > 5.0 * ye[0], "harmonic-inverse should diverge: {ye:?}");

    let settings = HarmonicNewtonSettings { max_harmonic: 50, ..HarmonicNewtonSettings::default() };
    let hn = HarmonicNewtonLaw::with_map(settings, map).unwrap();
    let ye = run(LinearLoop::new(&d, 2.5, H, reference(N)), hn, 8);
    // Iteration 1 is the nominal step (|1 - 2.5| = 1.5); the first secant estimate is then (ridge aside)
    // exact and the error collapses.
    assert!(ye[1] > ye[0], "{ye:?}");
    assert!(ye[3] < 1e-4 * ye[0], "{ye:?}");
    assert!(ye[7] < 1e-12 * ye[0], "{ye:?}");
}

// ---- The standard laws (L1)-(L4) against the linear theory, per harmonic. ----

use num_complex::Complex64;

/// G_h at harmonic m of the linear loop: `e1^T (zI - Phi)^-1 Gamma` (e_y = x_0 sampled before v_i acts).
fn loop_plant(process: &LinearLoop, m: usize) -> Complex64 {
    let n = process.reference.len();
    let z = Complex64::from_polar(1.0, 2.0 * std::f64::consts::PI * m as f64 / n as f64);
    let lhs = Matrix4::<Complex64>::identity() * z - process.phi.map(|v| Complex64::new(v, 0.0));
    let sol = lhs.lu().solve(&process.gamma.map(|v| Complex64::new(v, 0.0))).expect("regular");
    sol[0]
}

/// Keeps e_y of every iteration.
#[derive(Default)]
struct Errors(Vec<Vec<f64>>);

impl Observer for Errors {
    fn observe_iteration(&mut self, record: &IterationRecord<'_>) {
        self.0.push(record.period.output_error.clone());
    }
}

/// `X_m = DFT(x)_m / N`.
fn bin(x: &[f64], m: usize) -> Complex64 {
    let n = x.len() as f64;
    x.iter()
        .enumerate()
        .map(|(i, &v)| v * Complex64::from_polar(1.0, -2.0 * std::f64::consts::PI * (m * i) as f64 / n))
        .sum::<Complex64>()
        / n
}

/// Runs `law` on the nominal linear loop; e_y per iteration, the periods per iteration and the law back.
fn run_errors<L: LearningLaw + Clone>(law: L, iterations: usize, wait_periods: usize) -> (Vec<Vec<f64>>, RunReport, L) {
    let d = design();
    let settings = LoopSettings { iterations, wait_periods, divergence_factor: None, stop_below_m: None };
    let process = LinearLoop::new(&d, 1.0, H, reference(N));
    let mut ilc = LearningLoop::new(process, d.inversion(), law, (d.b0(), d.rho()), settings).unwrap();
    let mut errors = Errors::default();
    let report = ilc.run(&mut errors);
    assert!(report.stop.is_none(), "{:?}", report.stop);
    (errors.0, report, ilc.law().clone())
}

fn table(max_harmonic: usize) -> Vec<Complex64> {
    let process = LinearLoop::new(&design(), 1.0, H, reference(N));
    (0..=max_harmonic).map(|m| loop_plant(&process, m)).collect()
}

/// The measured per-harmonic ratio `(E^{k+1}_m - E^k_m) / (E^k_m - E^{k-1}_m)` (k >= 1) or `E^1_m / E^0_m`
/// (k = 0) against `predicted`, within 1 %, at the harmonics 0..=5 of y_d.
fn assert_rates(errors: &[Vec<f64>], k: usize, predicted: impl Fn(usize) -> Complex64) {
    for m in 0..=5 {
        let measured = if k == 0 {
            bin(&errors[1], m) / bin(&errors[0], m)
        } else {
            (bin(&errors[k + 1], m) - bin(&errors[k], m)) / (bin(&errors[k], m) - bin(&errors[k - 1], m))
        };
        let p = predicted(m);
        assert!((measured - p).norm() <= 0.01 * p.norm() + 1e-9, "harmonic {m}: measured {measured}, theory {p}");
    }
}

#[test]
fn norm_optimal_contracts_each_harmonic_by_w_over_g2_plus_w() {
    let g = table(50);
    let max = g.iter().map(|x| x.norm_sqr()).fold(0.0, f64::max);
    for weight in [1e-3, 0.3] {
        let law = NormOptimalLaw::new(NormOptimalSettings { weight, max_harmonic: 50 }, g.clone()).unwrap();
        let (errors, _, law) = run_errors(law, 2, 0);
        let w = weight * max;
        assert_rates(&errors, 0, |m| Complex64::new(w / (g[m].norm_sqr() + w), 0.0));
        let c = law.nominal_contraction();
        assert!((c[0] - w / (g[0].norm_sqr() + w)).abs() < 1e-15);
    }
}

#[test]
fn gradient_contracts_each_harmonic_by_one_minus_gamma_g2() {
    let g = table(50);
    let law = GradientLaw::new(GradientSettings { gamma: None, max_harmonic: 50 }, g.clone()).unwrap();
    let gamma = law.gamma();
    let max = g.iter().map(|x| x.norm_sqr()).fold(0.0, f64::max);
    assert!((gamma * max - 1.0).abs() < 1e-12, "default gamma = 1 / max |G|^2");
    let (errors, _, _) = run_errors(law, 2, 0);
    assert_rates(&errors, 0, |m| Complex64::new(1.0 - gamma * g[m].norm_sqr(), 0.0));
}

#[test]
fn q_filtered_contracts_each_harmonic_by_q_times_one_minus_gamma_g() {
    let g = table(10);
    let (gamma, cutoff_hz) = (1.0 / g[0].re, 1.3);
    let law = QFilteredLaw::new(gamma, 4, cutoff_hz).unwrap();
    let period = N as f64 * H;
    let (errors, _, law) = run_errors(law, 3, 0);
    assert_rates(&errors, 1, |m| law.q(m as f64 / period) * (1.0 - gamma * g[m]));
}

#[test]
fn model_free_measures_the_gradient_and_contracts_like_gradient_on_the_true_map() {
    let g = table(10);
    let law = ModelFreeLaw::new(ModelFreeSettings::default()).unwrap();
    let wait = 1;
    let (errors, report, law) = run_errors(law, 3, wait);
    let gamma = law.gamma().expect("measured after iteration 0");
    // The measured line search on the linear loop: gamma = <e, G g> / ||G g||^2 with g = G^T e.
    assert!(gamma > 0.0);
    assert_rates(&errors, 0, |m| Complex64::new(1.0 - gamma * g[m].norm_sqr(), 0.0));
    assert_rates(&errors, 1, |m| Complex64::new(1.0 - gamma * g[m].norm_sqr(), 0.0));
    // Periods: every iteration n_k + 1, every update one probe of n_k + 1, the first one more (line search).
    let p = wait + 1;
    assert_eq!(report.periods, vec![p, 2 * p + 2 * p, 2 * p + 2 * p + 2 * p]);
    assert_eq!(law.probes(), 2 + 2);
}
