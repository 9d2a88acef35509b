//! The harmonic laws on a linear plant with a known answer: the linearized nominal closed loop (16)
//! `x' = A_c x + B v`, sampled with the zero-order hold, run at its exact periodic steady state.

use nalgebra::{Matrix4, SMatrix, Vector4};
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
            return Err(Error::LengthMismatch { what: "feedforward", expected: n, got: feedforward.len() });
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
    report.iterations.iter().map(|m| m.ye_rms).collect()
}

const H: f64 = 1e-3;
const N: usize = 2000;

#[test]
fn harmonic_inverse_is_dead_beat_on_the_linear_loop() {
    let d = design();
    let settings = HarmonicInverseSettings { gamma: 1.0, max_harmonic: 50 };
    let map = NominalMap::Sampled(SampledLearningMap::new(&d, H).unwrap());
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
    let map = NominalMap::Sampled(SampledLearningMap::new(&d, H).unwrap());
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
