//! The learning laws side by side, with the library's default parameters: the paper preset, the eight
//! +-30 % corners with disturbance and viscous friction, the same with the paper's exact Coulomb friction,
//! and the model inverse under the zero-order hold.
//! `cargo run --release -p nmp-ilc --example laws_compare`
use nmp_ilc::RunError;
use nmp_ilc::*;

fn laws() -> Vec<(String, LawSpec, InitialFeedforward)> {
    let mut v: Vec<(String, LawSpec, InitialFeedforward)> = LawSpec::ALL_NAMES
        .iter()
        .map(|n| (n.to_string(), LawSpec::from_name(n).expect("known"), InitialFeedforward::Zero))
        .collect();
    for n in ["harmonic-inverse", "harmonic-newton"] {
        v.push((format!("{n}+mi"), LawSpec::from_name(n).expect("known"), InitialFeedforward::ModelInverse));
    }
    v
}

fn corners() -> Vec<(f64, f64, f64)> {
    let mut v = Vec::new();
    for a in [0.7, 1.3] {
        for b in [0.7, 1.3] {
            for c in [0.7, 1.3] {
                v.push((a, b, c));
            }
        }
    }
    v
}

fn corner(c: (f64, f64, f64), coulomb_n: f64) -> CartPoleExperiment {
    let mut e = CartPoleExperiment::paper();
    e.plant.parameters = CartPoleParameters::PAPER.scaled(c.0, c.1, c.2);
    e.plant.disturbance_amplitude_n = 0.5;
    e.plant.disturbance_frequency_hz = 1.0;
    e.plant.viscous_friction_n_s_per_m = 0.05;
    e.plant.coulomb_friction_n = coulomb_n;
    e.plant.coulomb_smoothing_m_s = 0.0;
    e.simulation.iterations = 30;
    e
}

fn cell(r: &RunReport, threshold_m: f64) -> String {
    let fin = r.final_error_rms().unwrap_or(f64::NAN);
    let min = r.best().map_or(f64::NAN, |m| m.error_rms);
    let first = r.first_iteration_below(threshold_m).map_or("-".to_string(), |k| k.to_string());
    let stop = match &r.stop {
        Some(s) if matches!(s.error, Error::Run(RunError::LeftDesignRegion { .. })) => format!(" FELL@{}", s.iteration),
        Some(s) => format!(" STOP@{}", s.iteration),
        None => String::new(),
    };
    format!("{fin:.1e} / {min:.1e} / {first}{stop}")
}

fn table(title: &str, coulomb_n: f64, threshold_m: f64) -> Result<()> {
    println!("\n## {title}\nfinal ||x_e||_T / min / first iteration below {threshold_m:e} m (30 iterations)\n");
    let laws = laws();
    print!("| corner (m_c, m_p, l) |");
    for (n, _, _) in &laws {
        print!(" {n} |");
    }
    println!("\n|---|{}", "---|".repeat(laws.len()));
    for c in corners() {
        let e = corner(c, coulomb_n);
        print!("| ({}, {}, {}) |", c.0, c.1, c.2);
        for (_, spec, init) in &laws {
            print!(" {} |", cell(&e.run_with_law(spec, init.clone(), &mut NoObserver)?, threshold_m));
        }
        println!();
    }
    Ok(())
}

fn main() -> Result<()> {
    println!("## Paper preset: ||x_e||_T [m] per iteration\n");
    let mut e = CartPoleExperiment::paper();
    e.simulation.iterations = 30;
    for (n, spec, init) in laws() {
        let r = e.run_with_law(&spec, init, &mut NoObserver)?;
        let xs: Vec<String> = r.iterations.iter().take(11).map(|m| format!("{:.1e}", m.error_rms)).collect();
        println!(
            "{n:22} k=0..10: {}  | final {} | first <= 1e-6: {:?}",
            xs.join(" "),
            cell(&r, 1e-6),
            r.iterations.iter().find(|m| m.error_rms <= 1e-6).map(|m| m.iteration)
        );
    }
    table("Corners, disturbance 0.5 N at 1 Hz, viscous 0.05 N s/m, no Coulomb", 0.0, 1e-5)?;
    table("Corners, the same plus the paper's exact Coulomb friction 0.5 N (smoothing 0)", 0.5, 1e-5)?;

    println!("\n## Model inverse on the nominal plant: ||x_e||_T [m] under the zero-order hold\n");
    for h in [2e-3, 1e-3, 5e-4] {
        let mut e = CartPoleExperiment::paper();
        e.simulation.step_s = h;
        e.simulation.iterations = 2;
        let inverse = e.model_inverse()?;
        let mut line = format!("h = {h:e} s:");
        for rule in [HoldRule::Sample, HoldRule::Midpoint, HoldRule::Average] {
            let r = e.learning_loop(ModelInverseLaw::new(inverse.feedforward_with(rule))?)?.run(&mut NoObserver);
            line += &format!("  {rule:?} {:.2e}", r.iterations[1].error_rms);
        }
        let eta1 = inverse.desired_states().iter().fold(0.0f64, |m, x| m.max(x[1].abs()));
        println!("{line}  (fixed point: {} iterations, max |eta_1| = {eta1:.3})", inverse.iterations());
    }
    Ok(())
}
