//! `robustness`, `sweep` and `merge` end to end.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::{run, text};

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn p(d: &Path) -> &str {
    d.to_str().unwrap()
}

fn config(dir: &Path, body: &str) -> PathBuf {
    let f = dir.join("case.toml");
    std::fs::write(&f, body).unwrap();
    f
}

#[test]
fn nominal_case_without_disturbance_and_friction_reproduces_the_core_run() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = config(
        tmp.path(),
        "[plant]\ndisturbance_amplitude_n = 0.0\ncoulomb_friction_n = 0.0\nviscous_friction_n_s_per_m = 0.0\n",
    );
    let (rob, core) = (tmp.path().join("rob"), tmp.path().join("core"));
    let o = run(&["robustness", "--preset", "paper-fig9", "--config", p(&cfg), "--out", p(&rob)]);
    assert!(o.status.success(), "{}", text(&o));
    let o = run(&["run", "--preset", "paper", "--out", p(&core)]);
    assert!(o.status.success(), "{}", text(&o));
    let core_rows: Vec<String> = read(&core.join("iterations.csv")).lines().skip(1).map(str::to_string).collect();
    let nominal_rows: Vec<String> = read(&rob.join("robustness.csv"))
        .lines()
        .filter(|l| l.starts_with("nominal,"))
        .map(|l| l.splitn(5, ',').nth(4).unwrap().to_string())
        .collect();
    assert_eq!(core_rows.len(), 30);
    assert_eq!(nominal_rows, core_rows, "the nominal case is the core run, number for number");
}

#[test]
fn fig9_runs_every_corner_and_reports_the_diverging_ones() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("fig9");
    let o = run(&["robustness", "--out", p(&out)]);
    assert!(o.status.success(), "the campaign ran, whatever the cases did: {}", text(&o));
    let summary = read(&out.join("robustness-summary.csv"));
    let mut lines = summary.lines();
    assert_eq!(
        lines.next(),
        Some(
            "case,cart_mass_ratio,pendulum_mass_ratio,pendulum_length_ratio,final_error_rms,min_error_rms,min_iteration,diverged,stopped_iteration,reason,converged_iteration"
        )
    );
    let rows: Vec<Vec<String>> = lines
        .map(|l| {
            csv::ReaderBuilder::new()
                .has_headers(false)
                .from_reader(l.as_bytes())
                .records()
                .next()
                .unwrap()
                .unwrap()
                .iter()
                .map(str::to_string)
                .collect()
        })
        .collect();
    assert_eq!(rows.len(), 9);
    for r in &rows {
        assert!(r[7] == "true" || r[7] == "false");
        if r[7] == "true" {
            assert!(!r[8].is_empty(), "a diverged case says at which iteration: {r:?}");
            assert!(!r[9].is_empty(), "and why: {r:?}");
        } else {
            assert!(r[8].is_empty() && r[9].is_empty());
        }
    }
    // Every case has its rows in robustness.csv, up to where it stopped.
    let all = read(&out.join("robustness.csv"));
    for r in &rows {
        let n = all.lines().filter(|l| l.starts_with(&format!("{},", r[0]))).count();
        if r[7] == "true" {
            let stopped: usize = r[8].parse().unwrap();
            assert!(n <= stopped + 1, "{r:?}: {n} rows");
        } else {
            assert_eq!(n, 30, "{r:?}");
        }
    }
    for e in ["svg", "png"] {
        assert!(out.join(format!("fig9-robustness.{e}")).exists());
    }
}

#[test]
fn a_corner_that_diverges_does_not_stop_the_campaign() {
    let tmp = tempfile::tempdir().unwrap();
    // The paper's law with k_l = -8 and a pendulum 30 % longer than the model: the (1.3, 1.3, 1.3) corner falls.
    let out = tmp.path().join("o");
    let cfg = config(tmp.path(), "[simulation]\niterations = 40\n");
    let o = run(&["robustness", "--preset", "paper", "--config", p(&cfg), "--out", p(&out)]);
    assert!(o.status.success(), "{}", text(&o));
    let summary = read(&out.join("robustness-summary.csv"));
    let corner = summary.lines().find(|l| l.starts_with("m_c+ m_p+ l+,")).unwrap();
    assert!(corner.contains(",true,"), "{corner}");
    let nominal = summary.lines().find(|l| l.starts_with("nominal,")).unwrap();
    assert!(nominal.contains(",false,"), "{nominal}");
    assert!(text(&o).contains("DIVERGED at iteration"), "{}", text(&o));
}

#[test]
fn sweeps_are_deterministic_across_threads_and_shards() {
    let tmp = tempfile::tempdir().unwrap();
    let d = |n: &str| tmp.path().join(n);
    let base = ["sweep", "--preset", "paper-fig9", "--samples", "10", "--seed", "42", "--vary-friction"];
    let go = |extra: &[&str], out: &Path| {
        let mut a: Vec<&str> = base.to_vec();
        a.extend_from_slice(extra);
        a.extend_from_slice(&["--out", p(out)]);
        let o = run(&a);
        assert!(o.status.success(), "{}", text(&o));
    };
    go(&["--threads", "1"], &d("t1"));
    go(&["--threads", "2"], &d("t2"));
    go(&["--shard", "1/2", "--threads", "1"], &d("s1"));
    go(&["--shard", "2/2", "--threads", "2"], &d("s2"));
    let one = read(&d("t1").join("samples.csv"));
    assert_eq!(one.lines().count(), 11);
    assert!(one.starts_with(
        "sample,cart_mass_kg,pendulum_mass_kg,pendulum_length_m,coulomb_friction_n,viscous_friction_n_s_per_m,"
    ));
    assert_eq!(one, read(&d("t2").join("samples.csv")), "same seed, same bytes, whatever the thread count");
    let o = run(&["merge", p(&d("s1")), p(&d("s2")), "--out", p(&d("s1"))]);
    assert_eq!(o.status.code(), Some(2), "merging into an input folder is refused: {}", text(&o));
    let o = run(&["merge", p(&d("s1")), p(&d("s2")), "--out", p(&d("m"))]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(one, read(&d("m").join("samples.csv")), "merged shards equal the unsharded run");
    let s: serde_json::Value = serde_json::from_str(&read(&d("m").join("sweep-summary.json"))).unwrap();
    assert_eq!(s["count"], 10);
    for e in ["svg", "png"] {
        assert!(d("t1").join(format!("sweep-histogram.{e}")).exists());
        assert!(d("t1").join(format!("sweep-scatter.{e}")).exists());
    }
    // A different seed draws other plants.
    let other = d("other");
    let o = run(&[
        "sweep",
        "--preset",
        "paper-fig9",
        "--samples",
        "10",
        "--seed",
        "43",
        "--vary-friction",
        "--out",
        p(&other),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert_ne!(one, read(&other.join("samples.csv")));
}

#[test]
fn an_interrupted_sweep_keeps_its_samples_and_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("int");
    let args = ["sweep", "--preset", "paper", "--samples", "240", "--seed", "5", "--threads", "1"];
    let child = Command::new(env!("CARGO_BIN_EXE_nmp-ilc"))
        .args(args)
        .args(["--out", p(&out)])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let killed = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(killed.success());
    let o = child.wait_with_output().unwrap();
    let partial = read(&out.join("samples.csv"));
    let done = partial.lines().count() - 1;
    assert_eq!(o.status.code(), Some(130), "{}", text(&o));
    assert!((1..240).contains(&done), "{done} samples kept");
    assert!(text(&o).contains("--resume"), "says how to resume: {}", text(&o));
    // Resume, and compare with an uninterrupted run.
    let o = run(&[&args[..], &["--resume", p(&out)]].concat());
    assert!(o.status.success(), "{}", text(&o));
    let full = tmp.path().join("full");
    let o = run(&["sweep", "--preset", "paper", "--samples", "240", "--seed", "5", "--out", p(&full)]);
    assert!(o.status.success());
    assert_eq!(read(&out.join("samples.csv")), read(&full.join("samples.csv")));
}

/// Ctrl-C stops a sweep of the largest allowed size as quickly as a small one: the samples left are not walked.
#[test]
fn an_interrupted_huge_sweep_stops_at_once() {
    // Ctrl-C, and a batch system's SIGTERM (or SIGHUP) at its time limit: the same clean stop.
    for signal in ["-INT", "-TERM"] {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("huge");
        let child = Command::new(env!("CARGO_BIN_EXE_nmp-ilc"))
            .args(["sweep", "--preset", "paper-fig9", "--samples", "1000000000", "--threads", "1", "--out", p(&out)])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(1500));
        let asked = std::time::Instant::now();
        let killed = Command::new("kill").args([signal, &child.id().to_string()]).status().unwrap();
        assert!(killed.success());
        let o = child.wait_with_output().unwrap();
        let took = asked.elapsed();
        assert_eq!(o.status.code(), Some(130), "{signal}: {}", text(&o));
        assert!(took < std::time::Duration::from_secs(10), "{signal}: took {took:?} to stop");
        assert!(text(&o).contains("of 1000000000 samples are in"), "{signal}: {}", text(&o));
        let samples = std::fs::read_to_string(out.join("samples.csv")).unwrap();
        assert!(samples.lines().count() >= 2, "{signal}: no finished sample kept:\n{samples}");
    }
}

#[test]
fn campaign_bad_input_exits_2() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("x");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["robustness", "--spread", "1.5"], "spread"),
        (vec!["robustness", "--spread", "0"], "spread"),
        (vec!["sweep", "--samples", "0"], "samples"),
        (vec!["sweep", "--samples", "18446744073709551615"], "--samples 18446744073709551615: at most 1000000000"),
        (vec!["sweep", "--samples", "1000000001"], "at most 1000000000"),
        (vec!["sweep", "--samples", "4", "--shard", "3/2"], "shard"),
        (vec!["sweep", "--samples", "4", "--shard", "x"], "shard"),
        (vec!["sweep", "--samples", "4", "--spread", "-0.1"], "spread"),
        (vec!["sweep", "--samples", "4", "--distribution", "cauchy"], "distribution"),
        (vec!["sweep", "--samples", "4", "--threads", "0"], "threads"),
        (vec!["sweep", "--samples", "4", "--threads", "100000"], "threads"),
    ];
    for (args, needle) in cases {
        let o = run(&[&args[..], &["--out", p(&out)]].concat());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains(needle), "{args:?}: {}", text(&o));
        assert!(!out.exists(), "{args:?} wrote something");
    }
    // An unwritable output folder (a path below a regular file).
    let file = tmp.path().join("file");
    std::fs::write(&file, "x").unwrap();
    let o = run(&["sweep", "--samples", "2", "--out", p(&file.join("sub"))]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("output folder"), "{}", text(&o));
    let o = run(&["robustness", "--out", p(&file.join("sub"))]);
    assert_eq!(o.status.code(), Some(2));
}

/// `merge` checks every row as `--resume` does and names the file, row and column at fault; nothing is written.
#[test]
fn merge_refuses_foreign_and_damaged_shards_naming_them() {
    let tmp = tempfile::tempdir().unwrap();
    let d = |n: &str| tmp.path().join(n);
    let shard = |s: &str, seed: &str, out: &Path| {
        let o = run(&[
            "sweep",
            "--preset",
            "paper-fig9",
            "--samples",
            "6",
            "--seed",
            seed,
            "--shard",
            s,
            "--threads",
            "1",
            "--out",
            p(out),
        ]);
        assert!(o.status.success(), "{}", text(&o));
    };
    shard("1/2", "3", &d("s1"));
    shard("2/2", "3", &d("s2"));
    shard("2/2", "4", &d("seed4"));
    let o = run(&["merge", p(&d("s1")), p(&d("s2")), "--out", p(&d("ok"))]);
    assert!(o.status.success(), "{}", text(&o));
    // A copy of s2 with one field of its first sample (line 2) changed.
    let edited = |name: &str, column: &str, value: &str| -> PathBuf {
        let dir = d(name);
        std::fs::create_dir(&dir).unwrap();
        std::fs::copy(d("s2").join("sweep.json"), dir.join("sweep.json")).unwrap();
        let csv = read(&d("s2").join("samples.csv"));
        let mut lines: Vec<Vec<String>> = csv.lines().map(|l| l.split(',').map(String::from).collect()).collect();
        let k = lines[0].iter().position(|h| h == column).unwrap();
        lines[1][k] = value.to_string();
        let body: Vec<String> = lines.iter().map(|l| l.join(",")).collect();
        std::fs::write(dir.join("samples.csv"), body.join("\n") + "\n").unwrap();
        dir
    };
    let nan = edited("nan", "final_error_rms", "NaN");
    let inf = edited("inf", "min_error_rms", "inf");
    let below = edited("below", "first_below_1e-3", "1.5");
    let div = edited("div", "diverged", "maybe");
    let draw = edited("draw", "cart_mass_kg", "1.5");
    let index = edited("index", "sample", "0");
    let binary = d("binary");
    std::fs::create_dir(&binary).unwrap();
    std::fs::copy(d("s2").join("sweep.json"), binary.join("sweep.json")).unwrap();
    std::fs::write(binary.join("samples.csv"), [0xffu8, 0xfe, 0x00, 0x81]).unwrap();
    let folder = d("folder");
    std::fs::create_dir_all(folder.join("samples.csv")).unwrap();
    std::fs::copy(d("s2").join("sweep.json"), folder.join("sweep.json")).unwrap();
    let s2 = format!("{}/samples.csv", p(&d("s2")));
    let s1 = format!("{}/samples.csv", p(&d("s1")));
    let csv = |dir: &Path| format!("{}/samples.csv", p(dir));
    let cases: Vec<(PathBuf, Vec<String>)> = vec![
        (d("s2"), vec![s2.clone(), "sample 1 (row 2) is also in".into(), p(&d("s2")).into()]),
        (nan.clone(), vec![csv(&nan), "row 2, column final_error_rms: \"NaN\" is not a finite number".into()]),
        (inf.clone(), vec![csv(&inf), "row 2, column min_error_rms: \"inf\"".into()]),
        (below.clone(), vec![csv(&below), "row 2, column first_below_1e-3".into()]),
        (div.clone(), vec![csv(&div), "row 2, column diverged: \"maybe\" is not true or false".into()]),
        (draw.clone(), vec![csv(&draw), "row 2, column cart_mass_kg: the drawn values of sample 1".into()]),
        (index.clone(), vec![csv(&index), "row 2: sample 0 is not one of the 6 samples of shard 2/2".into()]),
        (binary.clone(), vec![csv(&binary)]),
        (folder.clone(), vec![csv(&folder)]),
        (d("seed4"), vec!["a different campaign than".into(), "differs in seed (3 vs 4)".into()]),
    ];
    for (bad, needles) in cases {
        let out = d("out");
        let o = run(&["merge", p(&d("s1")), p(&d("s2")), p(&bad), "--out", p(&out)]);
        assert_eq!(o.status.code(), Some(2), "{}: {}", bad.display(), text(&o));
        for n in needles {
            assert!(text(&o).contains(&n), "{}: wants {n:?} in {}", bad.display(), text(&o));
        }
        assert!(!out.exists(), "{}: merge wrote something", bad.display());
    }
    // An equations plant's campaign is re-derived from its sweep.json too.
    for s in ["1/2", "2/2"] {
        let o = run(&[
            "sweep",
            "--preset",
            "quadruple-tank",
            "--samples",
            "2",
            "--shard",
            s,
            "--threads",
            "1",
            "--out",
            p(&d(&format!("qt{}", &s[..1]))),
        ]);
        assert!(o.status.success(), "{}", text(&o));
    }
    let o = run(&["merge", p(&d("qt1")), p(&d("qt2")), "--out", p(&d("qtm"))]);
    assert!(o.status.success(), "{}", text(&o));
    // The same shard twice names both folders and the sample.
    let o = run(&["merge", p(&d("s1")), p(&d("ok")), "--out", p(&d("out"))]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains(&csv(&d("ok"))) && text(&o).contains(&s1), "{}", text(&o));
}
