//! The paper's nominal experiment through the library alone, printing ||x_e||_T per iteration.
//! `cargo run --release -p nmp-ilc --example paper`
use nalgebra::Vector4;
use nmp_ilc::*;

fn main() -> Result<()> {
    let sigma = CartPoleParameters::PAPER;
    let plant = CartPole::new(sigma, InputDisturbance::NONE, Friction::NONE)?;
    let controller = StateFeedbackController::new(CartPoleNormalForm::new(sigma, 10.0)?, 10.0)?;
    let design = *controller.feedback();
    let reference = PeriodicReference::new(ReferenceShape::SCurve, 2.0, 0.1, 0.5)?;
    let z0 = Vector4::new(0.13, -0.13, -0.1, 0.2);
    let sim = ClosedLoopSimulation::new(plant, controller, &reference, z0, SimulationSettings::default())?;
    let mut ilc = LearningLoop::new(
        sim,
        design.inversion(),
        PaperLaw::new(-8.0)?,
        (design.b0(), design.rho()),
        LoopSettings::default(),
    )?;
    let t = std::time::Instant::now();
    let report = ilc.run(&mut NoObserver);
    let dt = t.elapsed();
    for m in &report.iterations {
        println!("{:3} {:.3e} {:.3e} {:.3e} {:.3}", m.iteration, m.xe_rms_m, m.ye_rms, m.theta_max_rad, m.u_max_n);
    }
    println!("stop: {:?}; {:?}", report.stop, dt);
    Ok(())
}
