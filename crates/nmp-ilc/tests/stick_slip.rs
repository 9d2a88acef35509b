#![allow(unsafe_code)] // the counting allocator of the allocation test; the crates themselves forbid unsafe code
//! Exact Coulomb friction as a switched system: independent of the integration step, no chatter at zero
//! velocity, the held-cart dynamics consistent with eq. (2), energy balanced, and the old sampled sign
//! still available and unchanged.

use nalgebra::Vector4;
use nmp_ilc::InputError;
use nmp_ilc::*;

#[path = "common/allocations.rs"]
mod counting;
use counting::allocations;

/// The `paper-fig9` preset: the paper's experiment under d(t) = 0.5 sin(2 pi t) N and
/// F_fr = 0.5 sgn(x_c') + 0.05 x_c' (exact sgn).
fn fig9() -> CartPoleExperiment {
    let mut e = CartPoleExperiment::paper();
    e.plant.disturbance_amplitude_n = 0.5;
    e.plant.disturbance_frequency_hz = 1.0;
    e.plant.coulomb_friction_n = 0.5;
    e.plant.viscous_friction_n_s_per_m = 0.05;
    e
}

fn xe(report: &RunReport) -> Vec<f64> {
    report.iterations.iter().map(|m| m.error_rms).collect()
}

fn run_with(e: &CartPoleExperiment, observer: &mut dyn Observer) -> RunReport {
    let r = e.run(observer).expect("valid experiment");
    assert!(r.stop.is_none(), "{:?}", r.stop);
    r
}

/// Sign changes of x_c' over one recorded period, zeros (the cart at rest) skipped: +, 0, 0, - is one.
fn velocity_sign_changes(record: &PeriodRecord) -> usize {
    let mut last = 0.0f64;
    let mut changes = 0;
    for i in 0..record.len() {
        let v = record.state(i)[1];
        if v != 0.0 {
            if v.signum() * last < 0.0 {
                changes += 1;
            }
            last = v.signum();
        }
    }
    changes
}

/// Samples at which x_c' is exactly 0 (the cart stuck) in one recorded period.
fn samples_at_rest(record: &PeriodRecord) -> usize {
    (0..record.len()).filter(|&i| record.state(i)[1] == 0.0).count()
}

/// Per recorded period: (sign changes of x_c', samples at rest).
#[derive(Default)]
struct VelocityCensus(Vec<(usize, usize)>);

impl Observer for VelocityCensus {
    fn observe_iteration(&mut self, record: &IterationRecord<'_>) {
        self.0.push((velocity_sign_changes(record.period), samples_at_rest(record.period)));
    }
}

/// The Fig. 9 nominal case, 30 iterations at h = 1 ms, integrated with 1 and with 8 RK4 steps per control
/// period: the same ||x_e||_T within 1 % at every iteration (the sampled sign moves it by 2.5x with h).
#[test]
fn fig9_nominal_does_not_depend_on_the_integration_step() {
    let one = fig9();
    let mut eight = fig9();
    eight.simulation.substeps = 8;
    let (a, b) = (xe(&run_with(&one, &mut NoObserver)), xe(&run_with(&eight, &mut NoObserver)));
    assert_eq!((a.len(), b.len()), (30, 30));
    let mut worst = (0.0f64, 0);
    for k in 0..30 {
        let rel = (a[k] - b[k]).abs() / b[k];
        if rel > worst.0 {
            worst = (rel, k);
        }
    }
    println!(
        "fig9 nominal, switched: final ||x_e||_T substeps 1 {:.4e}, 8 {:.4e}; max relative difference {:.2e} at k = {}",
        a[29], b[29], worst.0, worst.1
    );
    for k in 0..30 {
        assert!((a[k] - b[k]).abs() <= 0.01 * b[k], "iteration {k}: {:e} vs {:e}", a[k], b[k]);
    }
}

/// The sampled sign at the same two integration steps, for contrast: the floor moves by far more than 1 %.
#[test]
fn the_sampled_sign_depends_on_the_integration_step() {
    let mut one = fig9();
    one.plant.friction_model = FrictionModel::Sampled;
    let mut eight = one;
    eight.simulation.substeps = 8;
    let (a, b) = (xe(&run_with(&one, &mut NoObserver)), xe(&run_with(&eight, &mut NoObserver)));
    let worst = a.iter().zip(&b).map(|(a, b)| (a - b).abs() / b).fold(0.0, f64::max);
    println!(
        "fig9 nominal, sampled: final substeps 1 {:.4e}, 8 {:.4e}; max relative difference {worst:.2e}",
        a[29], b[29]
    );
    assert!(worst > 0.1, "{worst}");
}

/// x_c' in the recorded periods of the Fig. 9 nominal run: under the sampled sign it flips sign over and
/// over while the cart should stick; under the switched model it changes sign only with the motion (a few
/// times per period: the rectangular reference moves twice) and is exactly 0 while stuck.
#[test]
fn the_cart_velocity_does_not_chatter() {
    let mut switched = VelocityCensus::default();
    run_with(&fig9(), &mut switched);
    let mut sampled_e = fig9();
    sampled_e.plant.friction_model = FrictionModel::Sampled;
    let mut sampled = VelocityCensus::default();
    run_with(&sampled_e, &mut sampled);
    let max = |c: &VelocityCensus| c.0.iter().map(|x| x.0).max().unwrap_or(0);
    let rest = |c: &VelocityCensus| c.0.iter().map(|x| x.1).max().unwrap_or(0);
    println!(
        "x_c' sign changes per recorded period: switched max {} (all {:?}), sampled max {} (all {:?}); \
         samples at rest: switched up to {}, sampled up to {}",
        max(&switched),
        switched.0.iter().map(|x| x.0).collect::<Vec<_>>(),
        max(&sampled),
        sampled.0.iter().map(|x| x.0).collect::<Vec<_>>(),
        rest(&switched),
        rest(&sampled),
    );
    assert!(max(&switched) <= 6, "switched: {:?}", switched.0);
    assert!(max(&sampled) > 2 * max(&switched), "sampled: {:?}", sampled.0);
    assert!(rest(&switched) > 100, "the cart sticks for a while every period: {:?}", switched.0);
}

/// The old model, `friction_model = "sampled"`, gives the numbers of the versions before the switched
/// model (||x_e||_T of the 30 iterations of the Fig. 9 nominal case, recorded then, bit for bit, on the
/// paper's own path, since deleted) within 1e-9 relative on the one stack (the general design's gain equals
/// (15) to rounding).
#[test]
fn the_sampled_model_reproduces_the_earlier_numbers() {
    const EARLIER: [u64; 30] = [
        0x3fb0f4001f01e79a,
        0x3f9e4bdbb81a5de0,
        0x3f8cd63ceb562192,
        0x3f7e4abb9292e4eb,
        0x3f73bb56920e90d2,
        0x3f6e34e886e90df4,
        0x3f6a7694674fae68,
        0x3f691e9c6f90c2fc,
        0x3f652b82b7712586,
        0x3f621af2e5aec5bb,
        0x3f6023fa29e7da0e,
        0x3f5dd9dee5494382,
        0x3f5ca208d92e29ed,
        0x3f5c94a491805670,
        0x3f5c49ed63116a93,
        0x3f5a42ce363413d2,
        0x3f575268e6776c86,
        0x3f546108848f190c,
        0x3f520e13b416eb5f,
        0x3f4ff9ca93af77a2,
        0x3f4d48d775cb27e0,
        0x3f4b1e378076ba1e,
        0x3f471f9d78a9d83d,
        0x3f43d1829fee00c7,
        0x3f42165edd571886,
        0x3f4162a732ee09e7,
        0x3f44accf97e7ffac,
        0x3f6295aca7711422,
        0x3f648fdc3ecb96e5,
        0x3f45546f32a4c0da,
    ];
    let mut e = fig9();
    e.plant.friction_model = FrictionModel::Sampled;
    let got = xe(&run_with(&e, &mut NoObserver));
    assert_eq!(got.len(), EARLIER.len());
    for (k, (&g, &bits)) in got.iter().zip(&EARLIER).enumerate() {
        let earlier = f64::from_bits(bits);
        assert!((g - earlier).abs() <= 1e-9 * earlier.abs(), "iteration {k}: {g:e} vs the earlier {earlier:e}");
    }
}

/// Smooth friction (tanh) and no Coulomb term are integrated as before whatever the friction model.
#[test]
fn the_friction_model_only_matters_for_the_exact_sign() {
    for (coulomb, eps) in [(0.5, 0.01), (0.0, 0.0)] {
        let mut a = fig9();
        a.simulation.iterations = 3;
        a.plant.coulomb_friction_n = coulomb;
        a.plant.coulomb_smoothing_m_s = eps;
        let mut b = a;
        b.plant.friction_model = FrictionModel::Sampled;
        let bits = |e: &CartPoleExperiment| {
            xe(&run_with(e, &mut NoObserver)).into_iter().map(f64::to_bits).collect::<Vec<_>>()
        };
        assert_eq!(bits(&a), bits(&b), "F_c = {coulomb}, eps = {eps}");
    }
}

/// The held-cart dynamics against the free equation (2): with the friction equal to the holding force R,
/// the vector field gives x_c'' = 0 and theta'' = (g/l) sin(theta), the stuck derivative.
#[test]
fn the_holding_force_makes_the_free_equation_hold_the_cart() {
    for p in [CartPoleParameters::PAPER, CartPoleParameters::PAPER.scaled(1.3, 0.7, 1.3)] {
        let plant = CartPole::new(p, InputDisturbance::sine(0.5, 1.0).unwrap(), Friction::new(0.5, 0.05, 0.0).unwrap())
            .unwrap();
        for &(t, x, th, thd, u) in &[
            (0.1, 0.0, 0.3, -1.2, 2.0),
            (0.7, 0.2, -1.0, 0.5, -3.0),
            (1.3, -0.1, 2.5, 4.0, 0.7),
            (0.0, 0.0, 0.0, 0.0, 0.0),
        ] {
            let z = Vector4::new(x, 0.0, th, thd);
            let r = plant.holding_force_n(t, z.as_slice(), &[u]);
            let free = p.vector_field(&z, u + plant.disturbance().force_n(t) - r);
            let mut stuck = [0.0; 4];
            plant.stuck_derivative(t, z.as_slice(), &[u], &mut stuck);
            assert!(free[1].abs() < 1e-12, "x_c'' = {}", free[1]);
            assert!((free[3] - stuck[3]).abs() < 1e-12, "theta'' {} vs {}", free[3], stuck[3]);
            assert!((stuck[3] - p.gravity_m_s2 / p.pendulum_length_m * th.sin()).abs() < 1e-12);
            assert_eq!((stuck[0], stuck[1], stuck[2]), (0.0, 0.0, thd));
            // The sliding field with the friction's sign is eq. (2) with F_c sgn(v) + b v off v = 0.
            let moving = Vector4::new(x, 0.3, th, thd);
            let mut slide = [0.0; 4];
            plant.sliding_derivative(t, moving.as_slice(), &[u], 1.0, &mut slide);
            assert!((Vector4::from(slide) - plant.derivative(t, &moving, u)).amax() < 1e-12);
        }
    }
}

/// Stuck for good (F_c = 100 N): the cart does not move at all and the pendulum swings on a fixed pivot,
/// conserving m_p l^2 theta'^2 / 2 + m_p g l cos(theta); the holding force stays below F_c.
#[test]
fn a_stuck_cart_holds_a_swinging_pendulum() {
    let p = CartPoleParameters::PAPER;
    let plant =
        CartPole::new(p, InputDisturbance::sine(0.5, 1.0).unwrap(), Friction::new(100.0, 0.05, 0.0).unwrap()).unwrap();
    let energy = |z: &Vector4<f64>| {
        let (m_p, g, l) = (p.pendulum_mass_kg, p.gravity_m_s2, p.pendulum_length_m);
        0.5 * m_p * l * l * z[3] * z[3] + m_p * g * l * z[2].cos()
    };
    let mut z = Vector4::new(0.05, 0.0, 1.0, 0.0);
    let e0 = energy(&z);
    let mut contact = CoulombState::default();
    let h = 1e-3;
    for i in 0..5000 {
        let t = i as f64 * h;
        z = plant.advance(t, &z, 1.0, h, &mut contact);
        assert_eq!(contact.mode, CoulombMode::Stuck);
        assert!(plant.holding_force_n(t + h, z.as_slice(), &[1.0]).abs() < 100.0);
    }
    assert_eq!((z[0], z[1]), (0.05, 0.0));
    let drift = (energy(&z) - e0).abs() / (p.pendulum_mass_kg * p.gravity_m_s2 * p.pendulum_length_m);
    assert!(drift < 1e-9, "pendulum energy drift {drift:e}");
}

/// Work-energy balance along an open-loop stick-slip motion (hanging pendulum, u = 0.2 N, d(t) = 0.8
/// sin(2 pi t) N, F_c = 0.5 N, b = 0.05 N s/m, 4 s): the change of the plant's energy equals the work of
/// u + d - F_fr over the cart's displacement, friction doing no work while the cart is stuck.
#[test]
fn energy_balance_holds_through_stick_and_slip() {
    let p = CartPoleParameters::PAPER;
    let friction = Friction::new(0.5, 0.05, 0.0).unwrap();
    let plant = CartPole::new(p, InputDisturbance::sine(0.8, 1.0).unwrap(), friction).unwrap();
    let u = 0.2;
    let h = 1e-4;
    let mut z = Vector4::new(0.0, 0.0, std::f64::consts::PI + 0.3, 0.0);
    let e0 = p.energy_j(&z);
    let mut contact = CoulombState::default();
    let power = |t: f64, z: &Vector4<f64>| {
        let f = u + plant.disturbance().force_n(t) - friction.force_n(z[1]);
        f * z[1]
    };
    let (mut work, mut stuck_steps, mut switches) = (0.0, 0, 0);
    let mut last_mode = contact.mode;
    for i in 0..40_000 {
        let t = i as f64 * h;
        let p0 = power(t, &z);
        z = plant.advance(t, &z, u, h, &mut contact);
        work += 0.5 * h * (p0 + power(t + h, &z));
        if contact.mode == CoulombMode::Stuck {
            stuck_steps += 1;
        }
        if contact.mode != last_mode {
            switches += 1;
        }
        last_mode = contact.mode;
    }
    let change = p.energy_j(&z) - e0;
    println!(
        "energy balance: dE = {change:.6e} J, work = {work:.6e} J; stuck {stuck_steps} of 40000 steps, {switches} mode changes"
    );
    assert!(stuck_steps > 1000 && switches >= 4, "the motion must both stick and slip");
    assert!(work.abs() > 1e-3);
    // The trapezoid rule over kinks at the switches: ~1e-8 J here.
    assert!((change - work).abs() < 1e-6 * work.abs().max(1e-3), "dE {change:e} vs work {work:e}");
}

/// The switched integration converges at the order of RK4 in the step: one period of the plant under the
/// input the closed loop applied (held over each 1 ms sample), replayed with 1, 2 and 64 steps per sample.
#[test]
fn switched_integration_converges_in_the_step() {
    let mut e = fig9();
    e.simulation.iterations = 4;
    let sim = e.simulation().unwrap();
    let plant = *sim.plant();
    // The inputs of the recorded period of iteration 3.
    struct Keep(Vec<f64>, Vec<f64>);
    impl Observer for Keep {
        fn observe_iteration(&mut self, r: &IterationRecord<'_>) {
            self.0 = r.period.control.clone();
            self.1 = r.period.state(0).to_vec();
        }
    }
    let mut keep = Keep(Vec::new(), Vec::new());
    run_with(&e, &mut keep);
    let (controls, z0) = (keep.0, Vector4::from_column_slice(&keep.1));
    let h = 1e-3;
    let replay = |substeps: usize| {
        let hs = h / substeps as f64;
        let mut z = z0;
        let mut contact = CoulombState::default();
        let mut states = Vec::with_capacity(controls.len());
        for (i, &u) in controls.iter().enumerate() {
            for s in 0..substeps {
                z = plant.advance(i as f64 * h + s as f64 * hs, &z, u, hs, &mut contact);
            }
            states.push(z);
        }
        states
    };
    let (one, two, fine) = (replay(1), replay(2), replay(64));
    // Only the first half second: the open-loop plant is unstable and amplifies any difference later.
    let err = |a: &[Vector4<f64>]| a.iter().zip(&fine).take(500).map(|(a, b)| (a - b).amax()).fold(0.0, f64::max);
    let (e1, e2) = (err(&one), err(&two));
    println!("switched replay against 64 substeps, first 0.5 s: h {e1:.3e}, h/2 {e2:.3e}, ratio {:.1}", e1 / e2);
    assert!(e1 < 1e-8, "{e1:e}");
    assert!(e1 / e2 > 6.0, "ratio {}", e1 / e2);
}

#[test]
fn substeps_are_validated() {
    for bad in [0, MAX_SUBSTEPS + 1] {
        let mut e = fig9();
        e.simulation.substeps = bad;
        let err = e.validate().unwrap_err();
        assert!(matches!(err, Error::Input(InputError::InvalidParameter { name: "substeps", .. })), "{err}");
    }
}

/// Switches per integration step in the Fig. 9 nominal run (every recorded period replayed under its own
/// held inputs): measured 249 switches in the 30 periods, at most 1 in a step; far from the cap `plant::MAX_EVENTS_PER_STEP` that bounds a grazing force.
#[test]
fn switches_per_step_stay_far_below_the_cap() {
    struct Periods(Vec<(Vec<f64>, Vec<f64>, f64)>);
    impl Observer for Periods {
        fn observe_iteration(&mut self, r: &IterationRecord<'_>) {
            self.0.push((r.period.control.clone(), r.period.state(0).to_vec(), r.period.start_time_s));
        }
    }
    let e = fig9();
    let plant = e.true_plant().unwrap();
    let mut periods = Periods(Vec::new());
    run_with(&e, &mut periods);
    let h = e.simulation.step_s;
    let (mut worst, mut total) = (0, 0);
    for (controls, z0, t0) in &periods.0 {
        let mut z = z0.clone();
        let mut contact = CoulombState::default();
        for (i, &u) in controls.iter().enumerate() {
            let events = switched_coulomb_step(&plant, t0 + i as f64 * h, &mut z, &[u], h, &mut contact);
            worst = worst.max(events);
            total += events;
        }
    }
    println!("switches: {total} in {} recorded periods, at most {worst} in one step", periods.0.len());
    assert!(worst <= 2, "{worst} switches in one step (cap {})", nmp_ilc::plant::MAX_EVENTS_PER_STEP);
    assert!(total >= periods.0.len(), "the cart sticks and slips in every period: {total}");
}

/// The switched step on slices allocates nothing once its buffers are sized (the first step): a stuck,
/// breakaway and sliding run of the Fig. 9 cart on this thread's counter.
#[test]
fn the_switched_step_allocates_nothing_after_the_first() {
    let plant = CartPole::new(
        CartPoleParameters::PAPER,
        InputDisturbance::sine(0.5, 1.0).unwrap(),
        Friction::new(0.5, 0.05, 0.0).unwrap(),
    )
    .unwrap();
    let (h, mut z, mut contact) = (1e-3, [0.0; 4], CoulombState::default());
    let mut events = switched_coulomb_step(&plant, 0.0, &mut z, &[0.0], h, &mut contact);
    let before = allocations();
    for i in 1..3000 {
        let t = i as f64 * h;
        events += switched_coulomb_step(&plant, t, &mut z, &[0.8 * (3.0 * t).sin()], h, &mut contact);
    }
    assert_eq!(allocations() - before, 0, "allocations in 2999 switched steps");
    assert!(events >= 2, "the cart stuck and slipped: {events} switches");
}

/// Exact Coulomb friction on a coordinate of any mass-matrix plant: eq. (2) written in the equations format
/// with `F_c sgn(x')` on x (`with_coulomb_friction`, switched) and the Fig. 9 disturbance and viscous term in
/// its forces sticks, breaks away and slides as the hand-written cart-pole (`CartPole`'s contact) under the
/// same input, through the simulated plant's event hook: states equal to 1e-9 over 4 s of stick-slip. A
/// first-order plant, an unknown coordinate and a bad level are refused naming the key.
#[test]
fn coulomb_friction_on_a_coordinate_of_an_equations_plant_is_the_cart_poles() {
    let sigma = CartPoleParameters::PAPER;
    let spec = EquationsSpec {
        disturbance: Some(vec!["0.5*sin(2*pi*t) - 0.05*x_dot".into(), "0".into()]),
        ..EquationsSpec::cart_pole(&sigma)
    };
    let equations = EquationsPlant::new(&spec, "plant", true)
        .unwrap()
        .with_coulomb_friction("x", 0.5, FrictionModel::Switched)
        .unwrap();
    assert_eq!(equations.coulomb_friction(), Some(("x", 0.5)));
    let hand = CartPole::new(sigma, InputDisturbance::sine(0.5, 1.0).unwrap(), Friction::new(0.5, 0.05, 0.0).unwrap())
        .unwrap();
    let h = 1e-3;
    // One switched step of each from the same state ([x, theta, x', theta'] for the equations, [x, x', theta,
    // theta'] by hand), every step of a 4 s stick-slip run: the loop's own sensitivity (while the cart is stuck
    // the pendulum is unstable, e^(q1 t)) does not enter.
    let (mut zb, mut cb, mut wb) = (vec![0.0, 0.0, 0.02, 0.0], CoulombState::default(), Workspace::default());
    let (mut ca, mut wa) = (CoulombState::default(), Workspace::default());
    let (mut at_rest, mut worst) = (0, 0.0f64);
    for i in 0..4000u64 {
        let t = i as f64 * h;
        // The paper design's feedback on the state and a push of the size of the Coulomb level.
        let k = [137.8, 79.76547375818006, 226.97500951354908, 42.89992373855677];
        let u = 0.8 * (3.0 * t).sin() + k.iter().zip(&zb).map(|(k, z)| k * z).sum::<f64>();
        let mut za = vec![zb[0], zb[2], zb[1], zb[3]];
        assert!(equations.switched_step(t, &mut za, &[u], h, &mut ca, &mut wa));
        assert!(hand.switched_step(t, &mut zb, &[u], h, &mut cb, &mut wb));
        for (p, q) in [(0, 0), (1, 2), (2, 1), (3, 3)] {
            worst = worst.max((za[p] - zb[q]).abs());
        }
        assert_eq!(ca.mode, cb.mode, "t = {t}: the contact modes differ");
        if zb[1] == 0.0 {
            at_rest += 1;
        }
    }
    eprintln!("equations vs hand-written stick-slip: largest one-step difference {worst:e}, {at_rest} samples at rest");
    assert!(worst <= 1e-14, "{worst:e}");
    assert!(at_rest > 100, "the cart stuck for {at_rest} samples");

    let first_order = EquationsSpec {
        form: EquationsForm::FirstOrder { states: vec!["x".into()], derivatives: vec!["u - x".into()] },
        parameters: Vec::new(),
        disturbance: None,
        inputs: vec!["u".into()],
        outputs: vec!["x".into()],
        output_names: Vec::new(),
        excursion: Vec::new(),
    };
    let plant = EquationsPlant::new(&first_order, "plant", true).unwrap();
    let err = plant.with_coulomb_friction("x", 0.5, FrictionModel::Switched).unwrap_err().to_string();
    assert!(err.contains("coulomb_friction") && err.contains("mass-matrix form"), "{err}");
    let plant = EquationsPlant::new(&spec, "plant", true).unwrap();
    let err = plant.clone().with_coulomb_friction("y", 0.5, FrictionModel::Switched).unwrap_err().to_string();
    assert!(err.contains("\"y\" is not a coordinate") && err.contains("x, theta"), "{err}");
    let err = plant.with_coulomb_friction("theta", -1.0, FrictionModel::Switched).unwrap_err().to_string();
    assert!(err.contains("coulomb_friction level") && err.contains("-1"), "{err}");
}
