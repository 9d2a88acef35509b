//! Inputs that broke the tool (issue 9, part 2): each exits 2 with a message naming the key and the value as
//! written, within a bound of time, and writes nothing.

use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Runs the binary, killing it after `limit` (a hang is a failure, not a stuck test).
fn run_bounded(args: &[&str], limit: Duration) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_nmp-ilc"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if start.elapsed() > limit {
            child.kill().unwrap();
            let _ = child.wait();
            panic!("nmp-ilc {args:?} did not finish within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// `run --config` on `body` (and `extra` arguments): exit 2, every `expected` piece in the message, no output.
fn rejected(command: &str, body: &str, extra: &[&str], expected: &[&str]) {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("case.toml");
    std::fs::write(&cfg, body).unwrap();
    let out = tmp.path().join("out");
    let mut args = vec![command, "--config", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = run_bounded(&args, Duration::from_secs(20));
    let msg = text(&o);
    assert_eq!(o.status.code(), Some(2), "{body}: {msg}");
    for piece in expected {
        assert!(msg.contains(piece), "{body}: the message lacks {piece:?}: {msg}");
    }
    assert!(msg.len() < 2000 && !msg.contains("00000000000"), "numbers in short form: {msg}");
    assert!(!out.exists(), "{body}: nothing written, but {} exists", out.display());
}

#[test]
fn absurd_masses_are_rejected_with_the_range() {
    rejected(
        "run",
        "[model]\npendulum_mass_kg = 1e308\n",
        &[],
        &["[model] pendulum_mass_kg = 1e308", "[1e-6, 1e6] kg"],
    );
    rejected("run", "[model]\ncart_mass_kg = 1e300\n", &[], &["[model] cart_mass_kg = 1e300"]);
    rejected("run", "[plant]\ncart_mass_kg = 1e300\n", &[], &["[plant] cart_mass_kg = 1e300"]);
    rejected("run", "[plant]\ngravity_m_s2 = 1e-300\n", &[], &["[plant] gravity_m_s2 = 1e-300"]);
    rejected("robustness", "[model]\npendulum_mass_kg = 1e308\n", &[], &["pendulum_mass_kg = 1e308"]);
}

#[test]
fn designs_outside_sane_ranges_say_what_is_wrong() {
    rejected(
        "run",
        "[controller]\nrho = 1.7976931348623157e308\n",
        &[],
        &["[controller] rho = 1.7976931348623157e308"],
    );
    rejected("run", "[controller]\nrho = 1e-300\n", &[], &["[controller] rho = 1e-300", "1/s"]);
    rejected("run", "[controller]\nc0 = 1e-300\n", &[], &["[controller] c0 = 1e-300"]);
    rejected("run", "[controller]\nc0 = nan\n", &[], &["[controller] c0 = NaN"]);
    // c0 = q1 exactly: the message names c0 and the model keys behind q1.
    let q1 = (9.81f64 / 0.352).sqrt();
    rejected(
        "run",
        &format!("[controller]\nc0 = {q1:?}\n"),
        &[],
        &["[controller] c0 =", "q1 = sqrt(g/l)", "gravity_m_s2", "pendulum_length_m"],
    );
}

#[test]
fn initial_state_of_the_wrong_length_or_type_is_an_error() {
    rejected("run", "[plant]\ninitial_state = [0.1, 0.2, 0.3, 0.4, \"x\", {a = 1}]\n", &[], &["initial_state"]);
    rejected("run", "[plant]\ninitial_state = [0.1, 0.2, 0.3, 0.4, 0.5]\n", &[], &["initial_state", "5 values"]);
    rejected("run", "[plant]\ninitial_state = [0.1]\n", &[], &["initial_state"]);
    rejected("run", "[plant]\ninitial_state = [0.1, 0.2, 1e300, 0.4]\n", &[], &["initial_state", "1e300"]);
}

#[test]
fn a_transition_shorter_than_a_step_is_bad_input() {
    rejected("run", "[reference]\ntransition_s = 1e-300\n", &[], &["[reference] transition_s = 1e-300", "step_s"]);
    rejected(
        "run",
        "[reference]\ntransition_s = 0.5\nperiod_s = 0.6\n",
        &[],
        &["transition_s = 0.5", "period_s = 0.6"],
    );
}

#[test]
fn conflicts_and_derived_quantities_name_every_key() {
    rejected(
        "run",
        "[controller]\nwait_periods = 1000000\n",
        &[],
        &["[controller] wait_periods = 1000000", "iterations", "GiB"],
    );
    rejected("run", "[simulation]\nstep_s = 0.3\n", &[], &["period_s = 2", "step_s = 0.3"]);
    rejected("run", "[simulation]\nstep_s = 1e-300\n", &[], &["period_s = 2", "step_s = 1e-300"]);
}

#[test]
fn equations_plants_reject_junk_naming_the_key() {
    let eq = "[plant]\nmodel = \"equations\"\nstates = [\"x\", \"v\"]\nderivatives = [\"v\", \"x + u\"]\n";
    rejected(
        "run",
        &format!("{eq}output = \"x\"\ninitial_state = [0.0, 0.0]\nparameters = {{ k = 1e308 }}\n"),
        &[],
        &["parameters"],
    );
    rejected(
        "run",
        &format!("{eq}output = \"x\"\ninitial_state = [0.0, 0.0]\nequilibrium_state = [0.0]\n"),
        &[],
        &["equilibrium_state"],
    );
    rejected("run", &format!("{eq}output = \"1\"\ninitial_state = [0.0, 0.0]\n"), &[], &["output"]);
    rejected("run", &format!("{eq}output = \"x\"\ninitial_state = [0.0]\n"), &[], &["initial_state"]);
    rejected(
        "run",
        "[plant]\nmodel = \"equations\"\nstates = []\nderivatives = []\noutput = \"u\"\ninitial_state = []\n",
        &[],
        &["states"],
    );
    let deep = format!("{}x{}", "(".repeat(5000), ")".repeat(5000));
    rejected("run", &format!("{eq}output = \"{deep}\"\ninitial_state = [0.0, 0.0]\n"), &[], &["output"]);
    rejected(
        "run",
        &format!("{eq}output = \"x\"\ninitial_state = [0.0, 0.0]\n[controller]\noutput_poles = [\"a\"]\n"),
        &[],
        &["output_poles"],
    );
    rejected(
        "run",
        &format!("{eq}output = \"x\"\ninitial_state = [0.0, 0.0]\n[controller]\noutput_poles = [1e308]\n"),
        &[],
        &["output_poles"],
    );
    let names: Vec<String> = (0..1000).map(|i| format!("\"x{i}\"")).collect();
    let states = names.join(", ");
    let zeros = vec!["0.0"; 1000].join(", ");
    rejected(
        "run",
        &format!(
            "[plant]\nmodel = \"equations\"\nstates = [{states}]\nderivatives = [{states}]\noutput = \"x0\"\n\
             initial_state = [{zeros}]\n"
        ),
        &[],
        &["states"],
    );
}

#[test]
#[cfg(unix)]
fn a_fifo_or_a_device_as_config_does_not_block() {
    let tmp = tempfile::tempdir().unwrap();
    let fifo = tmp.path().join("fifo.toml");
    let made = Command::new("mkfifo").arg(&fifo).status().map(|s| s.success()).unwrap_or(false);
    let out = tmp.path().join("out");
    let mut sources = vec!["/dev/zero".to_string(), tmp.path().to_string_lossy().into_owned()];
    if made {
        sources.push(fifo.to_string_lossy().into_owned());
    }
    for src in sources {
        let o = run_bounded(&["run", "--config", &src, "--out", out.to_str().unwrap()], Duration::from_secs(10));
        assert_eq!(o.status.code(), Some(2), "{src}: {}", text(&o));
        assert!(text(&o).contains("not a regular file"), "{src}: {}", text(&o));
        assert!(!out.exists());
    }
    let big = tmp.path().join("big.toml");
    std::fs::write(&big, "# padding\n".repeat(200_000)).unwrap();
    let o = run_bounded(&["run", "--config", big.to_str().unwrap()], Duration::from_secs(10));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("bytes"), "{}", text(&o));
    let bad = tmp.path().join("bad.toml");
    std::fs::write(&bad, b"[plant]\ncart_mass_kg = 1.0 # \xff\xfe\n").unwrap();
    let o = run_bounded(&["run", "--config", bad.to_str().unwrap()], Duration::from_secs(10));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("UTF-8"), "{}", text(&o));
}

#[test]
fn campaigns_validate_before_creating_anything() {
    for command in ["robustness", "compare", "sweep"] {
        rejected(command, "[reference]\ntransition_s = 1e-300\n", &[], &["transition_s = 1e-300"]);
        rejected(command, "[controller]\nrho = 1e-300\n", &[], &["rho = 1e-300"]);
    }
}

#[test]
fn stop_below_reports_converged_and_is_checked() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let o = run_bounded(&["run", "--stop-below", "1e-3", "--out", out.to_str().unwrap()], Duration::from_secs(120));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(text(&o).contains("converged at iteration"), "{}", text(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["converged"], serde_json::Value::Bool(true));
    assert_eq!(summary["diverged"], serde_json::Value::Bool(false));
    assert!(summary["reason"].is_null());
    let k = summary["converged_iteration"].as_u64().unwrap();
    assert_eq!(summary["iterations"].as_u64(), Some(k + 1));
    assert!(summary["final_error_rms"].as_f64().unwrap() < 1e-3);
    let config = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(config.contains("stop_below_m = 0.001"), "{config}");
    rejected("run", "[simulation]\nstop_below_m = -1.0\n", &[], &["[simulation] stop_below_m = -1"]);
    rejected("run", "", &["--stop-below", "nan"], &["--stop-below NaN"]);
    rejected("robustness", "", &["--stop-below", "0"], &["--stop-below 0"]);
}

#[test]
fn a_sampled_loop_that_is_unstable_at_the_step_is_bad_input() {
    rejected("run", "[controller]\nrho = 1e5\nc0 = 1e5\n", &[], &["c0 = 100000", "rho = 100000", "step_s = 0.001"]);
    rejected("run", "[controller]\nrho = 1e6\n", &[], &["rho = 1000000", "spectral radius"]);
}

#[test]
fn a_bad_value_names_its_own_table() {
    let furuta = &["--preset", "furuta"][..];
    // The common transition of a sine, taken by an output's s-curve: [reference]'s key, not [controller]'s.
    rejected(
        "run",
        "[reference]\nshape = \"sine\"\ntransition_s = 0.0\n[reference.outputs.theta]\nshape = \"s-curve\"\n",
        furuta,
        &["invalid [reference] transition_s = 0", "[reference.outputs.theta] shape = \"s-curve\""],
    );
    // An output's transition against the step, as the common one.
    rejected(
        "run",
        "[simulation]\nstep_s = 0.001\n[reference.outputs.theta]\ntransition_s = 0.0001\n",
        furuta,
        &["[reference.outputs.theta] transition_s = 0.0001 is shorter than one step", "step_s = 0.001"],
    );
    // [model] names the key given.
    rejected("run", "[model]\nstates = [\"a\"]\n", &[], &["[model] states is a key of model = \"equations\""]);
    // A number or a list, and nothing else.
    rejected(
        "run",
        "[plant]\nequilibrium_input = \"x\"\n",
        furuta,
        &["[plant] equilibrium_input", "\"x\"", "a number, or a list of numbers, one per input"],
    );
}

#[test]
fn robustness_values_are_checked_by_every_command() {
    let furuta = &["--preset", "furuta"][..];
    for command in ["run", "robustness"] {
        rejected(command, "[robustness]\nspread = 5.0\n", furuta, &["invalid [robustness] spread = 5", "(0, 1)"]);
        rejected(
            command,
            "[robustness]\nparameters = [\"nope\"]\n",
            furuta,
            &["invalid [robustness] parameters = [\"nope\"]", "\"nope\" is not a parameter", "m_p"],
        );
        rejected(
            command,
            "[robustness]\nparameters = [\"m_p\", \"m_p\"]\n",
            furuta,
            &["[robustness] parameters", "\"m_p\" is named twice"],
        );
    }
}
