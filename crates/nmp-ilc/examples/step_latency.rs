//! The latency of `LearningController::step`: median, p99.9 and maximum over 30 iterations of the `paper`
//! experiment, with the `paper` and `harmonic-newton` laws, in synchronous and real-time mode. The plant is
//! the simulated cart-pole (its integration is not timed). On a non-real-time OS the maximum measures
//! preemption as much as the code.
//!
//! `cargo run --release -p nmp-ilc --example step_latency`

use std::time::Instant;

use nmp_ilc::{
    CartPoleExperiment, InitialFeedforward, LawSpec, LearningController, LearningLaw, SampledController, SampledPlant,
    StableInversion,
};

fn percentile(sorted: &[u64], p: f64) -> u64 {
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

fn measure<C: SampledController, L: LearningLaw, I: StableInversion>(
    mut controller: LearningController<C, L, I>,
    plant: &mut dyn SampledPlant,
    capacity: usize,
) -> (Vec<u64>, Vec<u64>) {
    let mut latencies = Vec::with_capacity(capacity);
    let mut updates = Vec::with_capacity(64);
    let mut sample = 0u64;
    while controller.is_learning() && latencies.len() < capacity {
        let done = controller.iteration();
        let start = Instant::now();
        controller.step(plant.measurement()).expect("stays in the design region");
        let ns = start.elapsed().as_nanos() as u64;
        latencies.push(ns);
        if controller.iteration() > done {
            updates.push(ns); // the step in which an iteration completed (synchronous: it ran the update)
        }
        plant.hold(sample, controller.last_control()).expect("integrates");
        sample += 1;
    }
    updates.sort_unstable();
    (latencies, updates)
}

fn main() -> Result<(), nmp_ilc::Error> {
    let e = CartPoleExperiment::paper();
    let per_iteration = (e.controller.wait_periods + 1) * 2000;
    println!(
        "step latency over {} iterations of `paper` ({} steps each, h = 1 ms)",
        e.simulation.iterations, per_iteration
    );
    println!(
        "{:<16} {:<12} {:>8} {:>10} {:>10} {:>10} {:>10} {:>16}",
        "law", "mode", "steps", "median_us", "p99.9_us", "p99.99_us", "max_us", "boundary_med_us"
    );
    for name in ["paper", "harmonic-newton"] {
        for real_time in [false, true] {
            let spec = LawSpec::from_name(name).expect("a law");
            let law: Box<dyn LearningLaw + Send> = e.build_law(&spec, InitialFeedforward::Zero)?;
            let mut controller = e.learning_controller(law)?;
            if real_time {
                controller = controller.real_time()?;
            }
            let mut plant = e.simulated_plant()?;
            // Real time: late periods add to the n_k + 1 per iteration.
            let capacity = e.simulation.iterations * per_iteration * 4;
            let (mut latencies, updates) = measure(controller, &mut plant, capacity);
            latencies.sort_unstable();
            let us = |ns: u64| ns as f64 / 1e3;
            println!(
                "{:<16} {:<12} {:>8} {:>10.3} {:>10.3} {:>10.3} {:>10.1} {:>16.1}",
                name,
                if real_time { "real-time" } else { "synchronous" },
                latencies.len(),
                us(percentile(&latencies, 0.5)),
                us(percentile(&latencies, 0.999)),
                us(percentile(&latencies, 0.9999)),
                us(*latencies.last().unwrap_or(&0)),
                us(updates.get(updates.len() / 2).copied().unwrap_or(0)),
            );
        }
    }
    Ok(())
}
