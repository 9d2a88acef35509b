//! Plants from their equations, end to end: presets, the equations format, analyze, rejections.

use std::path::Path;

mod common;
use common::{run, text, write};

/// The `error_rms` column of an iterations.csv.
fn errors(path: &Path) -> Vec<f64> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "error_rms").unwrap();
    lines.map(|l| l.split(',').nth(col).unwrap().parse().unwrap()).collect()
}

#[test]
fn every_equations_preset_prints_a_config_that_runs() {
    let tmp = tempfile::tempdir().unwrap();
    for preset in ["cart-pole-equations", "furuta", "double-cart-pole"] {
        let o = run(&["config", "--preset", preset]);
        assert!(o.status.success(), "{}", text(&o));
        let path = write(tmp.path(), &format!("{preset}.toml"), &String::from_utf8_lossy(&o.stdout));
        let out = tmp.path().join(preset);
        let o = run(&["run", "--config", &path, "--iterations", "2", "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{preset}: {}", text(&o));
        for f in ["iterations.csv", "summary.json", "traces.csv", "fig6-output.png", "fig7-states.png"] {
            assert!(out.join(f).exists(), "{preset}: {f} missing");
        }
        // The resolved config.toml repeats the run.
        let again = tmp.path().join(format!("{preset}-again"));
        let cfg = out.join("config.toml");
        let o = run(&["run", "--config", cfg.to_str().unwrap(), "--out", again.to_str().unwrap()]);
        assert!(o.status.success(), "{preset} config.toml: {}", text(&o));
        assert_eq!(errors(&out.join("iterations.csv")), errors(&again.join("iterations.csv")), "{preset}");
        let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
        assert!(summary.contains("\"unstable_zeros\"") && summary.contains("\"feedback_gain_on_state\""));
    }
}

#[test]
fn equations_cart_pole_matches_the_paper_run_within_one_percent() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("paper"), tmp.path().join("eq"));
    assert!(run(&["run", "--preset", "paper", "--out", a.to_str().unwrap()]).status.success());
    assert!(run(&["run", "--preset", "cart-pole-equations", "--out", b.to_str().unwrap()]).status.success());
    let (pa, pb) = (errors(&a.join("iterations.csv")), errors(&b.join("iterations.csv")));
    assert_eq!(pa.len(), 30);
    for (k, (x, y)) in pa.iter().zip(&pb).enumerate() {
        assert!((x - y).abs() < 0.01 * x, "iteration {k}: paper {x}, equations {y}");
    }
}

#[test]
fn double_cart_pole_paper_law_falls_100x_and_newton_beats_model_error() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("paper");
    let o = run(&["run", "--preset", "double-cart-pole", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let e = errors(&out.join("iterations.csv"));
    assert!(e[29] < e[0] / 100.0, "{} -> {}", e[0], e[29]);
    let cfg = write(
        tmp.path(),
        "mismatch.toml",
        "[plant]\nparameters = { l_1 = 0.575, m_c = 0.85 }\n[model]\nparameters = { l_1 = 0.5, m_c = 1.0 }\n\
         [controller]\nlaw = \"harmonic-newton\"\n[simulation]\niterations = 15\n",
    );
    let out = tmp.path().join("newton");
    let o = run(&["run", "--preset", "double-cart-pole", "--config", &cfg, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let e = errors(&out.join("iterations.csv"));
    assert!(e.iter().any(|&x| x < 1e-6), "{e:?}");
}

#[test]
fn a_first_order_plant_with_negative_b0_learns() {
    // x1' = x2, x2' = -x1 - 2 x2 + u, p = x1 - x2: G = (1 - s) / (s + 1)^2, one zero at +1, relative degree 1,
    // b0 = C B = -1 < 0, so the paper law's gain range flips to (0, 2 rho / |b0|).
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(
        tmp.path(),
        "first.toml",
        r#"[plant]
model = "equations"
states = ["x1", "x2"]
derivatives = ["x2", "-x1 - 2*x2 + u"]
output = "x1 - x2"
initial_state = [0.0, 0.0]
[controller]
rho = 10.0
learning_gain = 8.0
[reference]
shape = "sine"
[simulation]
iterations = 20
"#,
    );
    let out = tmp.path().join("o");
    let o = run(&["run", "--config", &cfg, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let e = errors(&out.join("iterations.csv"));
    assert!(e[19] < 1e-3 * e[0], "{e:?}");
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"relative_degree\": 1"), "{summary}");
}

#[test]
fn bad_equations_are_named_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let cases = [
        (
            "[plant]\nmodel = \"equations\"\ncoordinates = [\"x\"]\nvelocities = [\"v\"]\nmass_matrix = [[\"m\"]]\nforces = [\"u - k*x\"]\nparameters = { m = 1.0 }\noutput = \"x\"\ninitial_state = [0.0, 0.0]\n",
            "unknown name \"k\"",
        ),
        ("[plant]\nmodel = \"equations\"\ncart_mass_kg = 2.0\n", "cart_mass_kg"),
        (
            "[plant]\nmodel = \"equations\"\nstates = [\"a\"]\nderivatives = [\"a + (u\"]\noutput = \"a\"\ninitial_state = [0.0]\n",
            "plant.derivatives[0]",
        ),
        (
            "[plant]\nmodel = \"equations\"\nstates = [\"a\", \"b\"]\nderivatives = [\"b\"]\noutput = \"a\"\ninitial_state = [0.0, 0.0]\n",
            "plant.derivatives",
        ),
        (
            "[plant]\nmodel = \"equations\"\nstates = [\"a\"]\nderivatives = [\"a + u\"]\noutput = \"a\"\ninitial_state = [0.0]\nequilibrium_state = [1.0]\n",
            "equilibrium",
        ),
        (
            "[plant]\nmodel = \"equations\"\nstates = [\"a\"]\nderivatives = [\"-a + u\"]\noutput = \"a\"\ninitial_state = [0.0]\n[controller]\noutput_poles = [-1.0]\n",
            "output poles",
        ),
    ];
    for (i, (body, needle)) in cases.iter().enumerate() {
        let cfg = write(tmp.path(), &format!("bad{i}.toml"), body);
        let out = tmp.path().join(format!("o{i}"));
        let o = run(&["run", "--config", &cfg, "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "case {i}: {}", text(&o));
        assert!(text(&o).contains(needle), "case {i} should name {needle:?}: {}", text(&o));
        assert!(!out.exists(), "case {i} wrote {}", out.display());
    }
}

#[test]
fn analyze_predicts_what_robustness_simulates() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("a");
    let o = run(&["analyze", "--preset", "paper-fig9-viscous", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let summary = std::fs::read_to_string(out.join("analyze-summary.csv")).unwrap();
    let row = |case: &str| summary.lines().find(|l| l.starts_with(&format!("{case},"))).unwrap().to_string();
    assert!(row("nominal").contains(",converges,"), "{summary}");
    // The heavy-cart, long-pendulum corners: the paper law diverges there (robustness: it falls).
    assert!(row("m_c+ m_p- l+").contains(",diverges,"), "{summary}");
    let csv = std::fs::read_to_string(out.join("analyze.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 9 * 21);
}

#[test]
fn robustness_takes_named_parameters() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(
        tmp.path(),
        "r.toml",
        "[robustness]\nparameters = [\"m_c\", \"l_1\"]\nspread = 0.1\n[simulation]\niterations = 3\n",
    );
    let out = tmp.path().join("r");
    let o = run(&["robustness", "--preset", "double-cart-pole", "--config", &cfg, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let summary = std::fs::read_to_string(out.join("robustness-summary.csv")).unwrap();
    assert!(summary.starts_with("case,m_c_ratio,l_1_ratio,final_error_rms"), "{summary}");
    assert_eq!(summary.lines().count(), 1 + 5);
    let cfg = write(tmp.path(), "bad.toml", "[robustness]\nparameters = [\"m_q\"]\n");
    let out = tmp.path().join("bad");
    let o = run(&["robustness", "--preset", "double-cart-pole", "--config", &cfg, "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("m_q"));
}

#[test]
fn relative_degree_three_needs_a_smooth_enough_reference() {
    // A chain of four integrators behind (s + 1)^4 with p = x1 - x2: G = (1 - s) / (s + 1)^4, r = 3, one zero at +1.
    let tmp = tempfile::tempdir().unwrap();
    let body = |shape: &str| {
        format!(
            "[plant]\nmodel = \"equations\"\nstates = [\"x1\", \"x2\", \"x3\", \"x4\"]\n\
             derivatives = [\"x2\", \"x3\", \"x4\", \"-x1 - 4*x2 - 6*x3 - 4*x4 + u\"]\noutput = \"x1 - x2\"\n\
             initial_state = [0.0, 0.0, 0.0, 0.0]\n[controller]\noutput_poles = [-5.0, -5.0]\nrho = 5.0\n\
             learning_gain = 5.0\n[reference]\nshape = \"{shape}\"\nperiod_s = 4.0\ntransition_s = 1.0\n\
             [simulation]\niterations = 8\n"
        )
    };
    let cfg = write(tmp.path(), "cubic.toml", &body("cubic"));
    let out = tmp.path().join("cubic");
    let o = run(&["run", "--config", &cfg, "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("cubic") && text(&o).contains("order 2"), "{}", text(&o));
    let cfg = write(tmp.path(), "smooth.toml", &body("smooth"));
    let out = tmp.path().join("smooth");
    let o = run(&["run", "--config", &cfg, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let e = errors(&out.join("iterations.csv"));
    assert!(e[7] < 0.05 * e[0], "{e:?}");
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"relative_degree\": 3"), "{summary}");
}

#[test]
fn sweep_draws_named_parameters_and_shards_merge_to_the_same_campaign() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "short.toml", "[simulation]\niterations = 3\n");
    let dir = |n: &str| tmp.path().join(n).to_string_lossy().into_owned();
    let sweep = |extra: &[&str], out: &str| {
        let mut a = vec!["sweep", "--preset", "double-cart-pole", "--config", &cfg, "--samples", "6", "--seed", "5"];
        a.extend_from_slice(extra);
        a.extend_from_slice(&["--out", out]);
        run(&a)
    };
    let o = sweep(&["--vary", "m_c,l_2"], &dir("all"));
    assert!(o.status.success(), "{}", text(&o));
    let all = std::fs::read_to_string(tmp.path().join("all/samples.csv")).unwrap();
    assert!(all.starts_with("sample,m_c,l_2,m_c_ratio,l_2_ratio,final_error_rms"), "{all}");
    assert_eq!(all.lines().count(), 7);
    for (i, s) in ["1/2", "2/2"].iter().enumerate() {
        let o = sweep(&["--vary", "m_c,l_2", "--shard", s], &dir(&format!("s{i}")));
        assert!(o.status.success(), "{}", text(&o));
    }
    let o = run(&["merge", &dir("s0"), &dir("s1"), "--out", &dir("merged")]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(all, std::fs::read_to_string(tmp.path().join("merged/samples.csv")).unwrap());
    let o = sweep(&["--vary", "m_q"], &dir("bad"));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("m_q"), "{}", text(&o));
    let o = sweep(&["--vary-friction"], &dir("bad2"));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

/// `run --preset cart-pole-equations --config cfg --iterations 3 --out out`.
fn over_preset(cfg: &str, out: &Path) -> std::process::Output {
    run(&[
        "run",
        "--preset",
        "cart-pole-equations",
        "--config",
        cfg,
        "--iterations",
        "3",
        "--out",
        out.to_str().unwrap(),
    ])
}

#[test]
fn some_equations_over_a_preset_keep_its_other_keys() {
    let tmp = tempfile::tempdir().unwrap();
    let base = tmp.path().join("base");
    let o = run(&["run", "--preset", "cart-pole-equations", "--iterations", "3", "--out", base.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    // Only the forces (with cart friction and a new parameter): coordinates, velocities, mass matrix,
    // parameters, output, initial state... stay the preset's.
    let forces = "[plant]\nforces = [\"u + m_p*l*theta_dot^2*sin(theta) - b*x_dot\", \"m_p*g*l*sin(theta)\"]\n\
                  parameters = { b = 0.5, m_c = 1.4 }\n";
    let cfg = write(tmp.path(), "forces.toml", forces);
    let out = tmp.path().join("forces");
    let o = over_preset(&cfg, &out);
    assert!(o.status.success(), "{}", text(&o));
    let resolved = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(
        resolved.contains("b*x_dot") && resolved.contains("m_c = 1.4") && resolved.contains("m_p = 0.051"),
        "{resolved}"
    );
    let (a, b) = (errors(&base.join("iterations.csv")), errors(&out.join("iterations.csv")));
    assert_eq!(a.len(), b.len());
    assert_ne!(a, b, "the new forces change the run");
    // The same for [model]: only its forces, the rest the plant's.
    let cfg = write(
        tmp.path(),
        "model.toml",
        "[model]\nforces = [\"u + m_p*l*theta_dot^2*sin(theta)\", \"1.01*m_p*g*l*sin(theta)\"]\n",
    );
    let out = tmp.path().join("model");
    let o = over_preset(&cfg, &out);
    assert!(o.status.success(), "{}", text(&o));
    assert_ne!(a, errors(&out.join("iterations.csv")), "the model's new forces change the run");
    // Renamed coordinates, the other equations the preset's: their old names are unknown, and named.
    let cfg = write(tmp.path(), "rename.toml", "[plant]\ncoordinates = [\"y\", \"phi\"]\nparameters = { m_c = 2.0 }\n");
    let out = tmp.path().join("rename");
    let o = run(&["run", "--preset", "cart-pole-equations", "--config", &cfg, "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("unknown name \"theta\"") && text(&o).contains("known: y, phi"), "{}", text(&o));
    assert!(!out.exists());
}

#[test]
fn a_whole_plant_over_a_preset_replaces_it() {
    let tmp = tempfile::tempdir().unwrap();
    // Every key of the first-order form: a new plant, none of the preset's keys (its parameters) kept.
    let whole = "[plant]\nstates = [\"p\", \"v\"]\nderivatives = [\"v\", \"m_c*u - p\"]\noutput = \"p\"\n\
                 initial_state = [0.0, 0.0]\n";
    let cfg = write(tmp.path(), "whole.toml", whole);
    let out = tmp.path().join("whole");
    let o = run(&["run", "--preset", "cart-pole-equations", "--config", &cfg, "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("unknown name \"m_c\""), "{}", text(&o));
    let cfg = write(tmp.path(), "whole.toml", &whole.replace("m_c*u", "u"));
    let o = run(&[
        "run",
        "--preset",
        "cart-pole-equations",
        "--config",
        &cfg,
        "--iterations",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    // A whole mass-matrix plant without its initial state: the message says why the preset's is not taken.
    let cfg = write(
        tmp.path(),
        "noinit.toml",
        "[plant]\ncoordinates = [\"x\", \"theta\"]\nvelocities = [\"x_dot\", \"theta_dot\"]\n\
         mass_matrix = [[\"2\", \"0\"], [\"0\", \"1\"]]\nforces = [\"u\", \"theta\"]\noutput = \"x\"\n",
    );
    let o = run(&[
        "run",
        "--preset",
        "cart-pole-equations",
        "--config",
        &cfg,
        "--out",
        tmp.path().join("n").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("initial_state is missing") && text(&o).contains("whole plant"), "{}", text(&o));
}

/// A two-state plant with no parameters and no units: x1'' + 2 x1' + x1 = u, output x1 - x1' (a zero at +1).
const BARE_PLANT: &str = "[plant]\nmodel = \"equations\"\nstates = [\"x1\", \"x2\"]\n\
                          derivatives = [\"x2\", \"-x1 - 2*x2 + u\"]\noutput = \"x1 - x2\"\n\
                          initial_state = [0.0, 0.0]\n[controller]\nrho = 10.0\nlearning_gain = 8.0\n\
                          [reference]\nshape = \"sine\"\n[simulation]\niterations = 3\n";

#[test]
fn analyze_and_compare_take_a_plant_without_parameters() {
    // No parameters, so no [robustness] parameters: analyze (and compare without --corners) run the nominal case.
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "bare.toml", BARE_PLANT);
    let out = tmp.path().join("a");
    let o = run(&["analyze", "--config", &cfg, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let summary = std::fs::read_to_string(out.join("analyze-summary.csv")).unwrap();
    assert_eq!(summary.lines().count(), 2, "the nominal case alone: {summary}");
    assert!(summary.lines().nth(1).unwrap().starts_with("nominal,"), "{summary}");
    let out = tmp.path().join("c");
    let o = run(&["compare", "--config", &cfg, "--laws", "paper,naive", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    // The corners still need parameters to vary.
    let o = run(&["robustness", "--config", &cfg, "--out", tmp.path().join("r").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("[robustness] parameters"), "{}", text(&o));
}

#[test]
fn a_plant_without_output_unit_prints_no_unit() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "bare.toml", BARE_PLANT);
    let out = tmp.path().join("o");
    let o = run(&["run", "--config", &cfg, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let log = text(&o);
    assert!(!log.contains("output unit"), "{log}");
    assert!(log.contains("below 1e-3: ") && log.contains(" at iteration 0 -> "), "{log}");
    // No excursion defined: the progress lines leave it out (it would print max|excursion| = 0.0000).
    assert!(!log.contains("max|excursion|") && log.contains("  max|u| = "), "{log}");
    // The robustness table's columns: no unit, no empty brackets.
    let body = std::fs::read_to_string(&cfg)
        .unwrap()
        .replace("-x1 - 2*x2", "-a*x1 - 2*x2")
        .replace("initial_state", "parameters = { a = 1.0 }\ninitial_state");
    let cfg = write(tmp.path(), "param.toml", &body);
    let o = run(&["robustness", "--config", &cfg, "--out", tmp.path().join("r").to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(!text(&o).contains("output unit") && !text(&o).contains("[]"), "{}", text(&o));
    assert!(text(&o).contains(" final "), "{}", text(&o));
}

/// `[plant] coulomb_friction` on a coordinate of an equations plant: the run sticks and slips (the switched
/// system differs from `friction_model = "sampled"`), config.toml writes the key and repeats the run; a
/// first-order plant, an unknown coordinate, a bad level and an unknown sub-key are exit 2 naming the key.
#[test]
fn coulomb_friction_on_an_equations_coordinate_runs_and_bad_ones_are_named() {
    let tmp = tempfile::tempdir().unwrap();
    let body = "[plant]\ndisturbance = [\"0.5*sin(2*pi*t) - 0.05*x_dot\", \"0\"]\n\
                coulomb_friction = { coordinate = \"x\", level = 0.5 }\n[simulation]\niterations = 3\n";
    let cfg = write(tmp.path(), "cf.toml", body);
    let (a, b, c) = (tmp.path().join("a"), tmp.path().join("b"), tmp.path().join("c"));
    let o = run(&["run", "--preset", "cart-pole-equations", "--config", &cfg, "--out", a.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let written = std::fs::read_to_string(a.join("config.toml")).unwrap();
    assert!(written.contains("coulomb_friction = { coordinate = \"x\", level = 0.5 }"), "{written}");
    let o = run(&["run", "--config", a.join("config.toml").to_str().unwrap(), "--out", b.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(errors(&a.join("iterations.csv")), errors(&b.join("iterations.csv")), "config.toml repeats the run");
    let sampled = write(
        tmp.path(),
        "s.toml",
        &format!("{body}\n").replace("[simulation]", "friction_model = \"sampled\"\n[simulation]"),
    );
    let o = run(&["run", "--preset", "cart-pole-equations", "--config", &sampled, "--out", c.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let (sw, sa) = (errors(&a.join("iterations.csv")), errors(&c.join("iterations.csv")));
    assert!((sw[0] - sa[0]).abs() > 1e-6 * sw[0], "switched {sw:?} and sampled {sa:?} should differ");
    let first_order = "[plant]\nmodel = \"equations\"\nstates = [\"x\"]\nderivatives = [\"u - x\"]\noutput = \"x\"\n\
                       initial_state = [0.0]\ncoulomb_friction = { coordinate = \"x\", level = 0.5 }\n";
    for (preset, body, needles) in [
        ("paper", first_order, &["[plant] coulomb_friction", "mass-matrix form"][..]),
        (
            "cart-pole-equations",
            "[plant]\ncoulomb_friction = { coordinate = \"y\", level = 0.5 }\n",
            &["\"y\" is not a coordinate"][..],
        ),
        (
            "cart-pole-equations",
            "[plant]\ncoulomb_friction = { coordinate = \"x\", level = -2.0 }\n",
            &["level", "-2"][..],
        ),
        (
            "cart-pole-equations",
            "[plant]\ncoulomb_friction = { coordinate = \"x\", level = 1.0, viscous = 2.0 }\n",
            &["viscous"][..],
        ),
    ] {
        let cfg = write(tmp.path(), "bad.toml", body);
        let out = tmp.path().join("bad");
        let o = run(&["run", "--preset", preset, "--config", &cfg, "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{body}: {}", text(&o));
        for n in needles {
            assert!(text(&o).contains(n), "{body}: should name {n}: {}", text(&o));
        }
        assert!(!out.join("iterations.csv").exists(), "{body}: nothing written");
    }
}
