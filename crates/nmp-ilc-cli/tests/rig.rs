//! `[rig]` end to end: the presets, the keys, determinism by seed, bad input.

mod common;
use common::{run, text, write};

fn column(csv: &str, name: &str) -> Vec<f64> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = header.iter().position(|h| *h == name).unwrap();
    lines.map(|l| l.split(',').nth(i).unwrap().parse().unwrap()).collect()
}

#[test]
fn ip02_runs_and_converges_through_its_rig() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("ip02");
    let o = run(&["run", "--preset", "ip02", "--iterations", "8", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let csv = std::fs::read_to_string(out.join("iterations.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for c in ["iteration", "error_rms", "saturated_fraction"] {
        assert!(header.split(',').any(|h| h == c), "{header}");
    }
    let e = column(&csv, "error_rms");
    assert_eq!(e.len(), 8);
    assert!(e[7] < 0.01 * e[0], "converges: {e:?}");
    assert!(column(&csv, "input_max").iter().all(|&u| u <= 10.0), "|V| <= 10");
}

#[test]
fn furuta_rig_config_writes_the_rig_back_and_reads_it_again() {
    let o = run(&["config", "--preset", "furuta-rig"]);
    assert!(o.status.success(), "{}", text(&o));
    let toml = String::from_utf8_lossy(&o.stdout).into_owned();
    for key in ["[rig]", "input_limit = 10.0", "velocity_estimate = \"difference\"", "substeps = 4", "step_s = 0.002"] {
        assert!(toml.contains(key), "{key} missing:\n{toml}");
    }
    // The file reads back: one iteration from it, and its config.toml is the same text.
    let tmp = tempfile::tempdir().unwrap();
    let file = write(tmp.path(), "furuta-rig.toml", &toml);
    let out = tmp.path().join("out");
    let again = run(&["run", "--config", &file, "--iterations", "1", "--out", out.to_str().unwrap()]);
    assert!(again.status.success(), "{}", text(&again));
    let written = std::fs::read_to_string(out.join("config.toml")).unwrap();
    let rig = |t: &str| t.split("[rig]").nth(1).map(str::to_string);
    assert_eq!(rig(&written), rig(&toml), "{written}");
    // An ideal preset writes the section commented out.
    let paper = text(&run(&["config", "--preset", "paper"]));
    assert!(paper.contains("# [rig]") && !paper.contains("\n[rig]"), "{paper}");
}

#[test]
fn noise_is_reproducible_by_seed_and_limits_are_reported() {
    let tmp = tempfile::tempdir().unwrap();
    let case = |seed: u64, name: &str| {
        let body = format!(
            "[rig]\nseed = {seed}\nnoise_std = [1e-4, 1e-3, 1e-3, 1e-2]\ninput_limit = 4.5\n[simulation]\niterations = 4\n"
        );
        let cfg = write(tmp.path(), &format!("{name}.toml"), &body);
        let out = tmp.path().join(name);
        let o = run(&["run", "--config", &cfg, "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", text(&o));
        std::fs::read_to_string(out.join("iterations.csv")).unwrap()
    };
    let (a, b, c) = (case(1, "a"), case(1, "b"), case(2, "c"));
    assert_eq!(a, b, "same seed, same run");
    assert_ne!(a, c, "another seed, another noise");
    let u = column(&a, "input_max");
    assert!(u.iter().all(|&u| u <= 4.5), "{u:?}");
    let s = column(&a, "saturated_fraction");
    assert!(s.iter().all(|f| (0.0..=1.0).contains(f)), "{s:?}");
}

#[test]
fn bad_rig_keys_exit_2_naming_the_key() {
    let tmp = tempfile::tempdir().unwrap();
    for (body, needle) in [
        ("[rig]\nencoder = 1\n", "encoder"),
        ("[rig]\nquantization = [0.1]\n", "quantization"),
        ("[rig]\nnoise_std = [0.0, -1.0, 0.0, 0.0]\n", "noise_std"),
        ("[rig]\nvelocity_estimate = \"guess\"\n", "velocity_estimate"),
        ("[rig]\nvelocity_filter_hz = 900.0\n", "velocity_filter_hz"),
        ("[rig]\ninput_limit = -3.0\n", "input_limit"),
        ("[rig]\ninput_limit = [1.0, 2.0]\n", "[rig] input_limit has 2 values, expected 1 (one per input)"),
        ("[rig]\ninput_limit = [-1e300]\n", "[rig] input_limit = -1e300: each limit"),
        ("[rig]\ndelay_samples = -1\n", "delay_samples"),
        ("[rig]\ndelay_samples = 400\n", "delay_samples"),
        ("[rig]\ndelay_samples = 100\n", "unstable"),
        ("[rig]\nseed = \"x\"\n", "seed"),
    ] {
        let cfg = write(tmp.path(), "bad.toml", body);
        let o = run(&["run", "--config", &cfg, "--out", tmp.path().join("o").to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{body}: {}", text(&o));
        assert!(text(&o).contains(needle), "{body}: {}", text(&o));
    }
}

#[test]
fn a_list_of_input_limits_of_another_length_is_refused_before_the_run() {
    let tmp = tempfile::tempdir().unwrap();
    // Two inputs (G(s) with one unstable zero at +1), one limit.
    let body = "[plant]\nmodel = \"equations\"\nstates = [\"x1\", \"x2\", \"x3\"]\n\
                derivatives = [\"-x1 + u1\", \"-3*x2 + 2*u2\", \"-x3 + u2\"]\ninputs = [\"u1\", \"u2\"]\n\
                outputs = [\"x1 + x2\", \"x1 + x3\"]\nexcursion = [\"x1\"]\ninitial_state = [0.0, 0.0, 0.0]\n\
                [controller]\nrho = 2.0\nlearning_rate = -2.0\n[reference]\nperiod_s = 10.0\ntransition_s = 2.0\n\
                [simulation]\nstep_s = 0.01\niterations = 1\nmax_angle_rad = 1e6\n[rig]\ninput_limit = [1.0]\n";
    let cfg = write(tmp.path(), "short.toml", body);
    let out = tmp.path().join("o");
    let o = run(&["run", "--config", &cfg, "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("[rig] input_limit has 1 value, expected 2 (one per input)"), "{}", text(&o));
    assert!(!text(&o).contains("nmp-ilc run:"), "refused before the run: {}", text(&o));
    assert!(!out.exists());
    let cfg = write(tmp.path(), "two.toml", &body.replace("[1.0]", "[1.0, 2.0]"));
    let o = run(&["run", "--config", &cfg, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
}
