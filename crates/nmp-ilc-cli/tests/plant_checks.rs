//! Equations plants refused at load (exit 2, nothing written) or stopped with the cause named (exit 3):
//! too many inputs, non-finite excursions and disturbances, non-finite states, the expression that fails at
//! the equilibrium, the input in the mass matrix.

mod common;
use common::{run, text, write};

/// `x_i' = -x_i + u_i`, i = 1 ..= m, tracked outputs x_i.
fn diagonal(m: usize) -> String {
    let list = |f: &dyn Fn(usize) -> String| (1..=m).map(|i| format!("\"{}\"", f(i))).collect::<Vec<_>>().join(", ");
    format!(
        "[plant]\nmodel = \"equations\"\nstates = [{}]\nderivatives = [{}]\ninputs = [{}]\noutputs = [{}]\n\
         excursion = [\"x1\"]\ninitial_state = [{}]\nequilibrium_input = [{}]\n[controller]\nrho = 2.0\n\
         learning_rate = -2.0\n[reference]\nshape = \"s-curve\"\nperiod_s = 10.0\npeak_to_peak_m = 1.0\n\
         transition_s = 2.0\n[simulation]\nstep_s = 0.05\nmax_angle_rad = 1e6\n",
        list(&|i| format!("x{i}")),
        list(&|i| format!("-x{i} + u{i}")),
        list(&|i| format!("u{i}")),
        list(&|i| format!("x{i}")),
        vec!["0.0"; m].join(", "),
        vec!["0.0"; m].join(", "),
    )
}

/// Runs `command` on the config `body` and asserts exit 2 naming every needle and nothing written.
fn refused(command: &str, body: &str, needles: &[&str]) {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "c.toml", body);
    let out = tmp.path().join("out");
    let o = run(&[command, "--config", &cfg, "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{command}: {}", text(&o));
    for needle in needles {
        assert!(text(&o).contains(needle), "{command} should name {needle:?}: {}", text(&o));
    }
    assert!(!out.exists(), "{command} wrote {}", out.display());
}

#[test]
fn more_than_eight_inputs_are_refused_at_load_by_every_command() {
    for command in ["run", "robustness", "analyze", "compare"] {
        refused(command, &diagonal(9), &["[plant] inputs", "9 inputs", "at most 8"]);
    }
    refused("run", &diagonal(64), &["[plant] inputs", "64 inputs", "at most 8"]);
}

/// The `cart-pole-equations` preset as a config file with `from` replaced by `to`.
fn cart_pole(from: &str, to: &str) -> String {
    let o = run(&["config", "--preset", "cart-pole-equations"]);
    assert!(o.status.success(), "{}", text(&o));
    let body = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(body.contains(from), "{from}");
    body.replacen(from, to, 1)
}

const FORCE: &str = "\"u + m_p*l*theta_dot^2*sin(theta)\"";

#[test]
fn an_excursion_or_disturbance_not_finite_where_the_run_starts_is_refused() {
    let ex = |e: &str| cart_pole("excursion = [\"theta\"]", &format!("excursion = [{e:?}]"));
    refused(
        "run",
        &ex("theta + 0*ln(theta - 10)"),
        &["[plant] excursion[0]", "theta + 0*ln(theta - 10)", "equilibrium"],
    );
    refused("run", &ex("sqrt(theta)"), &["[plant] excursion[0]", "sqrt(theta)", "initial state"]);
    let body = cart_pole("forces = [", "disturbance = [\"0/0\", \"0\"]\nforces = [");
    refused("run", &body, &["[plant] disturbance[0]", "0/0", "initial state"]);
}

#[test]
fn an_excursion_that_turns_nan_during_the_run_stops_it() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg =
        write(tmp.path(), "c.toml", &cart_pole("excursion = [\"theta\"]", "excursion = [\"sqrt(0.14 + x_dot)\"]"));
    let out = tmp.path().join("out");
    let o = run(&["run", "--config", &cfg, "--iterations", "2", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    assert!(text(&o).contains("sqrt(0.14 + x_dot) is not finite") && text(&o).contains("t = 0.003 s"), "{}", text(&o));
}

#[test]
fn a_state_that_overflows_names_the_entry_not_a_singular_mass_matrix() {
    let tmp = tempfile::tempdir().unwrap();
    // v^0 = 1e300 N from a feedforward file (a gain that large is refused before the run).
    let huge: String = (0..2000).map(|k| format!("{:?},1e300\n", k as f64 * 1e-3)).collect();
    write(tmp.path(), "huge.csv", &format!("t_s,v\n{huge}"));
    let start = "initial_feedforward = { file = \"huge.csv\" }";
    let cfg = write(tmp.path(), "c.toml", &cart_pole("initial_feedforward = \"zero\"", start));
    let out = tmp.path().join("out");
    let o = run(&["run", "--config", &cfg, "--iterations", "2", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    let t = text(&o);
    assert!(!t.contains("singular") && (t.contains("is not finite") || t.contains("state became non-finite")), "{t}");
}

#[test]
fn the_entry_not_finite_at_the_equilibrium_is_named_with_value_or_derivative() {
    for (force, quantity) in [
        ("u + m_p*l*theta_dot^2/theta", "its value is NaN"),
        ("u + sqrt(x^2)", "its derivative in x (Jacobian) is NaN"),
        ("u + 0*atan2(x, x_dot)", "its derivative in x (Jacobian)"),
        ("u + exp(800) - exp(800)", "its value is NaN"),
    ] {
        let body = cart_pole(FORCE, &format!("{force:?}"));
        refused("run", &body, &[&format!("[plant] forces[0] = {force:?}"), "the equilibrium", quantity]);
    }
    let body = cart_pole("\"m_p*g*l*sin(theta)\"]", "\"m_p*g*l*sin(theta) + 0*asin(1 + x)\"]");
    refused("analyze", &body, &["[plant] forces[1]", "asin(1 + x)", "derivative in x"]);
}

#[test]
fn the_input_in_the_mass_matrix_is_refused() {
    let body = cart_pole("[[\"m_c + m_p\",", "[[\"m_c + m_p + 0.1*u^2\",");
    refused("run", &body, &["mass_matrix[0][0]", "m_c + m_p + 0.1*u^2", "mass_matrix must not depend on the input u"]);
}

#[test]
fn a_plant_not_affine_in_the_input_is_warned_about_not_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let body = cart_pole(FORCE, "\"10*sin(0.1*u) + m_p*l*theta_dot^2*sin(theta)\"");
    let cfg = write(tmp.path(), "c.toml", &body);
    let out = tmp.path().join("out");
    let o = run(&["run", "--config", &cfg, "--iterations", "1", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("warning: [plant] forces[0]") && t.contains("linearization in u"), "{t}");
    let cfg = write(tmp.path(), "p.toml", &cart_pole(FORCE, FORCE));
    let o = run(&["run", "--config", &cfg, "--iterations", "1", "--out", tmp.path().join("p").to_str().unwrap()]);
    assert!(o.status.success() && !text(&o).contains("affine"), "{}", text(&o));
}
