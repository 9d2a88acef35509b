//! The command line end to end: outputs, exit codes, bad input.

use std::path::Path;

mod common;
use common::{run, text};

fn write_config(dir: &Path, body: &str) -> String {
    let p = dir.join("case.toml");
    std::fs::write(&p, body).unwrap();
    p.to_string_lossy().into_owned()
}

#[test]
fn paper_preset_writes_every_output() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("paper");
    let o = run(&["run", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let log = text(&o);
    assert!(log.contains("k =  29"), "one line per iteration: {log}");
    for f in ["iterations.csv", "summary.json", "config.toml", "traces.csv", "whole-run.csv", "reference.csv"] {
        assert!(out.join(f).metadata().map(|m| m.len() > 0).unwrap_or(false), "{f} missing");
    }
    for f in [
        "fig4-reference",
        "fig5-error",
        "fig6-cart",
        "fig7-pendulum",
        "fig8-inversion-feedforward",
        "fig-input",
        "convergence",
    ] {
        for ext in ["svg", "png"] {
            assert!(out.join(format!("{f}.{ext}")).exists(), "{f}.{ext} missing");
        }
    }
    let csv = std::fs::read_to_string(out.join("iterations.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some(
            "iteration,error_rms,redefined_error_rms,error_max,excursion_max,input_max,feedforward_rms,psi_rms,saturated_fraction"
        )
    );
    let xe: Vec<f64> = lines.map(|l| l.split(',').nth(1).unwrap().parse().unwrap()).collect();
    assert_eq!(xe.len(), 30);
    assert!(xe.windows(2).all(|w| w[1] < w[0]), "||x_e||_T falls at every iteration: {xe:?}");
    assert!(xe[29] < 2e-4, "final {:e}", xe[29]);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["diverged"], serde_json::Value::Bool(false));
    assert!(summary["reason"].is_null());
    assert_eq!(summary["iterations"], 30);
    assert!(summary["compute_s"].as_f64().unwrap() > 0.0);
    assert!(summary["first_iteration_below_1e-3"].as_u64().is_some());
    assert!(!out.read_dir().unwrap().any(|e| e.unwrap().file_name().to_string_lossy().contains(".tmp")));
}

#[test]
fn config_keys_prints_the_committed_reference() {
    let o = run(&["config", "--keys"]);
    assert!(o.status.success(), "{}", text(&o));
    let committed = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/book/src/configuration-reference.md"),
    )
    .unwrap();
    assert_eq!(String::from_utf8_lossy(&o.stdout), committed);
    assert!(committed.contains("| `pendulum_length_m` |") && committed.contains("## `[rig]`"));
}

#[test]
fn printed_preset_round_trips_and_gives_the_same_numbers() {
    let tmp = tempfile::tempdir().unwrap();
    let o = run(&["config", "--preset", "paper"]);
    assert!(o.status.success());
    let cfg = write_config(tmp.path(), &String::from_utf8_lossy(&o.stdout));
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let oa = run(&["run", "--iterations", "3", "--out", a.to_str().unwrap()]);
    let ob = run(&["run", "--config", &cfg, "--iterations", "3", "--out", b.to_str().unwrap()]);
    assert!(oa.status.success() && ob.status.success(), "{}{}", text(&oa), text(&ob));
    let read = |d: &Path| std::fs::read_to_string(d.join("iterations.csv")).unwrap();
    assert_eq!(read(&a), read(&b), "same config, same numbers");
    // The resolved config written by the run is itself a valid config.
    let oc = run(&[
        "run",
        "--config",
        b.join("config.toml").to_str().unwrap(),
        "--iterations",
        "1",
        "--out",
        tmp.path().join("c").to_str().unwrap(),
    ]);
    assert!(oc.status.success(), "{}", text(&oc));
}

#[test]
fn bad_input_exits_2_names_the_problem_and_writes_nothing() {
    let q1 = (9.81f64 / 0.352).sqrt();
    let cases: Vec<(String, &str)> = vec![
        ("[plant]\ncart_mass_kg = -1.0\n".into(), "cart_mass_kg"),
        ("[reference]\nperiod_s = 0.0\n".into(), "period_s"),
        (format!("[controller]\nc0 = {q1:?}\n"), "c0"),
        ("[plant]\nno_such_key = 1\n".into(), "no_such_key"),
        ("[controller]\nrho = \"fast\"\n".into(), "rho"),
        ("[reference]\nshape = \"square\"\n".into(), "shape"),
        ("[simulation]\nstep_s = 0.0007\n".into(), "step"),
        ("[oops]\nx = 1\n".into(), "oops"),
        ("[reference]\nperiod_s = 1e6\n".into(), "steps per period"),
        ("[simulation]\nstep_s = 2.0\n".into(), "steps per period"),
    ];
    for (body, needle) in cases {
        let tmp = tempfile::tempdir().unwrap();
        let cfg = write_config(tmp.path(), &body);
        let out = tmp.path().join("out");
        let o = run(&["run", "--config", &cfg, "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{body}: {}", text(&o));
        assert!(text(&o).contains(needle), "{body}: message should name {needle}: {}", text(&o));
        assert!(!out.exists(), "{body}: nothing written");
    }
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = run(&["run", "--config", "/no/such/file.toml", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("/no/such/file.toml"), "{}", text(&o));
    assert!(!out.exists());
    let o = run(&["run", "--preset", "nope", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("nope"));
    let o = run(&["run", "--iterations", "99999999999", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--iterations"));
    let o = run(&["run", "--iterations", "200000", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "too much history: {}", text(&o));
    assert!(!out.exists());
    let o = run(&["run", "--bogus-flag"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn command_line_iterations_replace_the_config_before_it_is_checked() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    // Too many iterations in the file, a few on the command line: the command line wins, the run runs.
    let cfg = write_config(tmp.path(), "[simulation]\niterations = 1000000\n");
    let o = run(&["run", "--config", &cfg, "--iterations", "1", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    // Refused for the flag's value: the message names the flag, not the file's (or the preset's) key.
    let out = tmp.path().join("out2");
    let cfg = write_config(tmp.path(), "[simulation]\niterations = 2\n");
    let o = run(&["run", "--config", &cfg, "--iterations", "1000000", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--iterations 1000000"), "{}", text(&o));
    assert!(!out.exists());
    let cfg = write_config(tmp.path(), "[controller]\nwait_periods = 1000000\n");
    let o = run(&["run", "--config", &cfg, "--iterations", "1", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--iterations 1 "), "{}", text(&o));
    assert!(!text(&o).contains("iterations = 30"), "{}", text(&o));
    // Past the config's check but over what `run` keeps: named too.
    let o = run(&["run", "--iterations", "10000", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--iterations 10000 "), "{}", text(&o));
    assert!(!out.exists());
}

#[test]
fn a_diverging_run_exits_3_and_keeps_what_it_had() {
    let tmp = tempfile::tempdir().unwrap();
    // k_l = -60: past the contraction bound -2 rho / b0 = -27.6 (warned; the wrong sign or 10 x the bound is
    // refused before the run), so the pendulum falls out of the design region.
    let cfg = write_config(tmp.path(), "[controller]\nlearning_gain = -60.0\n[simulation]\niterations = 60\n");
    let out = tmp.path().join("out");
    let o = run(&["run", "--config", &cfg, "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["diverged"], serde_json::Value::Bool(true));
    let reason = summary["reason"].as_str().unwrap();
    assert!(reason.contains("t = "), "says when: {reason}");
    let rows = std::fs::read_to_string(out.join("iterations.csv")).unwrap().lines().count() - 1;
    assert!((1..60).contains(&rows), "kept {rows} iterations");
    assert_eq!(summary["iterations"].as_u64(), Some(rows as u64));
    // The whole-run history reaches the stop (within a sample), not just the last complete period.
    let stop_t: f64 = reason.split("t = ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    let whole = std::fs::read_to_string(out.join("whole-run.csv")).unwrap();
    let last_t: f64 = whole.lines().last().unwrap().split(',').next().unwrap().parse().unwrap();
    assert!((stop_t - last_t).abs() < 0.0025, "history ends at {last_t} s, the run stopped at {stop_t} s");
}

#[test]
fn a_run_that_stops_during_iteration_0_writes_its_results_but_no_figure() {
    let tmp = tempfile::tempdir().unwrap();
    // The pendulum starts falling fast: the run leaves the design region during iteration 0.
    let cfg = write_config(
        tmp.path(),
        "[plant]\ninitial_state = [0.0, 0.0, 0.0, 3.0]\n[simulation]\nmax_angle_rad = 0.2\niterations = 3\n",
    );
    let out = tmp.path().join("out");
    let o = run(&["run", "--config", &cfg, "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    assert!(text(&o).contains("no figures: the run stopped during iteration 0"), "{}", text(&o));
    for file in ["summary.json", "iterations.csv", "whole-run.csv", "config.toml"] {
        assert!(out.join(file).is_file(), "{file} is written");
    }
    let figures: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| n.ends_with(".svg") || n.ends_with(".png"))
        .collect();
    assert!(figures.is_empty(), "figures after a stop during iteration 0: {figures:?}");
    // The same config with a start that stays in the region draws them.
    let cfg = write_config(tmp.path(), "[simulation]\niterations = 1\n");
    let out = tmp.path().join("out-ok");
    let o = run(&["run", "--config", &cfg, "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(out.join("fig5-error.svg").is_file());
}

#[test]
fn each_law_validates_only_the_keys_it_uses() {
    // learning_gain is not a key of harmonic-newton: 0 there is not an error; it is for paper and naive.
    let tmp = tempfile::tempdir().unwrap();
    for (law, code) in [("harmonic-newton", 0), ("paper", 2), ("naive", 2)] {
        let cfg = write_config(
            tmp.path(),
            &format!("[controller]\nlaw = \"{law}\"\nlearning_gain = 0.0\n[simulation]\niterations = 1\n"),
        );
        let out = tmp.path().join(law);
        let o = run(&["run", "--config", &cfg, "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(code), "{law}: {}", text(&o));
        if code == 2 {
            assert!(text(&o).contains("learning_gain"), "{}", text(&o));
        }
    }
}

#[test]
fn tables_print_a_dash_for_a_case_that_diverged_at_iteration_0() {
    let tmp = tempfile::tempdir().unwrap();
    // The pendulum starts falling fast: every case leaves the design region during iteration 0.
    let cfg = write_config(
        tmp.path(),
        "[plant]\ninitial_state = [0.0, 0.0, 0.0, 3.0]\n[simulation]\nmax_angle_rad = 0.2\niterations = 3\n",
    );
    for command in ["robustness", "compare"] {
        let out = tmp.path().join(command);
        let mut args = vec![command, "--config", &cfg, "--out", out.to_str().unwrap()];
        if command == "compare" {
            args.extend(["--laws", "paper"]);
        }
        let o = run(&args);
        let log = text(&o);
        assert!(log.contains("DIVERGED at iteration 0"), "{command}: {log}");
        assert!(!log.contains("NaN"), "{command}: {log}");
        let row = log.lines().find(|l| l.starts_with("nominal") || l.starts_with("paper ")).unwrap();
        assert!(row.split_whitespace().any(|w| w == "-"), "{command}: {row}");
    }
}

/// `nmp-ilc run | head -1`: a stdout closed after the first line ends the printing, not the run (exit 0, every
/// result written; it panicked on the broken pipe with exit 101 and wrote nothing).
#[test]
fn a_closed_stdout_ends_the_printing_not_the_run() {
    use std::io::BufRead;
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let mut child = common::bin()
        .args(["run", "--preset", "paper", "--iterations", "3", "--out", out.to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap()).read_line(&mut first).unwrap();
    assert!(first.starts_with("nmp-ilc run: paper"), "{first}");
    // The reader is dropped: every later write of the child meets a closed pipe.
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
    for file in ["iterations.csv", "summary.json", "traces.csv", "config.toml"] {
        assert!(out.join(file).is_file(), "{file}");
    }
}
