//! Runs the paper preset through each path (hand-written, Rust `SmoothPlant`, equations, the one stack: the
//! general path in the paper's coordinates; `paths [all|bare|frozen|hand|rust|equations|one-stack] [REPEATS]`; frozen is benches/frozen_paper): for
//! `valgrind --tool=callgrind` (then `callgrind_annotate --inclusive=yes`, lines `paths::run_*`), which counts instructions whatever the load.
use nmp_ilc::*;

#[path = "../benches/frozen_paper/mod.rs"]
#[allow(dead_code)]
mod frozen_paper;

#[path = "../benches/bare_loop/mod.rs"]
#[allow(dead_code)]
mod bare_loop;

#[inline(never)]
fn run_hand() -> f64 {
    CartPoleExperiment::paper().run(&mut NoObserver).expect("valid").final_error_rms().unwrap_or(f64::NAN)
}

#[inline(never)]
fn run_general<P: SmoothPlant>(e: &GeneralExperiment<P, P>) -> f64 {
    let r = e.run_with_law(&LawSpec::default(), InitialFeedforward::Zero, &mut NoObserver).expect("valid");
    r.final_error_rms().unwrap_or(f64::NAN)
}

#[inline(never)]
fn run_rust(e: &GeneralExperiment<CartPoleParameters, CartPoleParameters>) -> f64 {
    run_general(e)
}

#[inline(never)]
fn run_one_stack(e: &GeneralExperiment<CartPole, CartPoleModel>) -> f64 {
    let r = e.run_with_law(&LawSpec::default(), InitialFeedforward::Zero, &mut NoObserver).expect("valid");
    r.final_error_rms().unwrap_or(f64::NAN)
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
    let true_plant = CartPole::new(sigma, InputDisturbance::NONE, Friction::NONE)?;
    let one = GeneralExperiment::paper_with(true_plant, CartPoleModel::new(sigma, 10.0)?, vec![0.13, -0.13, -0.1, 0.2]);
    let which = std::env::args().nth(1).unwrap_or_else(|| "all".to_string());
    let repeats: usize = std::env::args().nth(2).and_then(|a| a.parse().ok()).unwrap_or(1);
    for _ in 0..repeats {
        if matches!(which.as_str(), "all" | "bare") {
            let start = std::time::Instant::now();
            let p = &frozen_paper::PAPER;
            let total = bare_loop::bare_loop(p, &bare_loop::BARE_GAIN, &frozen_paper::INITIAL_STATE);
            println!("bare {total:.6e} in {:.1} ms", start.elapsed().as_secs_f64() * 1e3);
        }
        if matches!(which.as_str(), "all" | "frozen") {
            println!("frozen {:.6e}", frozen_paper::run().final_xe_rms_m().unwrap_or(f64::NAN));
        }
        if matches!(which.as_str(), "all" | "hand") {
            println!("hand {:.6e}", run_hand());
        }
        if matches!(which.as_str(), "all" | "rust") {
            println!("rust {:.6e}", run_rust(&rust));
        }
        if matches!(which.as_str(), "all" | "equations") {
            println!("equations {:.6e}", run_equations(&eq));
        }
        if matches!(which.as_str(), "all" | "one-stack") {
            println!("one stack {:.6e}", run_one_stack(&one));
        }
    }
    Ok(())
}
