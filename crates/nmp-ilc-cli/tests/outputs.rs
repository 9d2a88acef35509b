//! Output folders: one command at a time (a lock), exactly the last command's files (a manifest), sweeps that
//! resume only their own campaign, checkpoints that fail loudly, bad input that creates nothing.

use std::collections::BTreeSet;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{bin, run, text};

fn p(d: &Path) -> &str {
    d.to_str().unwrap()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The names in a folder.
fn names(dir: &Path) -> BTreeSet<String> {
    std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect()
}

/// What `run` writes, with the lock file and the manifest.
fn run_files() -> BTreeSet<String> {
    let mut s: BTreeSet<String> =
        ["iterations.csv", "summary.json", "config.toml", "reference.csv", "traces.csv", "whole-run.csv"]
            .map(String::from)
            .into();
    for f in [
        "fig4-reference",
        "fig5-error",
        "fig6-cart",
        "fig7-pendulum",
        "fig8-inversion-feedforward",
        "fig-input",
        "convergence",
    ] {
        s.insert(format!("{f}.svg"));
        s.insert(format!("{f}.png"));
    }
    s.insert(".nmp-ilc.lock".into());
    s.insert(".nmp-ilc-manifest".into());
    s
}

/// Starts the binary and waits until its first line on stdout starts with `prefix` (printed once the
/// command holds the folder's lock).
fn spawn_until(args: &[&str], prefix: &str) -> Child {
    let mut child = bin().args(args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let mut out = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    out.read_line(&mut line).unwrap();
    assert!(line.starts_with(prefix), "first line: {line:?}");
    // Keep draining stdout so that the child never blocks on a full pipe.
    std::thread::spawn(move || std::io::copy(&mut out, &mut std::io::sink()));
    child
}

#[test]
fn a_second_command_into_a_locked_folder_fails_at_once_and_the_first_keeps_only_its_files() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("shared");
    let mut first = spawn_until(&["run", "--iterations", "100", "--out", p(&out)], "nmp-ilc run:");
    let start = Instant::now();
    for args in [
        vec!["run", "--iterations", "2"],
        vec!["robustness"],
        vec!["compare", "--laws", "paper"],
        vec!["sweep", "--samples", "2"],
    ] {
        let o = run(&[&args[..], &["--out", p(&out)]].concat());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        let msg = text(&o);
        assert!(msg.contains(p(&out)) && msg.contains("another nmp-ilc"), "{args:?}: names the folder and why: {msg}");
    }
    let refused_after = start.elapsed();
    assert!(first.try_wait().unwrap().is_none(), "the four refusals came while the first run still ran");
    let status = first.wait().unwrap();
    assert!(status.success());
    assert!(refused_after < start.elapsed(), "refused at once ({refused_after:?})");
    assert_eq!(names(&out), run_files(), "exactly the first run's files, no temporary file");
    assert_eq!(read(&out.join("iterations.csv")).lines().count(), 101, "the first run's 100 iterations");
    let summary: serde_json::Value = serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
    assert_eq!(summary["iterations"], 100);
    // Once the first has ended, the folder is free again.
    let o = run(&["run", "--iterations", "2", "--out", p(&out)]);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn a_command_over_an_earlier_folder_leaves_only_its_own_files_and_never_the_users() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let o = run(&["robustness", "--out", p(&out)]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(out.join("robustness-summary.csv").exists());
    // A file of the user's, and a temporary file left by a killed nmp-ilc.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    std::fs::write(out.join(".iterations.csv.nmp-ilc-999999-0.tmp"), "half").unwrap();
    let o = run(&["run", "--iterations", "2", "--out", p(&out)]);
    assert!(o.status.success(), "{}", text(&o));
    let mut expected = run_files();
    expected.insert("notes.txt".into());
    assert_eq!(names(&out), expected, "robustness files and the stale temporary file are gone, notes.txt stays");
    assert_eq!(read(&out.join("notes.txt")), "mine");
    // A diverging run (exit 3) also leaves exactly its own files, here over a compare folder.
    let o = run(&["compare", "--laws", "paper,none", "--out", p(&out)]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(out.join("compare.csv").exists() && !out.join("traces.csv").exists());
    let cfg = tmp.path().join("div.toml");
    std::fs::write(&cfg, "[controller]\nlearning_gain = -60.0\n[simulation]\niterations = 60\n").unwrap();
    let o = run(&["run", "--config", p(&cfg), "--out", p(&out)]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    assert_eq!(names(&out), expected);
    // A non-empty folder that nmp-ilc did not write is refused and left as it was.
    let foreign = tmp.path().join("foreign");
    std::fs::create_dir(&foreign).unwrap();
    std::fs::write(foreign.join("config.toml"), "my own").unwrap();
    let o = run(&["run", "--iterations", "2", "--out", p(&foreign)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("not written by nmp-ilc"), "{}", text(&o));
    assert_eq!(names(&foreign), BTreeSet::from(["config.toml".to_string()]));
    assert_eq!(read(&foreign.join("config.toml")), "my own");
}

#[test]
fn a_sweep_resumes_only_its_own_campaign() {
    let tmp = tempfile::tempdir().unwrap();
    let (old, new) = (tmp.path().join("old"), tmp.path().join("new"));
    let o = run(&["sweep", "--preset", "paper", "--samples", "4", "--seed", "1", "--out", p(&old)]);
    assert!(o.status.success(), "{}", text(&o));
    let old_samples = read(&old.join("samples.csv"));
    // A new campaign into the old one's folder, killed (-9) before its first checkpoint: its settings and an
    // empty samples.csv are already there, the old campaign's files are gone.
    let args = ["sweep", "--preset", "paper", "--samples", "100", "--seed", "2", "--threads", "1"];
    let mut child = spawn_until(&[&args[..], &["--out", p(&old)]].concat(), "nmp-ilc sweep:");
    child.kill().unwrap();
    child.wait().unwrap();
    let record: serde_json::Value = serde_json::from_str(&read(&old.join("sweep.json"))).unwrap();
    assert_eq!(record["seed"], 2, "sweep.json is the new campaign's, written before the first sample");
    let partial = read(&old.join("samples.csv"));
    assert!(partial.starts_with("sample,"), "{partial}");
    assert!(!old_samples.lines().skip(1).any(|l| partial.contains(l)), "no sample of the old campaign");
    assert!(!old.join("sweep-summary.json").exists(), "the old campaign's summary is gone");
    // Resuming computes the new campaign, and only it.
    let o = run(&[&args[..], &["--resume", p(&old)]].concat());
    assert!(o.status.success(), "{}", text(&o));
    let resumed = read(&old.join("samples.csv"));
    assert_eq!(resumed.lines().count(), 101);
    let ids: Vec<String> = resumed.lines().skip(1).map(|l| l.split(',').next().unwrap().to_string()).collect();
    assert_eq!(ids, (0..100).map(|i| i.to_string()).collect::<Vec<_>>());
    let summary: serde_json::Value = serde_json::from_str(&read(&old.join("sweep-summary.json"))).unwrap();
    assert_eq!(summary["count"], 100);
    // Samples of another seed under this campaign's sweep.json (what an unchecked resume returned before):
    // refused, and the folder is left as it was.
    let o = run(&["sweep", "--preset", "paper", "--samples", "4", "--seed", "2", "--out", p(&new)]);
    assert!(o.status.success(), "{}", text(&o));
    std::fs::write(new.join("samples.csv"), &old_samples).unwrap();
    let before = names(&new);
    let o = run(&["sweep", "--preset", "paper", "--samples", "4", "--seed", "2", "--resume", p(&new)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("does not belong"), "{}", text(&o));
    assert!(text(&o).contains("seed 2"), "{}", text(&o));
    assert_eq!(names(&new), before);
    assert_eq!(read(&new.join("samples.csv")), old_samples);
    // A sample index outside the campaign is refused too.
    let mut lines: Vec<String> = read(&old.join("samples.csv")).lines().take(2).map(String::from).collect();
    lines[1] = lines[1].replacen("0,", "7,", 1);
    std::fs::write(new.join("samples.csv"), lines.join("\n") + "\n").unwrap();
    let o = run(&["sweep", "--preset", "paper", "--samples", "4", "--seed", "2", "--resume", p(&new)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("sample 7"), "{}", text(&o));
}

#[test]
fn a_failed_checkpoint_stops_the_sweep_at_once_with_exit_1() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("cp");
    // About 30 s of samples on one thread; the first checkpoint comes after 2 s.
    let args = ["sweep", "--preset", "paper", "--samples", "2000", "--seed", "3", "--threads", "1", "--out", p(&out)];
    let start = Instant::now();
    let child = spawn_until(&args, "nmp-ilc sweep:");
    // The checkpoint path becomes a folder: renaming samples.csv over it fails.
    std::fs::remove_file(out.join("samples.csv")).unwrap();
    std::fs::create_dir_all(out.join("samples.csv").join("blocker")).unwrap();
    let o = child.wait_with_output().unwrap();
    let elapsed = start.elapsed();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let msg = text(&o);
    assert!(msg.contains("checkpoint") && msg.contains("samples.csv"), "{msg}");
    assert!(elapsed < Duration::from_secs(15), "stopped at the failed checkpoint, after {elapsed:?}");
    assert!(out.join("sweep.json").is_file(), "the settings stay");
    assert!(!names(&out).iter().any(|n| n.contains(".tmp")), "no temporary file: {:?}", names(&out));
}

#[test]
fn bad_input_creates_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("x");
    let cfg = tmp.path().join("bad.toml");
    std::fs::write(&cfg, "[plant]\ncart_mass_kg = -1.0\n").unwrap();
    let cases: Vec<Vec<&str>> = vec![
        vec!["robustness", "--growth-factor", "0.5"],
        vec!["robustness", "--config", p(&cfg)],
        vec!["robustness", "--preset", "nope"],
        vec!["sweep", "--samples", "4", "--config", p(&cfg)],
        vec!["sweep", "--samples", "4", "--growth-factor", "1"],
        vec!["sweep"],
        vec!["compare", "--laws", "bogus"],
        vec!["compare", "--spread", "2"],
        vec!["run", "--iterations", "0"],
    ];
    for args in cases {
        let o = run(&[&args[..], &["--out", p(&out)]].concat());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(!out.exists(), "{args:?} created {}", out.display());
    }
    // --resume of a folder that is not a sweep's: refused, nothing created in it.
    std::fs::create_dir(&out).unwrap();
    let o = run(&["sweep", "--samples", "4", "--resume", p(&out)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("sweep.json"), "{}", text(&o));
    assert!(names(&out).is_empty(), "{:?}", names(&out));
}

#[test]
fn the_help_lists_every_preset_and_each_commands_default() {
    let presets = ["paper", "paper-fig9", "paper-fig9-viscous"];
    for cmd in ["run", "robustness", "sweep", "compare", "config"] {
        let o = run(&[cmd, "--help"]);
        assert!(o.status.success());
        let help = text(&o);
        let line = help.lines().find(|l| l.contains("--preset")).unwrap().to_string();
        let list = help.split("possible values:").nth(1).unwrap_or_else(|| panic!("{cmd}: {help}"));
        for p in presets {
            assert!(list.contains(p), "{cmd} --help lists {p}: {help}");
        }
        let default = if cmd == "robustness" { "`paper-fig9`" } else { "paper" };
        assert!(line.contains(default), "{cmd}: {line}");
    }
}
