//! The paper's nominal experiment through the library alone, printing ||x_e||_T per iteration: the true
//! cart-pole under the general controller designed on the nominal cart-pole in the paper's coordinates
//! (feedback (15), inversion (21)), the law (24) with k_l = -8.
//! `cargo run --release -p nmp-ilc --example paper`
use nmp_ilc::*;

fn main() -> Result<()> {
    let sigma = CartPoleParameters::PAPER;
    let plant = CartPole::new(sigma, InputDisturbance::NONE, Friction::NONE)?;
    let model = CartPoleModel::new(sigma, 10.0)?;
    let experiment = GeneralExperiment::paper_with(plant, model, vec![0.13, -0.13, -0.1, 0.2]);
    let mut ilc = experiment.learning_loop(PaperLaw::new(-8.0)?)?;
    let t = std::time::Instant::now();
    let report = ilc.run(&mut NoObserver);
    let dt = t.elapsed();
    for m in &report.iterations {
        println!(
            "{:3} {:.3e} {:.3e} {:.3e} {:.3}",
            m.iteration, m.error_rms, m.redefined_error_rms, m.excursion_max, m.input_max
        );
    }
    println!("stop: {:?}; {:?}", report.stop, dt);
    Ok(())
}
