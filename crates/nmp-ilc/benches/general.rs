//! The paper preset through the general path: the cart-pole written in Rust (`SmoothPlant`) and written in
//! the equations format (compiled expressions), against the hand-written path of `benches/paper.rs`.
//! `cargo bench -p nmp-ilc --bench general`
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nmp_ilc::experiment::{ReferenceSpec, SimulationSpec};
use nmp_ilc::{
    CartPoleExperiment, CartPoleParameters, EquationsForm, EquationsPlant, EquationsSpec, GeneralExperiment,
    InitialFeedforward, LawSpec, NoObserver, SmoothPlant,
};
use num_complex::Complex64;

fn general<P: SmoothPlant>(plant: P, initial_state: Vec<f64>) -> GeneralExperiment<P, P> {
    let paper = CartPoleExperiment::paper();
    GeneralExperiment {
        model: plant.clone(),
        plant,
        initial_state,
        equilibrium_state: vec![0.0; 4],
        equilibrium_input: 0.0,
        output_poles: vec![Complex64::new(-10.0, 0.0)],
        rho: 10.0,
        learning_gain: -8.0,
        wait_periods: 2,
        reference: ReferenceSpec { ..paper.reference },
        simulation: SimulationSpec { ..paper.simulation },
    }
}

fn equations() -> EquationsPlant {
    let s = |v: &str| v.to_string();
    let spec = EquationsSpec {
        form: EquationsForm::MassMatrix {
            coordinates: vec![s("x"), s("theta")],
            velocities: vec![s("x_dot"), s("theta_dot")],
            mass_matrix: vec![vec![s("m_c + m_p"), s("m_p*l*cos(theta)")], vec![s("m_p*l*cos(theta)"), s("m_p*l^2")]],
            forces: vec![s("u + m_p*l*theta_dot^2*sin(theta)"), s("m_p*g*l*sin(theta)")],
        },
        parameters: vec![(s("m_c"), 1.378), (s("m_p"), 0.051), (s("l"), 0.352), (s("g"), 9.81)],
        disturbance: None,
        output: s("x"),
        excursion: vec![s("theta")],
    };
    EquationsPlant::new(&spec, "plant", true).expect("valid equations")
}

fn general_path(c: &mut Criterion) {
    let mut group = c.benchmark_group("general");
    group.sample_size(10);
    let hand = CartPoleExperiment::paper();
    group.bench_function("hand-written cart-pole (30 iterations)", |b| {
        b.iter(|| black_box(hand.run(&mut NoObserver).expect("valid").final_xe_rms_m()))
    });
    let rust = general(CartPoleParameters::PAPER, vec![0.13, -0.13, -0.1, 0.2]);
    group.bench_function("Rust SmoothPlant cart-pole (30 iterations)", |b| {
        b.iter(|| {
            let r = rust.run_with_law(&LawSpec::default(), InitialFeedforward::Zero, &mut NoObserver).expect("valid");
            black_box(r.final_xe_rms_m())
        })
    });
    let eq = general(equations(), vec![0.13, -0.1, -0.13, 0.2]);
    group.bench_function("equations cart-pole (30 iterations)", |b| {
        b.iter(|| {
            let r = eq.run_with_law(&LawSpec::default(), InitialFeedforward::Zero, &mut NoObserver).expect("valid");
            black_box(r.final_xe_rms_m())
        })
    });
    group.finish();
}

criterion_group!(benches, general_path);
criterion_main!(benches);
