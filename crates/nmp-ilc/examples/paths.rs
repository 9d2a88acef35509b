//! Runs the paper preset once through each path (hand-written, Rust `SmoothPlant`, equations): for
//! `valgrind --tool=callgrind` (then `callgrind_annotate --inclusive=yes`, lines `paths::run_*`), which counts instructions whatever the load.
use nmp_ilc::experiment::{ReferenceSpec, SimulationSpec};
use nmp_ilc::*;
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
    let rust = general(CartPoleParameters::PAPER, vec![0.13, -0.13, -0.1, 0.2]);
    let eq = general(EquationsPlant::new(&spec, "plant", true)?, vec![0.13, -0.1, -0.13, 0.2]);
    println!("hand {:.6e}", run_hand());
    println!("rust {:.6e}", run_rust(&rust));
    println!("equations {:.6e}", run_equations(&eq));
    Ok(())
}
