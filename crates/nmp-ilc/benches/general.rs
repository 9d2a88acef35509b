//! The paper preset through the general path: the cart-pole written in Rust (`SmoothPlant`) and written in
//! the equations format (compiled expressions), against the hand-written path of `benches/paper.rs`.
//! `cargo bench -p nmp-ilc --bench general`
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nmp_ilc::{
    CartPoleExperiment, CartPoleParameters, EquationsPlant, EquationsSpec, GeneralExperiment, InitialFeedforward,
    LawSpec, NoObserver,
};

fn general_path(c: &mut Criterion) {
    let mut group = c.benchmark_group("general");
    group.sample_size(10);
    let hand = CartPoleExperiment::paper();
    group.bench_function("hand-written cart-pole (30 iterations)", |b| {
        b.iter(|| black_box(hand.run(&mut NoObserver).expect("valid").final_error_rms()))
    });
    let sigma = CartPoleParameters::PAPER;
    let rust = GeneralExperiment::paper_with(sigma, sigma, vec![0.13, -0.13, -0.1, 0.2]);
    group.bench_function("Rust SmoothPlant cart-pole (30 iterations)", |b| {
        b.iter(|| {
            let r = rust.run_with_law(&LawSpec::default(), InitialFeedforward::Zero, &mut NoObserver).expect("valid");
            black_box(r.final_error_rms())
        })
    });
    let plant = EquationsPlant::new(&EquationsSpec::cart_pole(&sigma), "plant", true).expect("valid equations");
    let eq = GeneralExperiment::paper_with(plant.clone(), plant, vec![0.13, -0.1, -0.13, 0.2]);
    group.bench_function("equations cart-pole (30 iterations)", |b| {
        b.iter(|| {
            let r = eq.run_with_law(&LawSpec::default(), InitialFeedforward::Zero, &mut NoObserver).expect("valid");
            black_box(r.final_error_rms())
        })
    });
    group.finish();
}

criterion_group!(benches, general_path);
criterion_main!(benches);
