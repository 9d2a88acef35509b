//! The paper preset end to end (30 iterations, 90 periods, 180 000 RK4 steps at 1 ms) and one period.
//! `cargo bench -p nmp-ilc --bench paper`
use std::hint::black_box;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use nmp_ilc::{CartPoleExperiment, NoObserver, PeriodRecord, RepetitiveProcess};

fn paper_preset(c: &mut Criterion) {
    let experiment = CartPoleExperiment::paper();
    let mut group = c.benchmark_group("paper");
    group.sample_size(20);
    group.bench_function("full preset (30 iterations)", |b| {
        b.iter(|| {
            let report = experiment.run(&mut NoObserver).expect("valid preset");
            black_box(report.final_error_rms())
        })
    });
    group.bench_function("one period (2000 steps)", |b| {
        // Each sample starts from z0: a simulation left running with v = 0 decays into subnormal numbers,
        // which would measure the floating-point unit's slow path instead of the integrator.
        let sim = experiment.simulation().expect("valid preset");
        let v = vec![0.0; sim.samples_per_period()];
        let mut record = PeriodRecord::with_capacity(v.len(), 4);
        b.iter_batched_ref(
            || sim.clone(),
            |sim| {
                sim.run_period(black_box(&v), &mut record).expect("stays upright");
                black_box(record.tracking_error[0])
            },
            BatchSize::SmallInput,
        )
    });
    group.finish();
}

criterion_group!(benches, paper_preset);
criterion_main!(benches);
