//! Square multi-input plants (m inputs = m tracked outputs) end to end: the `pvtol` and `quadruple-tank`
//! presets learn, their CSVs carry one column per output and input, the model-error cases converge under
//! harmonic-newton, the printed config repeats the run, bad multi-input configs are named, and a run whose
//! decoupling matrix turns singular stops with exit 3. Also the sampled m x m learning map of the linearized
//! loop against `(j w + rho)^-1 D`, and the single-input presets against reference files of the commit
//! before the multi-input work.

use std::path::Path;
use std::process::Command;

use nalgebra::{Complex, DMatrix};

mod common;
use common::{run, text, write};

/// A CSV: its header and its rows of numbers.
struct Table {
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl Table {
    fn read(path: &Path) -> Table {
        let body = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut lines = body.lines();
        let header: Vec<String> = lines.next().unwrap().split(',').map(str::to_string).collect();
        let rows: Vec<Vec<f64>> = lines
            .map(|l| {
                l.split(',')
                    .map(|v| v.parse::<f64>().unwrap_or_else(|e| panic!("{}: {v}: {e}", path.display())))
                    .collect()
            })
            .collect();
        for r in &rows {
            assert_eq!(r.len(), header.len(), "{}: a row of the wrong length", path.display());
        }
        Table { header, rows }
    }

    fn col(&self, name: &str) -> Vec<f64> {
        let c =
            self.header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}: {:?}", self.header));
        self.rows.iter().map(|r| r[c]).collect()
    }
}

/// The two presets: name, output names, input names, peak-to-peak of each output's reference.
const PRESETS: [(&str, [&str; 2], [&str; 2], f64); 2] =
    [("pvtol", ["x", "y"], ["thrust", "moment"], 1.0), ("quadruple-tank", ["h1", "h2"], ["v1", "v2"], 1.0)];

/// (a) True plant = model, the paper law: ||x_e||_T falls 100x within 30 iterations, and the outputs.
#[test]
fn both_presets_learn_100x_with_per_output_columns_and_figures() {
    let tmp = tempfile::tempdir().unwrap();
    for (preset, outputs, inputs, _) in PRESETS {
        let out = tmp.path().join(preset);
        let o = run(&["run", "--preset", preset, "--iterations", "30", "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{preset}: {}", text(&o));
        let it = Table::read(&out.join("iterations.csv"));
        assert_eq!(it.rows.len(), 30, "{preset}");
        let xe = it.col("error_rms");
        eprintln!("{preset}: ||x_e||_T {:e} -> {:e}", xe[0], xe[29]);
        assert!(xe[29] < xe[0] / 100.0, "{preset}: {:e} -> {:e}", xe[0], xe[29]);
        // Exactly the two per-output columns.
        let per: Vec<&String> = it.header.iter().filter(|h| h.starts_with("error_rms_") && *h != "error_rms").collect();
        let want: Vec<String> = outputs.iter().map(|n| format!("error_rms_{n}")).collect();
        assert_eq!(per, want.iter().collect::<Vec<_>>(), "{preset}: {:?}", it.header);
        let (a, b) = (it.col(&want[0]), it.col(&want[1]));
        for k in 0..30 {
            let sum = a[k] * a[k] + b[k] * b[k];
            let m2 = xe[k] * xe[k];
            assert!(
                (m2 - sum).abs() <= 1e-9 * m2,
                "{preset} iteration {k}: error_rms^2 {m2:e}, sum of squares {sum:e}"
            );
        }
        let tr = std::fs::read_to_string(out.join("traces.csv")).unwrap();
        let header: Vec<&str> = tr.lines().next().unwrap().split(',').collect();
        let mut need: Vec<String> = Vec::new();
        for n in outputs {
            need.extend([format!("x_e_{n}"), format!("e_y_{n}"), format!("psi_{n}")]);
        }
        for n in inputs {
            need.extend([format!("u_{n}"), format!("v_{n}")]);
        }
        for c in &need {
            assert!(header.contains(&c.as_str()), "{preset}: traces.csv lacks {c}: {header:?}");
        }
        for f in ["fig6-output.svg", "fig6-output.png", "fig-input.svg", "convergence.svg", "summary.json"] {
            assert!(out.join(f).metadata().map(|m| m.len() > 0).unwrap_or(false), "{preset}: {f} missing");
        }
    }
}

/// (b) Model error, harmonic-newton: every output's ||x_e||_T below 1e-5 of its peak-to-peak within 20.
#[test]
fn model_error_cases_converge_under_harmonic_newton() {
    let tmp = tempfile::tempdir().unwrap();
    let cases = [("pvtol", "epsilon = 0.12", "epsilon = 0.1"), ("quadruple-tank", "gamma1 = 0.344", "gamma1 = 0.43")];
    for ((preset, plant, model), (_, outputs, _, p2p)) in cases.into_iter().zip(PRESETS) {
        let cfg = write(
            tmp.path(),
            &format!("{preset}.toml"),
            &format!(
                "[plant]\nparameters = {{ {plant} }}\n[model]\nparameters = {{ {model} }}\n\
                 [controller]\nlaw = \"harmonic-newton\"\n"
            ),
        );
        let out = tmp.path().join(preset);
        let o =
            run(&["run", "--preset", preset, "--config", &cfg, "--iterations", "20", "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{preset}: {}", text(&o));
        let it = Table::read(&out.join("iterations.csv"));
        assert_eq!(it.rows.len(), 20, "{preset}");
        for n in outputs {
            let e = it.col(&format!("error_rms_{n}"));
            eprintln!("{preset} {n}: {:e} -> {:e}", e[0], e[19]);
            assert!(e[19] < 1e-5 * p2p, "{preset} {n}: {e:?}");
        }
    }
}

/// (c) The printed pvtol config runs to the same numbers as the preset.
#[test]
fn printed_pvtol_config_gives_the_same_iterations() {
    let tmp = tempfile::tempdir().unwrap();
    let o = run(&["config", "--preset", "pvtol"]);
    assert!(o.status.success(), "{}", text(&o));
    let cfg = write(tmp.path(), "pvtol.toml", &String::from_utf8_lossy(&o.stdout));
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let oa = run(&["run", "--preset", "pvtol", "--iterations", "3", "--out", a.to_str().unwrap()]);
    let ob = run(&["run", "--config", &cfg, "--iterations", "3", "--out", b.to_str().unwrap()]);
    assert!(oa.status.success() && ob.status.success(), "{}{}", text(&oa), text(&ob));
    let (ta, tb) = (Table::read(&a.join("iterations.csv")), Table::read(&b.join("iterations.csv")));
    assert_eq!(ta.header, tb.header);
    assert_eq!(ta.rows.len(), 3);
    assert_eq!(tb.rows.len(), 3);
    for (ra, rb) in ta.rows.iter().zip(&tb.rows) {
        for (c, (x, y)) in ra.iter().zip(rb).enumerate() {
            assert!((x - y).abs() <= 1e-12 * x.abs().max(y.abs()) + 1e-300, "{}: {x:e} vs {y:e}", ta.header[c]);
        }
    }
}

/// The pvtol preset's text with `from` replaced by `to` (which must be there).
fn pvtol_with(from: &str, to: &str) -> String {
    let o = run(&["config", "--preset", "pvtol"]);
    assert!(o.status.success(), "{}", text(&o));
    let body = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(body.contains(from), "the printed pvtol config has no {from:?}:\n{body}");
    body.replacen(from, to, 1)
}

/// (d, f) Bad multi-input configs: exit 2, the key named, nothing written.
#[test]
fn bad_multi_input_configs_exit_2_and_name_the_key() {
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "pvtol",
            "[controller]\nlearning_gain = -8.0\nlearning_rate = -2.0\n".into(),
            vec!["learning_gain", "learning_rate"],
        ),
        ("pvtol", "[reference.outputs.nope]\ndelay_s = 1.0\n".into(), vec!["nope"]),
        ("pvtol", "[reference.outputs.x]\nperiod_s = 10.0\n".into(), vec!["period_s"]),
        // learning_gain alone on a 2-input plant (it replaces the preset's learning_rate).
        (
            "pvtol",
            "[controller]\nlearning_gain = -8.0\n".into(),
            vec!["[controller] learning_gain = -8", "learning_rate"],
        ),
    ];
    let mut cases: Vec<(&str, String, Vec<&str>)> = cases;
    // A non-square plant: two inputs, one tracked output.
    cases.push(("paper", pvtol_with("outputs = [\"x\", \"y\"]", "outputs = [\"x\"]"), vec!["outputs"]));
    for (preset, body, needles) in cases {
        let tmp = tempfile::tempdir().unwrap();
        let cfg = write(tmp.path(), "case.toml", &body);
        let out = tmp.path().join("out");
        let o =
            run(&["run", "--preset", preset, "--config", &cfg, "--iterations", "2", "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{body}: {}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        for n in needles {
            assert!(err.contains(n), "{body}: stderr should name {n}: {err}");
        }
        assert!(!out.exists(), "{body}: nothing written");
        assert!(!text(&o).contains("nmp-ilc run:"), "{body}: refused before the run: {}", text(&o));
    }
}

/// (d) The quadruple tank with gamma1 = 0 in plant and model: D = diag(0, ..) is singular.
#[test]
fn singular_decoupling_matrix_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(
        tmp.path(),
        "case.toml",
        // The equilibrium of gamma1 = 0 at v = 3.15 V (h1 = h3, sqrt(2 g h1) = (1 - gamma2) k2 v / a1, ..), so
        // that the equilibrium check passes and the design meets D; h2 = 28.2 cm needs max_excursion > 18.
        "[plant]\nparameters = { gamma1 = 0.0 }\n\
         initial_state = [4.730260670665678, 28.22968893872779, 4.730260670665678, 15.34728963887265]\n\
         equilibrium_state = [4.730260670665678, 28.22968893872779, 4.730260670665678, 15.34728963887265]\n\
         [model]\nparameters = { gamma1 = 0.0 }\n[simulation]\nmax_excursion = 30.0\n",
    );
    let out = tmp.path().join("out");
    let o = run(&[
        "run",
        "--preset",
        "quadruple-tank",
        "--config",
        &cfg,
        "--iterations",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr).to_lowercase();
    eprintln!("gamma1 = 0: exit {:?}: {err}", o.status.code());
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(err.contains("decoupling") && err.contains("d = "), "names D: {err}");
    assert!(err.contains("condition number") || err.contains("rank"), "says how: {err}");
    assert!(!out.exists());
}

/// (d) A law that is single-input only on a 2-input plant: refused, naming the law and saying single-input.
#[test]
fn single_input_laws_refuse_a_two_input_plant() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "case.toml", "[controller]\nlaw = \"gradient\"\n");
    let out = tmp.path().join("out");
    let o = run(&["run", "--preset", "pvtol", "--config", &cfg, "--iterations", "2", "--out", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr).to_lowercase();
    eprintln!("gradient on pvtol: exit {:?}: {err}", o.status.code());
    assert!(matches!(o.status.code(), Some(2) | Some(3)), "{}", text(&o));
    assert!(err.contains("gradient"), "names the law: {err}");
    assert!(err.contains("single-input") || err.contains("single input") || err.contains("m = 1"), "{err}");
}

/// `model-inverse` on a square plant applies v_d learned on the simulated nominal model for both inputs:
/// with the true plant equal to the model it tracks from iteration 0 (below 1e-5 of each output's
/// peak-to-peak of 1), the same every iteration.
#[test]
fn the_model_inverse_tracks_a_two_input_plant_from_the_start() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "case.toml", "[controller]\nlaw = \"model-inverse\"\n");
    let out = tmp.path().join("out");
    let o = run(&["run", "--preset", "pvtol", "--config", &cfg, "--iterations", "3", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let t = Table::read(&out.join("iterations.csv"));
    for name in ["error_rms_x", "error_rms_y"] {
        let e = t.col(name);
        assert!(e[0] < 1e-5, "{name}: {e:?}");
        assert!(e.iter().all(|&x| (x - e[0]).abs() <= 1e-12 * e[0]), "{name} changed without learning: {e:?}");
    }
}

/// (2) On the linearized loop of both presets the sampled m x m learning map equals `(j w + rho)^-1 D` at
/// low harmonics within a tolerance proportional to w h (the zero-order hold's half-sample delay), exactly
/// (1e-9) at w = 0; and D is the presets' documented decoupling matrix.
#[test]
fn sampled_square_map_is_d_over_jw_plus_rho_at_low_harmonics() {
    let cases: [(&str, [[f64; 2]; 2]); 2] =
        [("pvtol", [[0.0, 0.1], [1.0, 0.0]]), ("quadruple-tank", [[0.048221, 0.0], [0.0, 0.034956]])];
    for (preset, want_d) in cases {
        let setup = nmp_ilc_config::config::preset(preset).unwrap();
        let g = setup.one_experiment().unwrap();
        assert_eq!(g.channels(), 2, "{preset}");
        let controller = g.controller().unwrap();
        let design = controller.design();
        let d = design.decoupling().clone();
        let rho = design.rho();
        assert_eq!((d.nrows(), d.ncols()), (2, 2), "{preset}");
        for i in 0..2 {
            for j in 0..2 {
                assert!((d[(i, j)] - want_d[i][j]).abs() < 1e-5, "{preset}: D = {d}");
            }
        }
        let max_harmonic = 10;
        let map = g.nominal_map(nmp_ilc::NominalMapKind::Sampled, max_harmonic).unwrap();
        let (samples, values) = match map.table() {
            Some((samples, values)) => (samples, values.to_vec()),
            None => panic!("{preset}: not a tabulated map: {map:?}"),
        };
        let h = g.simulation.step_s;
        let period = g.reference.period_s;
        assert_eq!(samples, (period / h).round() as usize, "{preset}");
        assert_eq!(values.len(), max_harmonic + 1, "{preset}");
        let dc = d.map(|v| Complex::new(v, 0.0));
        let mut worst: f64 = 0.0;
        for (k, hk) in values.iter().enumerate() {
            let w = 2.0 * std::f64::consts::PI * k as f64 / period;
            let want: DMatrix<Complex<f64>> = &dc / Complex::new(rho, w);
            let err = (hk - &want).norm();
            let scale = want.norm();
            // The hold's delay e^{-j w h / 2}: |H_h - H| ~ (w h / 2) |H|; allow w h (twice) plus rounding.
            let tol = (w * h + 1e-9) * scale;
            if k > 0 {
                worst = worst.max(err / scale / (w * h));
            } else {
                eprintln!("{preset}: at w = 0 |H_h - D/rho| / |D/rho| = {:e}", err / scale);
            }
            assert!(
                err <= tol,
                "{preset} harmonic {k} (w = {w}): |H_h - D/(jw+rho)| = {err:e} > {tol:e}\n{hk}\n{want}"
            );
        }
        eprintln!("{preset}: D = {d} rho = {rho}, worst |H_h - H| / (|H| w h) = {worst:e}");
    }
}

/// The columns every iterations.csv had before the multi-input work.
const ITERATION_COLUMNS: [&str; 9] = [
    "iteration",
    "error_rms",
    "redefined_error_rms",
    "error_max",
    "excursion_max",
    "input_max",
    "feedforward_rms",
    "psi_rms",
    "saturated_fraction",
];

/// (3) The m = 1 path unchanged: the single-input equations presets (paper law, 30 iterations) reproduce the
/// iterations.csv of the commit before the multi-input work (tests/data/<preset>_iterations.csv) to 1e-12
/// relative per value.
#[test]
fn single_input_presets_reproduce_the_pre_multi_input_numbers() {
    let tmp = tempfile::tempdir().unwrap();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    for preset in ["cart-pole-equations", "furuta", "double-cart-pole"] {
        let out = tmp.path().join(preset);
        let o = run(&["run", "--preset", preset, "--iterations", "30", "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{preset}: {}", text(&o));
        let mut old = Table::read(&data.join(format!("{preset}_iterations.csv")));
        // Written before issue 17's names: its columns read through the rename table.
        old.header = nmp_ilc_config::names::current_header(&old.header);
        let new = Table::read(&out.join("iterations.csv"));
        assert_eq!(old.header, ITERATION_COLUMNS.to_vec(), "{preset}: the reference file's columns");
        assert_eq!(old.rows.len(), 30, "{preset}");
        assert_eq!(new.rows.len(), old.rows.len(), "{preset}");
        let mut worst: f64 = 0.0;
        for c in ITERATION_COLUMNS {
            for (k, (x, y)) in old.col(c).iter().zip(new.col(c)).enumerate() {
                let diff = (x - y).abs();
                assert!(
                    diff <= 1e-12 * x.abs().max(y.abs()) + 1e-300,
                    "{preset} iteration {k} {c}: before {x:e}, now {y:e}"
                );
                if diff > 0.0 {
                    worst = worst.max(diff / x.abs().max(y.abs()));
                }
            }
        }
        eprintln!("{preset}: largest relative difference {worst:e}");
    }
}

/// (e) A 2-input plant whose decoupling matrix D(z) = [[1, q], [q, 1]] (det 1 - q^2) is regular at the
/// equilibrium q = 0 but whose reference (q from 0 to 3) drives q across |q| = 1: the run stops with exit 3,
/// the reason naming det D, and keeps what it had.
#[test]
fn a_run_whose_decoupling_determinant_changes_sign_stops_with_exit_3() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(
        tmp.path(),
        "det.toml",
        r#"[plant]
model = "equations"
states = ["q", "w", "s"]
inputs = ["u1", "u2"]
derivatives = ["u1 + q*u2", "q*u1 + u2", "-s + q"]
outputs = ["q", "w"]
initial_state = [0.0, 0.0, 0.0]
equilibrium_input = [0.0, 0.0]
[controller]
rho = 1.0
learning_rate = -1.0
[reference]
shape = "s-curve"
period_s = 10.0
peak_to_peak = 3.0
transition_s = 2.0
[simulation]
step_s = 0.01
iterations = 10
max_excursion = 100.0
"#,
    );
    let out = tmp.path().join("out");
    let o = run(&["run", "--config", &cfg, "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["diverged"], serde_json::Value::Bool(true));
    let reason = summary["reason"].as_str().unwrap();
    eprintln!("det D sign change: {reason}");
    assert!(reason.contains("det D") && reason.contains("decoupling"), "{reason}");
    // It says when, and the determinant it saw has left the design's sign (det D(z_eq) = 1 > 0).
    assert!(reason.contains("t = "), "{reason}");
    let det: f64 = reason.split("det D(z) = ").nth(1).unwrap().split(',').next().unwrap().parse().unwrap();
    assert!(det <= 1e-6, "{reason}");
    let rows = Table::read(&out.join("iterations.csv")).rows.len();
    assert!((1..10).contains(&rows), "kept {rows} iterations");
}

/// The reference.csv of a 2-output run holds each output's own reference over the whole period: pvtol's
/// y is x a quarter period (5 s) later.
#[test]
fn reference_csv_holds_every_outputs_reference() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("pvtol");
    let o = run(&["run", "--preset", "pvtol", "--iterations", "1", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let body = std::fs::read_to_string(out.join("reference.csv")).unwrap();
    let mut lines = body.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let (cx, cy) =
        (header.iter().position(|h| *h == "p_d_x").unwrap(), header.iter().position(|h| *h == "p_d_y").unwrap());
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert!(rows.len() >= 2000, "{} rows", rows.len());
    let value = |i: usize, c: usize| -> f64 {
        rows[i][c].parse().unwrap_or_else(|_| panic!("row {i} column {}: {:?}", header[c], rows[i][c]))
    };
    // h = 0.01 s: 500 samples = 5 s.
    for i in 500..2000 {
        let (y, x) = (value(i, cy), value(i - 500, cx));
        assert!((y - x).abs() < 1e-9, "t = {} s: p_d_y {y}, p_d_x 5 s earlier {x}", i as f64 * 0.01);
    }
}

/// A preset that converges prints no warning that it will diverge.
#[test]
fn the_multi_input_presets_warn_of_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    for (preset, ..) in PRESETS {
        let out = tmp.path().join(preset);
        let o = run(&["run", "--preset", preset, "--iterations", "1", "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{preset}: {}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("warning"), "{preset}: {err}");
    }
}

/// traces.csv of a 2-output run has the stable inversion's unstable component eps_1 (pvtol and the quadruple
/// tank have one unstable zero each).
#[test]
fn traces_csv_has_the_unstable_component_for_two_outputs() {
    let tmp = tempfile::tempdir().unwrap();
    for (preset, ..) in PRESETS {
        let out = tmp.path().join(preset);
        let o = run(&["run", "--preset", preset, "--iterations", "1", "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{preset}: {}", text(&o));
        let t = Table::read(&out.join("traces.csv"));
        let eps = t.col("eps_1");
        assert!(eps.iter().any(|e| *e != 0.0), "{preset}: eps_1 all zero");
    }
}

/// The external-plant protocol with two inputs: `examples/plants/quadruple_tank.py` (the preset's true plant in
/// Python, RK4 with the same step) in place of the simulation gives the same iterations (to 1e-9: the two RK4s
/// round differently).
#[test]
fn an_external_two_input_plant_reproduces_the_simulated_run() {
    let tmp = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().unwrap();
    let (a, b) = (tmp.path().join("sim"), tmp.path().join("ext"));
    let oa = run(&["run", "--preset", "quadruple-tank", "--iterations", "3", "--out", a.to_str().unwrap()]);
    let ob = Command::new(env!("CARGO_BIN_EXE_nmp-ilc"))
        .args(["run", "--preset", "quadruple-tank", "--iterations", "3", "--out", b.to_str().unwrap()])
        .args(["--plant-command", "python3 examples/plants/quadruple_tank.py"])
        .current_dir(root)
        .output()
        .expect("the binary runs");
    assert!(oa.status.success() && ob.status.success(), "{}{}", text(&oa), text(&ob));
    let (ta, tb) = (Table::read(&a.join("iterations.csv")), Table::read(&b.join("iterations.csv")));
    assert_eq!(ta.header, tb.header);
    assert_eq!((ta.rows.len(), tb.rows.len()), (3, 3));
    for name in ["error_rms", "error_rms_h1", "error_rms_h2", "input_max", "feedforward_rms"] {
        for (x, y) in ta.col(name).iter().zip(tb.col(name)) {
            assert!((x - y).abs() <= 1e-9 * x.abs().max(y.abs()), "{name}: {x:e} vs {y:e}");
        }
    }
    // The learning went on: iteration 2 is well below iteration 0.
    let xe = tb.col("error_rms");
    assert!(xe[2] < 0.1 * xe[0], "{xe:?}");
}

/// A rig delay on a plant with two inputs: refused with exit 2 naming delay_samples (a square plant's laws are
/// built without a delay), not a panic.
#[test]
fn a_rig_delay_on_a_two_input_plant_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = write(tmp.path(), "delay.toml", "[rig]\ndelay_samples = 2\n");
    let out = tmp.path().join("out");
    let o = run(&["run", "--preset", "pvtol", "--config", &cfg, "--iterations", "2", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("delay_samples"), "{}", text(&o));
}
