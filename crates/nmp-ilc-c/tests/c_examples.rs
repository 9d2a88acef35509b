//! The examples in `examples/c/`, built with the system's compilers (`cc`, `c++`; `-O2 -ffp-contract=off`, no
//! fast-math) against this crate's static and shared libraries, and run: the C program's own RK4 of eq. (2)
//! driving the `paper` controller reproduces `nmp-ilc run --preset paper` (the frozen iterations.csv of
//! crates/nmp-ilc-cli/tests/data/frozen) per iteration to 1e-9 relative, as Python's
//! `test_step_api_reproduces_the_frozen_paper_run` does; the C++ ros2_control-style `update()` learns.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository's root.
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The folder of this build's `libnmp_ilc_c.a` and `.so`: the test binary is in `<profile>/deps`, the
/// libraries beside it and one folder up.
fn library_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test's path");
    let deps = exe.parent().expect("deps").to_path_buf();
    let profile = deps.parent().expect("profile").to_path_buf();
    for dir in [profile, deps] {
        if dir.join("libnmp_ilc_c.a").is_file() && dir.join("libnmp_ilc_c.so").is_file() {
            return dir;
        }
    }
    panic!("libnmp_ilc_c.a and libnmp_ilc_c.so not found next to {}", exe.display());
}

/// A fresh folder for this test's binaries and files.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("nmp-ilc-c").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

/// Runs a command, failing the test with its output unless it exits 0.
fn ok(command: &mut Command) -> Output {
    let out = command.output().unwrap_or_else(|e| panic!("{command:?}: {e}"));
    assert!(
        out.status.success(),
        "{command:?} failed ({}):\n{}{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Builds examples/c/paper_loop.c with `cc`, linked to the static library.
fn build_paper_loop(dir: &Path) -> PathBuf {
    let exe = dir.join("paper_loop");
    let root = root();
    ok(Command::new("cc")
        .args(["-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(root.join("crates/nmp-ilc-c/include"))
        .arg(root.join("examples/c/paper_loop.c"))
        .arg(library_dir().join("libnmp_ilc_c.a"))
        .args(["-lm", "-lpthread", "-ldl", "-o"])
        .arg(&exe));
    exe
}

/// A CSV with a header as (column names, rows of numbers).
fn csv(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header = lines.next().expect("a header").split(',').map(str::to_string).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap_or_else(|_| panic!("not a number: {v}"))).collect())
        .collect();
    (header, rows)
}

/// The frozen `run --preset paper` iterations.csv, its columns named as today (`error_rms`, ...).
fn frozen_paper() -> (Vec<String>, Vec<Vec<f64>>) {
    let path = root().join("crates/nmp-ilc-cli/tests/data/frozen/run/paper-iterations.csv");
    let (header, rows) = csv(&std::fs::read_to_string(&path).expect("the frozen paper run"));
    (header.iter().map(|c| nmp_ilc_config::names::current_name(c).into_owned()).collect(), rows)
}

/// The largest relative difference of `got` from `want` over the frozen columns, failing beyond `tol`
/// (a zero in the frozen run must be a zero).
fn compare(got: &(Vec<String>, Vec<Vec<f64>>), want: &(Vec<String>, Vec<Vec<f64>>), rows: usize, tol: f64) -> f64 {
    assert_eq!(got.1.len(), rows, "iterations printed");
    let mut worst: f64 = 0.0;
    for (c, name) in want.0.iter().enumerate() {
        let g = got.0.iter().position(|n| n == name).unwrap_or_else(|| panic!("the C program prints no {name}"));
        for (k, (gr, wr)) in got.1.iter().zip(&want.1).enumerate().take(rows) {
            let (a, b) = (gr[g], wr[c]);
            let rel = if b == 0.0 { a.abs() } else { ((a - b) / b).abs() };
            assert!(rel <= tol, "iteration {k} {name}: C {a:e}, frozen {b:e} (relative {rel:e})");
            worst = worst.max(rel);
        }
    }
    worst
}

#[test]
fn the_c_program_reproduces_the_frozen_paper_run_per_iteration() {
    let dir = scratch("paper");
    let exe = build_paper_loop(&dir);
    let out = ok(&mut Command::new(&exe));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("measurement: x_c x_c_dot theta theta_dot, input: u"), "{stderr}");
    assert!(stderr.contains("stop reason: budget after 30 iterations"), "{stderr}");
    let got = csv(&String::from_utf8_lossy(&out.stdout));
    let worst = compare(&got, &frozen_paper(), 30, 1e-9);
    eprintln!("paper through C: worst relative difference from the frozen run {worst:e}");
}

#[test]
fn the_c_program_reads_a_toml_config_and_the_real_time_mode_learns() {
    let dir = scratch("toml");
    let exe = build_paper_loop(&dir);
    // A config over `paper`: its first iterations are the paper run's.
    let config = dir.join("three.toml");
    std::fs::write(&config, "[simulation]\niterations = 3\n").unwrap();
    let out = ok(Command::new(&exe).arg(&config));
    compare(&csv(&String::from_utf8_lossy(&out.stdout)), &frozen_paper(), 3, 1e-9);

    // Real time: all 30 iterations, the error down by more than 100x (the timing of the worker's hand-over is
    // the machine's, so not bit-reproducible).
    let out = ok(Command::new(&exe).args(["-", "realtime"]));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("stop reason: budget after 30 iterations"), "{stderr}");
    let (header, rows) = csv(&String::from_utf8_lossy(&out.stdout));
    let e = header.iter().position(|n| n == "error_rms").expect("error_rms");
    assert!(rows[29][e] < 0.01 * rows[0][e], "real-time error_rms {} -> {}", rows[0][e], rows[29][e]);

    // An external plant is refused as bad input (exit 2), naming [plant].
    std::fs::write(&config, "[plant]\nmodel = \"external\"\ncommand = [\"python3\", \"plant.py\"]\n").unwrap();
    let out = Command::new(&exe).arg(&config).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("bad-input") && stderr.contains("[plant] model = \"external\""), "{stderr}");
}

#[test]
fn the_cpp_ros2_control_update_learns_against_the_shared_library() {
    let dir = scratch("ros2");
    let exe = dir.join("ros2_control_update");
    let root = root();
    let lib = library_dir();
    let mut rpath = std::ffi::OsString::from("-Wl,-rpath,");
    rpath.push(&lib);
    // `-lnmp_ilc_c` takes the shared library, which the folder holds beside the static one.
    ok(Command::new("c++")
        .args(["-std=c++17", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(root.join("crates/nmp-ilc-c/include"))
        .arg(root.join("examples/c/ros2_control_update.cpp"))
        .arg("-L")
        .arg(&lib)
        .arg("-lnmp_ilc_c")
        .arg(&rpath)
        .arg("-o")
        .arg(&exe));
    let out = ok(&mut Command::new(&exe));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let error: f64 = stdout
        .strip_prefix("iterations 3 stop budget error_rms ")
        .unwrap_or_else(|| panic!("{stdout}"))
        .trim()
        .parse()
        .expect("error_rms");
    // Three real-time iterations of `paper`: the error falls from 6.7e-2 (iteration 0, the feedback alone).
    assert!(error < 0.06, "error_rms of iteration 2: {error}");
}
