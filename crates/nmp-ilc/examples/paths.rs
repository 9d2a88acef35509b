//! Runs the paper preset once through each path (hand-written, Rust `SmoothPlant`, equations): for
//! `valgrind --tool=callgrind` (then `callgrind_annotate --inclusive=yes`, lines `paths::run_*`), which counts instructions whatever the load.
use nmp_ilc::*;

#[inline(never)]
fn run_hand() -> f64 {
    CartPoleExperiment::paper().run(&mut NoObserver).expect("valid").final_xe_rms_m().unwrap_or(f64::NAN)
}

#[inline(never)]
fn run_general<P: SmoothPlant>(e: &GeneralExperiment<P, P>) -> f64 {
    let r = e.run_with_law(&LawSpec::default(), InitialFeedforward::Zero, &mut NoObserver).expect("valid");
    r.final_xe_rms_m().unwrap_or(f64::NAN)
}

#[inline(never)]
fn run_rust(e: &GeneralExperiment<CartPoleParameters, CartPoleParameters>) -> f64 {
    run_general(e)
}

#[inline(never)]
fn run_equations(e: &GeneralExperiment<EquationsPlant, EquationsPlant>) -> f64 {
    run_general(e)
}

fn main() -> Result<()> {
    let sigma = CartPoleParameters::PAPER;
    let rust = GeneralExperiment::paper_with(sigma, sigma, vec![0.13, -0.13, -0.1, 0.2]);
    let plant = EquationsPlant::new(&EquationsSpec::cart_pole(&sigma), "plant", true)?;
    let eq = GeneralExperiment::paper_with(plant.clone(), plant, vec![0.13, -0.1, -0.13, 0.2]);
    println!("hand {:.6e}", run_hand());
    println!("rust {:.6e}", run_rust(&rust));
    println!("equations {:.6e}", run_equations(&eq));
    Ok(())
}
