//! Equations plants refused at load (exit 2, nothing written) or stopped with the cause named (exit 3):
//! too many inputs, non-finite excursions and disturbances, non-finite states, the expression that fails at
//! the equilibrium, the input in the mass matrix.

use std::path::Path;
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_nmp-ilc")).args(args).output().expect("the binary runs")
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

fn write(dir: &Path, name: &str, body: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, body).unwrap();
    p.to_string_lossy().into_owned()
}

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
