//! Every result kept: today's outputs against the ones frozen in `tests/data/frozen/` by
//! `scripts/freeze-outputs` on the commit named in `tests/data/frozen/COMMIT` (the one before the one-stack
//! refactor, issue 16), with the tolerances:
//! - `run` of every preset: every column of iterations.csv within 1e-9 relative per iteration, and the
//!   numbers of summary.json (but the compute time); the rig presets (`ip02`, `furuta-rig`, quantized) so with
//!   `[rig]` effects off, and with them on final and minimum errors within 20 % and the first iteration below
//!   1e-3 within 2;
//! - the external-plant protocol (the step API behind it) within 1e-9;
//! - `robustness --preset paper-fig9`: final errors within 1e-6; `sweep`: drawn columns byte-identical, results
//!   within 1e-9 (1e-6 with Coulomb friction); `compare` within 1e-9 but harmonic-newton at Coulomb corners
//!   (same outcome, first iteration below each tolerance within one); `analyze` within 1e-9.
//!
//! Columns renamed since the freeze (issue 17) are looked up through the one rename table,
//! [`nmp_ilc_config::names`] (the values must not change).
mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use common::{run, text};
use nmp_ilc_config::names::current_name;

fn frozen(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/frozen").join(name)
}

/// The `[rig]` section with every effect off (as `scripts/freeze-outputs` writes it).
const RIG_OFF: &str = "[rig]\ndelay_samples = 0\nquantization = []\nnoise_std = []\nvelocity_estimate = \"measured\"\n\
velocity_filter_hz = 0.0\ninput_limit = 0.0\n";

/// A CSV file as text cells.
struct Csv {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Csv {
    fn read(path: &Path) -> Csv {
        let mut reader = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let header = reader.headers().unwrap().iter().map(str::to_string).collect();
        let rows = reader
            .records()
            .map(|r| r.unwrap_or_else(|e| panic!("{}: {e}", path.display())).iter().map(str::to_string).collect())
            .collect();
        Csv { header, rows }
    }

    /// The column `name` of a frozen file in this (newer) file: the same name or its rename.
    fn column(&self, name: &str) -> Option<usize> {
        let renamed = current_name(name);
        self.header.iter().position(|h| h == name || *h == renamed)
    }

    /// Rows sorted by the text of column 0 read as a number (a sweep's rows arrive in completion order).
    fn sorted_by_first_column(mut self) -> Csv {
        self.rows.sort_by(|a, b| {
            let (x, y) = (a[0].parse::<f64>().unwrap_or(f64::NAN), b[0].parse::<f64>().unwrap_or(f64::NAN));
            x.total_cmp(&y)
        });
        self
    }
}

/// How closely a cell must agree with its frozen value.
#[derive(Clone, Copy, Debug)]
enum Tolerance {
    /// The same text.
    Exact,
    /// Numbers within this relative difference; other text equal. A `reason` compares its words only (the
    /// numbers in it are printed short).
    Relative(f64),
    /// Not compared.
    Skip,
}

fn relative_difference(a: f64, b: f64) -> f64 {
    // Equal values (infinities and zeros included) and two NaNs do not differ; nor do two subnormal numbers
    // (below 2.2e-308 a float has fewer significant bits, the last of them rounding: a state decayed to 1e-322).
    let subnormal = |x: f64| x.abs() < f64::MIN_POSITIVE;
    if a.total_cmp(&b).is_eq() || (a.is_nan() && b.is_nan()) || (a - b).abs() <= 0.0 || (subnormal(a) && subnormal(b)) {
        return 0.0;
    }
    (a - b).abs() / a.abs().max(b.abs())
}

/// The words of a message (its numbers replaced by `#`) and its numbers, in order.
fn words(message: &str) -> (Vec<&str>, Vec<f64>) {
    let (mut words, mut numbers) = (Vec::new(), Vec::new());
    for w in message.split(|c: char| c.is_whitespace() || c == ',') {
        match w.trim_matches(|c: char| "()[]{}:;\"'".contains(c)).parse::<f64>() {
            Ok(x) => {
                words.push("#");
                numbers.push(x);
            }
            Err(_) => words.push(w),
        }
    }
    (words, numbers)
}

/// Whether two messages say the same, their numbers within `tol` relative.
/// Messages reworded since the freeze (CHANGELOG), as (frozen, today's) text: applied to a frozen message
/// before its words are compared (its numbers are compared as they are).
const REWORDED: [(&str, &str); 2] = [
    // Issue 22: the growth message no longer calls the error's unit `m` (the library knows no unit).
    (" m at iteration ", " (the output's unit) at iteration "),
    (" m (iteration ", " (iteration "),
];

fn same_message(frozen: &str, now: &str, tol: f64) -> bool {
    let frozen = REWORDED.iter().fold(frozen.to_string(), |text, (old, new)| text.replace(old, new));
    let ((fw, fx), (nw, nx)) = (words(&frozen), words(now));
    fw == nw && fx.iter().zip(&nx).all(|(&a, &b)| relative_difference(a, b) <= tol)
}

/// Compares one cell; Err names what differs.
fn cell(frozen: &str, now: &str, column: &str, tolerance: Tolerance) -> Result<f64, String> {
    match tolerance {
        Tolerance::Skip => Ok(0.0),
        Tolerance::Exact if frozen == now => Ok(0.0),
        Tolerance::Exact => Err(format!("{column}: frozen {frozen:?}, now {now:?} (must be identical)")),
        Tolerance::Relative(tol) => match (frozen.parse::<f64>(), now.parse::<f64>()) {
            (Ok(a), Ok(b)) => {
                let d = relative_difference(a, b);
                if d <= tol {
                    Ok(d)
                } else {
                    Err(format!("{column}: frozen {a:e}, now {b:e} (relative {d:e} > {tol:e})"))
                }
            }
            _ if column == "reason" && same_message(frozen, now, tol) => Ok(0.0),
            _ if frozen == now => Ok(0.0),
            _ => Err(format!("{column}: frozen {frozen:?}, now {now:?}")),
        },
    }
}

/// Compares a frozen CSV with today's, column by frozen column; `tolerance(column, frozen row)` says how.
/// Returns the largest relative difference seen.
fn compare_csv(what: &str, frozen: &Csv, now: &Csv, tolerance: impl Fn(&str, &[String]) -> Tolerance) -> f64 {
    assert_eq!(now.rows.len(), frozen.rows.len(), "{what}: rows now {}, frozen {}", now.rows.len(), frozen.rows.len());
    let mut worst: f64 = 0.0;
    let mut failures = Vec::new();
    for (c, name) in frozen.header.iter().enumerate() {
        let Some(n) = now.column(name) else { panic!("{what}: no column {name} (or its rename) in {:?}", now.header) };
        for (i, (f, t)) in frozen.rows.iter().zip(&now.rows).enumerate() {
            match cell(&f[c], &t[n], name, tolerance(name, f)) {
                Ok(d) => worst = worst.max(d),
                Err(e) => failures.push(format!("row {i}: {e}")),
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{what}: {} cells differ:\n{}",
        failures.len(),
        failures[..failures.len().min(20)].join("\n")
    );
    eprintln!("{what}: largest relative difference {worst:e}");
    worst
}

/// The numbers and strings of a frozen summary.json against today's (keys looked up through [`current_name`]),
/// numbers within `tol` relative (or 1e-12 apart: eigenvalues' imaginary parts near zero), but the compute time.
fn compare_json(what: &str, frozen: &serde_json::Value, now: &serde_json::Value, tol: f64, failures: &mut Vec<String>) {
    use serde_json::Value;
    match (frozen, now) {
        (Value::Object(f), Value::Object(n)) => {
            for (key, fv) in f {
                if key == "compute_s" {
                    continue;
                }
                match n.get(key).or_else(|| n.get(current_name(key).as_ref())) {
                    Some(nv) => compare_json(&format!("{what}.{key}"), fv, nv, tol, failures),
                    None => failures.push(format!("{what}.{key}: missing now")),
                }
            }
        }
        (Value::Array(f), Value::Array(n)) if f.len() == n.len() => {
            for (i, (fv, nv)) in f.iter().zip(n).enumerate() {
                compare_json(&format!("{what}[{i}]"), fv, nv, tol, failures);
            }
        }
        (Value::Number(f), Value::Number(n)) => {
            let (a, b) = (f.as_f64().unwrap(), n.as_f64().unwrap());
            let d = relative_difference(a, b);
            if d > tol && (a - b).abs() > 1e-12 {
                failures.push(format!("{what}: frozen {a:e}, now {b:e} (relative {d:e})"));
            }
        }
        (Value::String(f), Value::String(n)) if what.ends_with("reason") && same_message(f, n, tol) => {}
        (f, n) if f == n => {}
        (f, n) => failures.push(format!("{what}: frozen {f}, now {n}")),
    }
}

fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Runs `nmp-ilc args... --out DIR` and returns DIR.
fn run_into(tmp: &Path, name: &str, args: &[&str]) -> PathBuf {
    let out = tmp.join(name);
    let mut all = args.to_vec();
    all.extend(["--out", out.to_str().unwrap()]);
    let o = run(&all);
    assert!(o.status.success(), "{name}: nmp-ilc {args:?} failed: {}", text(&o));
    out
}

fn all_relative(tol: f64) -> impl Fn(&str, &[String]) -> Tolerance {
    move |_, _| Tolerance::Relative(tol)
}

/// Every unquantized preset: iterations.csv within 1e-9 relative, summary.json's numbers within 1e-9.
#[test]
fn every_preset_reproduces_its_frozen_iterations_and_summary() {
    let tmp = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    for preset in [
        "paper",
        "paper-fig9",
        "paper-fig9-viscous",
        "cart-pole-equations",
        "furuta",
        "double-cart-pole",
        "pvtol",
        "quadruple-tank",
    ] {
        let out = run_into(tmp.path(), preset, &["run", "--preset", preset]);
        let (f, n) =
            (Csv::read(&frozen(&format!("run/{preset}-iterations.csv"))), Csv::read(&out.join("iterations.csv")));
        compare_csv(preset, &f, &n, all_relative(1e-9));
        let (f, n) = (read_json(&frozen(&format!("run/{preset}-summary.json"))), read_json(&out.join("summary.json")));
        compare_json(preset, &f, &n, 1e-9, &mut failures);
    }
    assert!(failures.is_empty(), "summary.json differs:\n{}", failures.join("\n"));
}

/// The quantized rig presets: with `[rig]` off every column within 1e-9; with it on (a 1e-13 change of the
/// gain moves a quantized run by 10 %) the final and minimum errors within 20 %, the first iteration below
/// 1e-3 within 2.
#[test]
fn rig_presets_reproduce_their_frozen_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let rig_off = tmp.path().join("rig-off.toml");
    std::fs::write(&rig_off, RIG_OFF).unwrap();
    for preset in ["ip02", "furuta-rig"] {
        let name = format!("{preset}-rig-off");
        let out = run_into(tmp.path(), &name, &["run", "--preset", preset, "--config", rig_off.to_str().unwrap()]);
        let (f, n) =
            (Csv::read(&frozen(&format!("run/{name}-iterations.csv"))), Csv::read(&out.join("iterations.csv")));
        compare_csv(&name, &f, &n, all_relative(1e-9));

        let out = run_into(tmp.path(), preset, &["run", "--preset", preset]);
        let (f, n) = (read_json(&frozen(&format!("run/{preset}-summary.json"))), read_json(&out.join("summary.json")));
        let number = |v: &serde_json::Value, old: &str| {
            v.get(old).or_else(|| v.get(current_name(old).as_ref())).and_then(|x| x.as_f64())
        };
        for old in ["final_xe_rms_m", "min_xe_rms_m"] {
            let (a, b) = (number(&f, old).unwrap(), number(&n, old).unwrap());
            assert!(relative_difference(a, b) <= 0.2, "{preset} {old}: frozen {a:e}, now {b:e} (more than 20 % apart)");
        }
        let below = |v: &serde_json::Value| v["first_iteration_below_1e-3"].as_f64();
        match (below(&f), below(&n)) {
            (Some(a), Some(b)) => assert!((a - b).abs() <= 2.0, "{preset}: first below 1e-3 frozen {a}, now {b}"),
            (a, b) => assert_eq!(a, b, "{preset}: first below 1e-3"),
        }
    }
}

/// The external-plant protocol against the Python plants of `examples/plants/`: within 1e-9.
#[test]
fn external_plants_reproduce_their_frozen_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    for (name, preset, script) in [
        ("external-paper", "paper", "cart_pole.py"),
        ("external-quadruple-tank", "quadruple-tank", "quadruple_tank.py"),
    ] {
        let command = format!("python3 {}", root.join("examples/plants").join(script).display());
        let out =
            run_into(tmp.path(), name, &["run", "--preset", preset, "--iterations", "5", "--plant-command", &command]);
        let (f, n) =
            (Csv::read(&frozen(&format!("run/{name}-iterations.csv"))), Csv::read(&out.join("iterations.csv")));
        compare_csv(name, &f, &n, all_relative(1e-9));
    }
}

/// `robustness --preset paper-fig9`: the final (and minimum) errors of every case within 1e-6 relative, the
/// cases' other columns as frozen.
#[test]
fn robustness_reproduces_its_frozen_final_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let out = run_into(tmp.path(), "robustness", &["robustness", "--preset", "paper-fig9"]);
    let f = Csv::read(&frozen("campaigns/robustness-paper-fig9-robustness-summary.csv"));
    compare_csv("robustness", &f, &Csv::read(&out.join("robustness-summary.csv")), all_relative(1e-6));
}

/// `sweep`: the drawn columns (every column before the first result) byte-identical, the results within 1e-9
/// relative (1e-6 with Coulomb friction), rows matched by sample index.
#[test]
fn sweeps_reproduce_their_frozen_samples() {
    let tmp = tempfile::tempdir().unwrap();
    for (name, args, tol) in [
        ("sweep-paper", &["--preset", "paper", "--samples", "16"][..], 1e-9),
        (
            "sweep-paper-fig9-coulomb",
            &["--preset", "paper-fig9", "--samples", "8", "--vary-friction", "--vary-disturbance"][..],
            1e-6,
        ),
        ("sweep-furuta", &["--preset", "furuta", "--samples", "8"][..], 1e-9),
    ] {
        let mut all = vec!["sweep", "--threads", "2"];
        all.extend(args);
        let out = run_into(tmp.path(), name, &all);
        let f = Csv::read(&frozen(&format!("campaigns/{name}-samples.csv"))).sorted_by_first_column();
        let n = Csv::read(&out.join("samples.csv")).sorted_by_first_column();
        let first_result = f.header.iter().position(|h| current_name(h) == "final_error_rms").expect("a result column");
        let drawn: Vec<String> = f.header[..first_result].to_vec();
        compare_csv(name, &f, &n, |column, _| {
            if drawn.iter().any(|d| d == column) { Tolerance::Exact } else { Tolerance::Relative(tol) }
        });
    }
}

/// `compare`: every law within 1e-9, per iteration and in the summary; at the Coulomb corners of
/// `paper-fig9` harmonic-newton (whose step bound reacts to stick-slip) with the same outcome and each first
/// iteration below a tolerance within one.
#[test]
fn compare_reproduces_its_frozen_laws() {
    let tmp = tempfile::tempdir().unwrap();
    let out = run_into(tmp.path(), "compare-paper", &["compare", "--preset", "paper"]);
    for file in ["compare-summary.csv", "compare.csv"] {
        let f = Csv::read(&frozen(&format!("campaigns/compare-paper-{file}")));
        // The summary within 1e-9. Per iteration, the values at a floor differ by more: the errors of the laws
        // that reach the discretization floor (model-inverse from the start, ye_rms 1.5e-6 against an output
        // of 0.1 m; the converged xe_max of 2e-7 of harmonic-inverse, harmonic-newton and norm-optimal: up to
        // 1.9e-9) and none's state decaying towards 1e-300 (u_max 2e-231: 8.8e-9): 1e-15 or less in absolute
        // terms, the rounding of the feedback gain the general design computes (K_phi = K_(15) to rounding,
        // tests/one_stack.rs), amplified by cancellation. Cells below 1e-5 (1e-4 of the output) within 1e-8,
        // every other cell within 1e-9.
        let csv = Csv::read(&out.join(file));
        let at_floor = |value: &str| value.parse::<f64>().is_ok_and(|v| v.abs() < 1e-5);
        compare_csv(&format!("compare paper {file}"), &f, &csv, |column, row| {
            let c = f.column(column).unwrap_or(0);
            let floor = file == "compare.csv" && at_floor(&row[c]);
            Tolerance::Relative(if floor { 1e-8 } else { 1e-9 })
        });
    }
    let ten = tmp.path().join("ten.toml");
    std::fs::write(&ten, "[simulation]\niterations = 10\n").unwrap();
    let laws = "paper,naive,harmonic-inverse,harmonic-newton";
    let args = ["compare", "--preset", "quadruple-tank", "--config", ten.to_str().unwrap(), "--laws", laws];
    let out = run_into(tmp.path(), "compare-tank", &args);
    for file in ["compare-summary.csv", "compare.csv"] {
        let f = Csv::read(&frozen(&format!("campaigns/compare-quadruple-tank-{file}")));
        compare_csv(&format!("compare quadruple-tank {file}"), &f, &Csv::read(&out.join(file)), all_relative(1e-9));
    }

    let out = run_into(tmp.path(), "compare-corners", &["compare", "--preset", "paper-fig9", "--corners"]);
    let f = Csv::read(&frozen("campaigns/compare-paper-fig9-corners-compare-summary.csv"));
    let n = Csv::read(&out.join("compare-summary.csv"));
    compare_csv("compare paper-fig9 --corners", &f, &n, |column, row| {
        if row[0] != "harmonic-newton" {
            return Tolerance::Relative(1e-9);
        }
        match column {
            "law" | "case" | "diverged" => Tolerance::Exact,
            c if c.ends_with("_ratio") => Tolerance::Exact,
            _ => Tolerance::Skip,
        }
    });
    // harmonic-newton's first iterations below each tolerance: within one.
    let law = |c: &Csv| c.column("law").unwrap();
    for column in f.header.iter().filter(|h| h.starts_with("first_below_")) {
        let (cf, cn) = (f.column(column).unwrap(), n.column(column).unwrap());
        for (a, b) in f.rows.iter().zip(&n.rows).filter(|(a, _)| a[law(&f)] == "harmonic-newton") {
            match (a[cf].parse::<f64>(), b[cn].parse::<f64>()) {
                (Ok(x), Ok(y)) => {
                    assert!((x - y).abs() <= 1.0, "harmonic-newton {} {column}: frozen {x}, now {y}", a[1])
                }
                _ => assert_eq!(a[cf], b[cn], "harmonic-newton {} {column}", a[1]),
            }
        }
    }
}

/// `analyze`: every column of both files within 1e-9.
#[test]
fn analyze_reproduces_its_frozen_tables() {
    let tmp = tempfile::tempdir().unwrap();
    let mut worst = BTreeMap::new();
    for preset in ["paper", "furuta"] {
        let out = run_into(tmp.path(), preset, &["analyze", "--preset", preset]);
        for file in ["analyze-summary.csv", "analyze.csv"] {
            let f = Csv::read(&frozen(&format!("campaigns/analyze-{preset}-{file}")));
            let d =
                compare_csv(&format!("analyze {preset} {file}"), &f, &Csv::read(&out.join(file)), all_relative(1e-9));
            worst.insert(format!("{preset} {file}"), d);
        }
    }
    eprintln!("{worst:?}");
}

/// The comparison itself can fail: a value moved by 1e-8 relative, a renamed column, a changed drawn value.
#[test]
fn the_comparison_catches_a_changed_value() {
    let csv = |body: &str| {
        let mut lines = body.lines();
        Csv {
            header: lines.next().unwrap().split(',').map(str::to_string).collect(),
            rows: lines.map(|l| l.split(',').map(str::to_string).collect()).collect(),
        }
    };
    let frozen = csv("iteration,xe_rms_m,reason\n0,1.0,left at t = 1.5 s\n");
    let same = csv("iteration,error_rms,reason\n0,1.0000000000001,left at t = 1.5000000000001 s\n");
    compare_csv("renamed", &frozen, &same, all_relative(1e-9));
    let moved = csv("iteration,error_rms,reason\n0,1.00000001,left at t = 1.5 s\n");
    let caught = std::panic::catch_unwind(|| compare_csv("moved", &frozen, &moved, all_relative(1e-9)));
    assert!(caught.is_err(), "a 1e-8 change passed a 1e-9 tolerance");
    let drawn = csv("iteration,error_rms,reason\n0.0,1.0,left at t = 1.5 s\n");
    let caught = std::panic::catch_unwind(|| compare_csv("drawn", &frozen, &drawn, |_, _| Tolerance::Exact));
    assert!(caught.is_err(), "0 and 0.0 passed as byte-identical");
    assert!(cell("a", "b", "reason", Tolerance::Relative(1.0)).is_err());
    // A message's numbers within the tolerance, its words exactly.
    assert!(cell("left at t = (1.5) s", "left at t = (1.50000001) s", "reason", Tolerance::Relative(1e-9)).is_err());
    assert!(cell("left at t = 1.5 s", "left at t = 1.5 m", "reason", Tolerance::Relative(1e-9)).is_err());
}
