//! `nmp-ilc compare` and the law keys of the config, end to end.

use std::path::Path;

mod common;
use common::{run, text};

fn rows(path: &Path) -> Vec<Vec<String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    r.records().map(|x| x.unwrap().iter().map(str::to_string).collect()).collect()
}

#[test]
fn all_laws_on_the_paper_preset() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("c");
    let o = run(&["compare", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let header = std::fs::read_to_string(out.join("compare-summary.csv")).unwrap();
    assert!(header.starts_with("law,case,cart_mass_ratio,pendulum_mass_ratio,pendulum_length_ratio,final_error_rms,min_error_rms,first_below_1e-3,first_below_1e-4,first_below_1e-6,diverged,reason,periods_to_1e-4,periods_to_1e-6\n"));
    let summary = rows(&out.join("compare-summary.csv"));
    assert_eq!(summary.len(), 10);
    let get = |law: &str| summary.iter().find(|r| r[0] == law).unwrap().clone();
    // naive diverges and is reported, not crashed.
    assert_eq!(get("naive")[10], "true");
    assert!(!get("naive")[11].is_empty());
    // The new laws reach 1e-6 m within 10 iterations; the paper's law does not.
    for law in ["harmonic-inverse", "harmonic-newton"] {
        let k: usize = get(law)[9].parse().unwrap_or_else(|_| panic!("{law} never below 1e-6: {:?}", get(law)));
        assert!(k <= 10, "{law}: {k}");
    }
    assert!(get("paper")[9].is_empty());
    // model-inverse: no learning, below 1e-5 m on the nominal plant.
    let mi: f64 = get("model-inverse")[5].parse().unwrap();
    assert!(mi < 1e-5, "{mi}");
    // The standard laws: norm-optimal below 1e-6 m at iteration 2, 9 periods (n_k + 1 = 3 per iteration);
    // model-free pays its probes in periods; q-filtered stays at its floor.
    assert_eq!(get("norm-optimal")[9], "2");
    assert_eq!(get("norm-optimal")[13], "9");
    let k: usize = get("model-free")[8].parse().unwrap();
    let periods: usize = get("model-free")[12].parse().unwrap();
    assert_eq!(periods, 3 + 6 + 3 + 6 * (k - 1), "{:?}", get("model-free"));
    assert!(get("q-filtered")[8].is_empty());
    assert!(text(&o).contains("w/(|G|^2 + w)"), "the table states the convergence conditions");
    let all = rows(&out.join("compare.csv"));
    assert!(all.iter().filter(|r| r[0] == "paper").count() == 30);
    for e in ["svg", "png"] {
        assert!(out.join(format!("compare.{e}")).exists());
    }
}

#[test]
fn harmonic_newton_survives_the_corners_where_paper_falls() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("c");
    let o = run(&[
        "compare",
        "--preset",
        "paper-fig9-viscous",
        "--laws",
        "paper,harmonic-newton",
        "--corners",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let summary = rows(&out.join("compare-summary.csv"));
    assert_eq!(summary.len(), 18);
    let newton: Vec<_> = summary.iter().filter(|r| r[0] == "harmonic-newton").collect();
    for r in &newton {
        assert_eq!(r[10], "false", "{r:?}");
        let final_m: f64 = r[5].parse().unwrap();
        assert!(final_m <= 1e-5, "{r:?}");
    }
    let paper_falls = summary.iter().filter(|r| r[0] == "paper" && r[10] == "true").count();
    assert!(paper_falls >= 1, "the paper's law falls at some corner: {summary:?}");
}

#[test]
fn law_configuration_is_validated() {
    let tmp = tempfile::tempdir().unwrap();
    let cases = [
        ("[controller]\nlaw = \"harmonic-inverse\"\ngamma = 1.5\n", "gamma"),
        ("[controller]\nlaw = \"harmonic-newton\"\nmax_harmonic = -2\n", "max_harmonic"),
        ("[controller]\nlaw = \"harmonic-newton\"\nmax_harmonic = 5000\n", "max_harmonic"),
        ("[controller]\nlaw = \"paper\"\nforgetting = 0.5\n", "forgetting"),
        ("[controller]\nlaw = \"magic\"\n", "magic"),
        ("[controller]\ninitial_feedforward = \"guess\"\n", "guess"),
        ("[controller]\nlaw = \"harmonic-newton\"\nregularization = -1.0\n", "regularization"),
    ];
    for (body, needle) in cases {
        let cfg = tmp.path().join("c.toml");
        std::fs::write(&cfg, body).unwrap();
        let out = tmp.path().join("out");
        let o = run(&["run", "--config", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{body}: {}", text(&o));
        assert!(text(&o).contains(needle), "{body}: {}", text(&o));
        assert!(!out.exists());
    }
    let o = run(&["compare", "--laws", "paper,fast", "--out", tmp.path().join("x").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("fast"));
}

#[test]
fn a_law_given_twice_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("x");
    let o = run(&["compare", "--laws", "paper,naive, paper", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("\"paper\" is given twice"), "{}", text(&o));
    assert!(!out.exists());
}

#[test]
fn run_with_a_configured_law_and_model_inverse_start() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("c.toml");
    std::fs::write(
        &cfg,
        "[controller]\nlaw = \"harmonic-newton\"\ninitial_feedforward = \"model-inverse\"\n[simulation]\niterations = 5\n",
    )
    .unwrap();
    let out = tmp.path().join("out");
    let o = run(&["run", "--config", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let it = rows(&out.join("iterations.csv"));
    let first: f64 = it[0][1].parse().unwrap();
    assert!(first < 1e-5, "starting from v_d the first iteration already tracks: {first}");
    let written = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(written.contains("law = \"harmonic-newton\"") && written.contains("forgetting = "), "{written}");
}
