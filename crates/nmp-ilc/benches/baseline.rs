//! Baselines for the paper on the one stack, independent of the library's types (they stay valid while the
//! library is rewritten): the bare loop (RK4 of eq. (2) under a fixed linear feedback, 180 000 steps at
//! 1 ms, no records, no learning) and a frozen copy of today's paper path (`frozen_paper`, 30 iterations),
//! checked against the committed `crates/nmp-ilc-cli/tests/data/frozen/run/paper-iterations.csv` before
//! it is timed.
//! The third function times the paper on the one stack (the general path) against both.
//! `cargo bench -p nmp-ilc --bench baseline`
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};

mod bare_loop;
mod frozen_paper;

use bare_loop::{BARE_BLOCK_STEPS, BARE_GAIN, bare_loop};
use frozen_paper::{PAPER, STEP_S, dot4, rk4_step, vector_field};

/// The committed per-iteration results of today's library path (`run --preset paper`).
const FROZEN_CSV: &str = "../nmp-ilc-cli/tests/data/frozen/run/paper-iterations.csv";

/// Largest relative difference allowed between the frozen copy and the committed CSV.
const TOLERANCE: f64 = 1e-9;

/// The committed CSV's rows: for each iteration, the columns named by [`frozen_paper::Metrics::NAMES`].
fn frozen_rows() -> Vec<[f64; 8]> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(FROZEN_CSV);
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("baseline: cannot read the frozen paper results {}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let columns = frozen_paper::Metrics::NAMES.map(|name| {
        header
            .iter()
            .position(|c| *c == name)
            .unwrap_or_else(|| panic!("baseline: no column {name} in {} (header {header:?})", path.display()))
    });
    lines
        .filter(|l| !l.trim().is_empty())
        .enumerate()
        .map(|(row, line)| {
            let fields: Vec<&str> = line.split(',').collect();
            columns.map(|c| {
                let field = fields.get(c).copied().unwrap_or_default();
                field.parse().unwrap_or_else(|e| {
                    panic!("baseline: row {row} of {}: {field:?} is not a number: {e}", path.display())
                })
            })
        })
        .collect()
}

/// |got - want| / |want| (0 when both are 0).
fn relative_difference(got: f64, want: f64) -> f64 {
    (got - want).abs() / want.abs().max(f64::MIN_POSITIVE)
}

/// Runs the frozen copy once and checks its ||x_e||_T per iteration against the committed CSV to
/// [`TOLERANCE`] (panics otherwise); prints the largest relative difference of ||x_e||_T and of every column.
fn check_frozen_copy() {
    let report = frozen_paper::run();
    if let Some(stop) = report.stop {
        panic!("baseline: the frozen paper path stopped early: {stop}");
    }
    let expected = frozen_rows();
    assert_eq!(
        report.iterations.len(),
        expected.len(),
        "baseline: the frozen copy ran {} iterations, {FROZEN_CSV} has {} rows",
        report.iterations.len(),
        expected.len()
    );
    let (mut worst_xe, mut worst_any): (f64, f64) = (0.0, 0.0);
    for (k, (m, want)) in report.iterations.iter().zip(&expected).enumerate() {
        let got = m.values();
        let relative = relative_difference(got[0], want[0]);
        assert!(
            relative <= TOLERANCE,
            "baseline: the frozen copy disagrees with {FROZEN_CSV} at iteration {k}: xe_rms_m {} vs {} \
             (relative {relative:.3e} > {TOLERANCE:e}); the copy no longer computes today's paper path",
            got[0],
            want[0]
        );
        worst_xe = worst_xe.max(relative);
        worst_any = got.iter().zip(want).fold(worst_any, |w, (&g, &e)| w.max(relative_difference(g, e)));
    }
    let (first, last) = (&report.iterations[0], &report.iterations[expected.len() - 1]);
    println!(
        "baseline: frozen paper path vs {FROZEN_CSV}, {} iterations: largest relative difference {worst_xe:.3e} \
         in xe_rms_m, {worst_any:.3e} over all {} columns; ||x_e||_T {:.6e} -> {:.6e} m, final z {:?}",
        expected.len(),
        frozen_paper::Metrics::NAMES.len(),
        first.xe_rms_m,
        last.xe_rms_m,
        report.final_state
    );
}

/// Checks the bare loop's gain is the paper design's on the state and that the loop stays bounded.
fn check_bare_loop() {
    let design = frozen_paper::Design::new(&PAPER, frozen_paper::C0, frozen_paper::RHO);
    let k = design.gain_on_state();
    for (j, (&got, &want)) in k.iter().zip(&BARE_GAIN).enumerate() {
        assert!(
            (got - want).abs() <= 1e-9 * want.abs(),
            "baseline: the bare loop's gain k[{j}] = {want} is not the design's K^T D(xTz)(0) = {got}"
        );
    }
    let z0 = frozen_paper::INITIAL_STATE;
    let mut z = z0;
    let mut largest: f64 = 0.0;
    for _ in 0..BARE_BLOCK_STEPS {
        let u = dot4(&BARE_GAIN, &z);
        z = rk4_step(|z| vector_field(&PAPER, z, u), &z, STEP_S);
        largest = largest.max(z[2].abs());
    }
    let norm = z.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(
        largest < frozen_paper::MAX_ANGLE_RAD && norm < 1e-6 && norm > 1e-300,
        "baseline: the bare loop is not a bounded, decaying loop (max |theta| {largest}, |z(6 s)| {norm})"
    );
    println!("baseline: bare loop u = k . z, k = {BARE_GAIN:?}: max |theta| {largest:.4} rad, |z(6 s)| {norm:.3e}");
}

fn baseline(c: &mut Criterion) {
    check_bare_loop();
    check_frozen_copy();
    let mut group = c.benchmark_group("baseline");
    group.sample_size(20);
    group.bench_function("bare loop (180000 RK4 steps)", |b| {
        b.iter(|| bare_loop(black_box(&PAPER), black_box(&BARE_GAIN), black_box(&frozen_paper::INITIAL_STATE)))
    });
    group.bench_function("frozen paper path (30 iterations)", |b| {
        b.iter(|| black_box(frozen_paper::run().final_xe_rms_m()))
    });
    // The paper on the one stack: the general path with the nominal cart-pole in the paper's coordinates
    // (tests/one_stack.rs holds its results to the frozen ones).
    let sigma = nmp_ilc::CartPoleParameters::PAPER;
    let plant = nmp_ilc::CartPole::new(sigma, nmp_ilc::InputDisturbance::NONE, nmp_ilc::Friction::NONE).expect("valid");
    let model = nmp_ilc::CartPoleModel::new(sigma, frozen_paper::C0).expect("valid");
    let general = nmp_ilc::GeneralExperiment::paper_with(plant, model, frozen_paper::INITIAL_STATE.to_vec());
    let (law, zero) = (nmp_ilc::LawSpec::default(), nmp_ilc::InitialFeedforward::Zero);
    group.bench_function("paper on the general path (30 iterations)", |b| {
        b.iter(|| {
            let report = general.run_with_law(&law, zero.clone(), &mut nmp_ilc::NoObserver).expect("valid");
            black_box(report.final_error_rms())
        })
    });
    group.finish();
}

criterion_group!(benches, baseline);
criterion_main!(benches);
