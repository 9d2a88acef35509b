//! samples.csv as a sweep writes it: appended in index order (sorted at every checkpoint, each byte written
//! once), resumed after a crash that cut its last line, merged by streaming sorted shards; and `--shard
//! auto/N` from the scheduler's variables.
//!
//! The sweeps of the first test run in this process (`sweep_with`), to see every checkpoint; the output
//! folder is a process-wide session, so that test is the only in-process one here.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use clap::Parser;
use nmp_ilc_cli::campaigns::{SweepArgs, SweepControl, sweep_with};

mod common;
use common::{bin, run, text};

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    sweep: SweepArgs,
}

fn args(a: &[&str]) -> SweepArgs {
    Cli::try_parse_from(std::iter::once("sweep").chain(a.iter().copied())).unwrap().sweep
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn p(d: &Path) -> &str {
    d.to_str().unwrap()
}

/// The sample indices of a samples.csv's rows.
fn indices(csv: &str) -> Vec<u64> {
    csv.lines().skip(1).map(|l| l.split(',').next().unwrap().parse().unwrap()).collect()
}

/// A cheap campaign: the paper's plant, 2 iterations at 10 ms steps.
fn cheap_config(dir: &Path) -> PathBuf {
    let f = dir.join("cheap.toml");
    std::fs::write(&f, "[simulation]\niterations = 2\nstep_s = 0.01\n[controller]\nwait_periods = 1\n").unwrap();
    f
}

fn copy_folder(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.path().is_file() {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

/// A checkpoint after every sample: each one leaves a sorted prefix of the final file (whole lines), the bytes
/// written are the final file's (not one copy per checkpoint: that was O(n^2)), and the result is the one of
/// a sweep with the command's checkpoints, byte for byte. Resuming a folder of an older version rewrites it
/// once: at most 2.2x the final file.
#[test]
fn checkpoints_append_sorted_rows_and_write_each_byte_once() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = cheap_config(tmp.path());
    let out = tmp.path().join("every");
    let mut snapshots: Vec<String> = Vec::new();
    let mut observe = |path: &Path| snapshots.push(read(path));
    let mut control = SweepControl { checkpoint_every: Duration::ZERO, on_checkpoint: Some(&mut observe) };
    let a = ["--config", p(&cfg), "--samples", "300", "--seed", "11"];
    let stats = sweep_with(&args(&[&a[..], &["--threads", "2", "--out", p(&out)]].concat()), &mut control).unwrap();
    let last = read(&out.join("samples.csv"));
    assert_eq!(stats.file_bytes, last.len() as u64);
    assert!(snapshots.len() >= 100, "{} checkpoints", snapshots.len());
    assert_eq!(stats.checkpoints, snapshots.len() as u64);
    for s in &snapshots {
        assert!(s.ends_with('\n') && last.starts_with(s.as_str()), "a checkpoint is a prefix of the result");
        let ids = indices(s);
        assert_eq!(ids, (0..ids.len() as u64).collect::<Vec<_>>(), "sorted, no gap");
    }
    assert_eq!(indices(&last), (0..300).collect::<Vec<_>>());
    assert_eq!(stats.bytes_written, last.len() as u64, "every byte written once");
    assert!(stats.most_waiting <= 64, "the reorder buffer stays within its bound: {}", stats.most_waiting);
    let o = run(&[&["sweep"][..], &a, &["--threads", "1", "--out", p(&tmp.path().join("one"))]].concat());
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(read(&tmp.path().join("one/samples.csv")), last, "byte-identical whatever the checkpoints");

    // A folder of the version before the renames, interrupted after its first sample: rewritten once.
    let old = tmp.path().join("old");
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/names-before-17/sweep-s1");
    copy_folder(&fixture, &old);
    let kept: Vec<String> = read(&old.join("samples.csv")).lines().take(2).map(String::from).collect();
    std::fs::write(old.join("samples.csv"), kept.join("\n") + "\n").unwrap();
    let resume = ["--preset", "paper", "--samples", "6", "--seed", "3", "--threads", "1", "--shard", "1/2"];
    let stats =
        sweep_with(&args(&[&resume[..], &["--resume", p(&old)]].concat()), &mut SweepControl::default()).unwrap();
    assert_eq!(indices(&read(&old.join("samples.csv"))), [0, 2, 4]);
    assert!(
        stats.bytes_written as f64 <= 2.2 * stats.file_bytes as f64,
        "{} bytes written for a file of {}",
        stats.bytes_written,
        stats.file_bytes
    );
}

/// `--resume` drops a last line cut short by a crash (and says so) and computes its sample again; any
/// other damaged row is refused with exit 2, the folder unchanged.
#[test]
fn resume_drops_only_a_last_line_without_its_newline() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = cheap_config(tmp.path());
    let a = ["sweep", "--config", p(&cfg), "--samples", "20", "--seed", "5", "--threads", "2"];
    let full = tmp.path().join("full");
    let o = run(&[&a[..], &["--out", p(&full)]].concat());
    assert!(o.status.success(), "{}", text(&o));
    let whole = read(&full.join("samples.csv"));
    let lines: Vec<&str> = whole.lines().collect();
    let cut = tmp.path().join("cut");
    copy_folder(&full, &cut);
    // Ten rows, then the eleventh cut in the middle of its fields.
    let partial = format!("{}\n{}", lines[..11].join("\n"), &lines[11][..lines[11].len() / 2]);
    std::fs::write(cut.join("samples.csv"), &partial).unwrap();
    let o = run(&[&a[..], &["--resume", p(&cut)]].concat());
    assert!(o.status.success(), "{}", text(&o));
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(msg.contains("no newline") && msg.contains("dropped"), "reported on stderr: {msg}");
    assert!(text(&o).contains("10 to run"), "{}", text(&o));
    assert_eq!(read(&cut.join("samples.csv")), whole, "resumed = uninterrupted");
    // A damaged row that is not the last one: exit 2, nothing changed.
    let bad = tmp.path().join("bad");
    copy_folder(&full, &bad);
    let mut rows: Vec<String> = lines[..12].iter().map(|l| l.to_string()).collect();
    rows[5] = rows[5].replace(",false,", ",maybe,");
    assert!(rows[5].contains("maybe"), "{}", rows[5]);
    let damaged = rows.join("\n") + "\n";
    std::fs::write(bad.join("samples.csv"), &damaged).unwrap();
    let o = run(&[&a[..], &["--resume", p(&bad)]].concat());
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("row 6, column diverged"), "{}", text(&o));
    assert_eq!(read(&bad.join("samples.csv")), damaged);
}

/// `merge` streams sorted shards; an unsorted one (or one whose last line was cut) is refused with exit 2,
/// naming the file and the row, and nothing is written.
#[test]
fn merge_refuses_an_unsorted_shard_naming_file_and_row() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = cheap_config(tmp.path());
    let d = |n: &str| tmp.path().join(n);
    for s in ["1/2", "2/2"] {
        let out = d(&format!("s{}", &s[..1]));
        let o = run(&["sweep", "--config", p(&cfg), "--samples", "10", "--seed", "2", "--shard", s, "--out", p(&out)]);
        assert!(o.status.success(), "{}", text(&o));
    }
    let o = run(&["merge", p(&d("s2")), p(&d("s1")), "--out", p(&d("m"))]);
    assert!(o.status.success(), "{}", text(&o));
    let o = run(&["sweep", "--config", p(&cfg), "--samples", "10", "--seed", "2", "--out", p(&d("whole"))]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(read(&d("m").join("samples.csv")), read(&d("whole").join("samples.csv")));
    let csv = read(&d("s2").join("samples.csv"));
    let mut lines: Vec<&str> = csv.lines().collect();
    lines.swap(2, 3);
    let unsorted = d("unsorted");
    copy_folder(&d("s2"), &unsorted);
    std::fs::write(unsorted.join("samples.csv"), lines.join("\n") + "\n").unwrap();
    let o = run(&["merge", p(&d("s1")), p(&unsorted), "--out", p(&d("x"))]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let want = format!("{}/samples.csv: row 4: sample 3 after sample 5", p(&unsorted));
    assert!(text(&o).contains(&want) && text(&o).contains("not sorted"), "{}", text(&o));
    assert!(!d("x").exists());
    let cut = d("cut");
    copy_folder(&d("s2"), &cut);
    std::fs::write(cut.join("samples.csv"), &csv[..csv.len() - 3]).unwrap();
    let o = run(&["merge", p(&d("s1")), p(&cut), "--out", p(&d("x"))]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains(&format!("{}/samples.csv", p(&cut))) && text(&o).contains("no newline"), "{}", text(&o));
    assert!(!d("x").exists());
}

/// The sweep binary with the scheduler's variables set (and no other).
fn sweep_with_env(extra: &[&str], vars: &[(&str, &str)]) -> Command {
    let mut c = bin();
    c.args(["sweep", "--preset", "paper", "--samples", "4", "--seed", "9", "--threads", "1"]).args(extra);
    for v in ["SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_MIN", "SLURM_ARRAY_TASK_COUNT", "PARALLEL_SEQ"] {
        c.env_remove(v);
    }
    c.env_remove("JOB_COMPLETION_INDEX").env_remove("NMP_ILC_SHARD_INDEX");
    c.envs(vars.iter().copied());
    c
}

/// `--shard auto/N` runs the shard the scheduler's variable names, as `--shard I/N` does; the cases it
/// cannot decide are exit 2, naming the variables read, with nothing written.
#[test]
fn shard_auto_takes_the_index_from_the_scheduler() {
    let tmp = tempfile::tempdir().unwrap();
    let d = |n: &str| tmp.path().join(n);
    let o = sweep_with_env(&["--shard", "2/2", "--out", p(&d("given"))], &[]).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let given = read(&d("given").join("samples.csv"));
    for (name, vars) in [
        ("parallel", vec![("PARALLEL_SEQ", "2")]),
        ("k8s", vec![("JOB_COMPLETION_INDEX", "1")]),
        ("slurm", vec![("SLURM_ARRAY_TASK_ID", "2"), ("SLURM_ARRAY_TASK_MIN", "1"), ("SLURM_ARRAY_TASK_COUNT", "2")]),
    ] {
        let o = sweep_with_env(&["--shard", "auto/2", "--out", p(&d(name))], &vars).output().unwrap();
        assert!(o.status.success(), "{name}: {}", text(&o));
        assert!(text(&o).contains("shard 2/2 from"), "{name}: {}", text(&o));
        assert_eq!(read(&d(name).join("samples.csv")), given, "{name}");
    }
    let o = sweep_with_env(
        &["--shard", "auto/2", "--shard-base", "0", "--out", p(&d("condor"))],
        &[("NMP_ILC_SHARD_INDEX", "1")],
    )
    .output()
    .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(read(&d("condor").join("samples.csv")), given);
    // (more arguments, the variables set, what the message names)
    type Case<'a> = (Vec<&'a str>, Vec<(&'a str, &'a str)>, Vec<&'a str>);
    let refused: Vec<Case<'_>> = vec![
        (vec![], vec![], vec!["SLURM_ARRAY_TASK_ID", "PARALLEL_SEQ", "JOB_COMPLETION_INDEX", "NMP_ILC_SHARD_INDEX"]),
        (vec![], vec![("SLURM_ARRAY_TASK_ID", "1"), ("PARALLEL_SEQ", "2")], vec!["--shard-from", "PARALLEL_SEQ=\"2\""]),
        (
            vec![],
            vec![("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_MIN", "3"), ("SLURM_ARRAY_TASK_COUNT", "1")],
            vec!["--shard-base", "SLURM_ARRAY_TASK_MIN=\"3\""],
        ),
        (vec![], vec![("PARALLEL_SEQ", "3")], vec!["PARALLEL_SEQ=\"3\"", "1..=2"]),
        (
            vec!["--shard-from", "NMP_ILC_SHARD_INDEX"],
            vec![("PARALLEL_SEQ", "1")],
            vec!["NMP_ILC_SHARD_INDEX is not set"],
        ),
    ];
    for (extra, vars, needles) in refused {
        let out = d("refused");
        let o = sweep_with_env(&[&["--shard", "auto/2"][..], &extra, &["--out", p(&out)]].concat(), &vars)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{vars:?}: {}", text(&o));
        for n in needles {
            assert!(text(&o).contains(n), "{vars:?}: wants {n} in {}", text(&o));
        }
        assert!(!out.exists(), "{vars:?}: wrote something");
    }
}
