//! `examples/cluster/`: the Slurm array script and the HTCondor submit files run as their scheduler would run
//! them (each task with the variables the scheduler sets, then the merge), on a tiny campaign; the merged
//! samples.csv is the unsharded run's, byte for byte.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;
use common::{run, text};

/// The variables of every scheduler `--shard auto/N` reads, removed from each task's environment first (the
/// tests may themselves run inside a Slurm job).
const SCHEDULER_VARIABLES: [&str; 6] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_COUNT",
    "PARALLEL_SEQ",
    "JOB_COMPLETION_INDEX",
    "NMP_ILC_SHARD_INDEX",
];

/// The tiny campaign every scheduler runs.
const SAMPLES: &str = "12";
const SEED: &str = "7";
const PRESET: &str = "paper";

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/cluster")
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A command with the built nmp-ilc first on the PATH and no scheduler variable set.
fn task(program: &str, cwd: &Path, vars: &[(String, String)]) -> Command {
    let bin = Path::new(env!("CARGO_BIN_EXE_nmp-ilc")).parent().unwrap().to_path_buf();
    let path = std::env::join_paths(
        std::iter::once(bin).chain(std::env::split_paths(&std::env::var_os("PATH").unwrap_or_default())),
    )
    .unwrap();
    let mut c = Command::new(program);
    c.current_dir(cwd).env("PATH", path);
    for v in SCHEDULER_VARIABLES {
        c.env_remove(v);
    }
    c.envs(vars.iter().map(|(k, v)| (k, v)));
    c
}

fn ok(o: Output, what: &str) {
    assert!(o.status.success(), "{what}: {}", text(&o));
}

fn unsharded(dir: &Path) -> String {
    let out = dir.join("whole");
    let o = run(&["sweep", "--preset", PRESET, "--samples", SAMPLES, "--seed", SEED, "--out", out.to_str().unwrap()]);
    ok(o, "the unsharded run");
    read(&out.join("samples.csv"))
}

/// sweep.sbatch as a Slurm job array (every task of `#SBATCH --array=A-B` with SLURM_ARRAY_TASK_ID and the
/// array's bounds), then merge.sbatch; a requeued task continues its folder.
#[test]
fn the_slurm_array_script_runs_and_merges_a_campaign() {
    let tmp = tempfile::tempdir().unwrap();
    let script = examples().join("sweep.sbatch");
    let body = read(&script);
    let range = body.lines().find_map(|l| l.strip_prefix("#SBATCH --array=")).expect("an #SBATCH --array line");
    let (lo, hi) = range.trim().split_once('-').unwrap();
    let (lo, hi): (u64, u64) = (lo.parse().unwrap(), hi.parse().unwrap());
    let out = tmp.path().join("mc");
    let common = |k: u64| -> Vec<(String, String)> {
        [
            ("SLURM_ARRAY_JOB_ID", "4242".to_string()),
            ("SLURM_JOB_ID", (4242 + k).to_string()),
            ("SLURM_ARRAY_TASK_ID", k.to_string()),
            ("SLURM_ARRAY_TASK_MIN", lo.to_string()),
            ("SLURM_ARRAY_TASK_MAX", hi.to_string()),
            ("SLURM_ARRAY_TASK_COUNT", (hi - lo + 1).to_string()),
            ("SLURM_CPUS_PER_TASK", "1".to_string()),
            ("PRESET", PRESET.to_string()),
            ("SAMPLES", SAMPLES.to_string()),
            ("SEED", SEED.to_string()),
            ("OUT", out.display().to_string()),
        ]
        .into_iter()
        .map(|(a, b)| (a.to_string(), b))
        .collect()
    };
    for k in lo..=hi {
        ok(task("bash", tmp.path(), &common(k)).arg(&script).output().unwrap(), &format!("task {k}"));
    }
    // A requeued task: its folder is continued, not restarted.
    let again = task("bash", tmp.path(), &common(lo)).arg(&script).output().unwrap();
    assert!(text(&again).contains("0 to run"), "{}", text(&again));
    ok(again, "the requeued task");
    let vars = vec![("OUT".to_string(), out.display().to_string())];
    ok(task("bash", tmp.path(), &vars).arg(examples().join("merge.sbatch")).output().unwrap(), "merge.sbatch");
    let merged = read(&out.join("all/samples.csv"));
    assert_eq!(merged.lines().count(), 13);
    assert_eq!(merged, unsharded(tmp.path()), "the merged shards are the unsharded campaign");
}

/// The macros and commands of an HTCondor submit file (`key = value` lines; `queue N` last).
fn submit_file(path: &Path, overrides: &[(&str, String)]) -> (BTreeMap<String, String>, u64) {
    let mut m = BTreeMap::new();
    let mut queue = None;
    for line in read(path).lines().map(str::trim).filter(|l| !l.is_empty() && !l.starts_with('#')) {
        if let Some(rest) = line.strip_prefix("queue") {
            queue = Some(rest.trim().to_string());
        } else if let Some((k, v)) = line.split_once('=') {
            m.insert(k.trim().to_lowercase(), v.trim().to_string());
        }
    }
    for (k, v) in overrides {
        m.insert(k.to_string(), v.clone());
    }
    let n = expand(&queue.expect("a queue line"), &m, 0);
    (m, if n.is_empty() { 1 } else { n.parse().unwrap() })
}

/// `$(name)` expanded from the macros and $(Process), as condor_submit does.
fn expand(value: &str, macros: &BTreeMap<String, String>, process: u64) -> String {
    let mut s = value.to_string();
    while let Some(start) = s.find("$(") {
        let end = start + s[start..].find(')').unwrap();
        let name = s[start + 2..end].to_lowercase();
        let v = if name == "process" { process.to_string() } else { macros[&name].clone() };
        s.replace_range(start..=end, &v);
    }
    s
}

/// Runs every job of an HTCondor submit file: executable, arguments and environment (the new syntax) with
/// the job's $(Process).
fn condor_jobs(file: &Path, cwd: &Path, overrides: &[(&str, String)]) {
    let (m, n) = submit_file(file, overrides);
    let unquote = |v: String| v.trim().trim_matches('"').to_string();
    for process in 0..n {
        let exe = expand(&m["executable"], &m, process);
        let args = shlex::split(&unquote(expand(&m["arguments"], &m, process))).unwrap();
        let env: Vec<(String, String)> = m
            .get("environment")
            .map(|e| unquote(expand(e, &m, process)))
            .unwrap_or_default()
            .split_whitespace()
            .map(|kv| {
                let (k, v) = kv.split_once('=').unwrap();
                (k.to_string(), v.to_string())
            })
            .collect();
        let o = task(&exe, cwd, &env).args(&args).output().unwrap();
        ok(o, &format!("{} job {process}", file.display()));
    }
}

/// sweep.sub as HTCondor runs it (`queue N` jobs, NMP_ILC_SHARD_INDEX=$(Process) from 0), then merge.sub.
#[test]
fn the_condor_submit_files_run_and_merge_a_campaign() {
    let tmp = tempfile::tempdir().unwrap();
    let dag = read(&examples().join("campaign.dag"));
    assert!(dag.contains("JOB shards sweep.sub") && dag.contains("PARENT shards CHILD merge"), "{dag}");
    let overrides = [
        ("nmp_ilc", env!("CARGO_BIN_EXE_nmp-ilc").to_string()),
        ("preset", PRESET.to_string()),
        ("samples", SAMPLES.to_string()),
        ("seed", SEED.to_string()),
        ("out", "mc".to_string()),
    ];
    condor_jobs(&examples().join("sweep.sub"), tmp.path(), &overrides);
    condor_jobs(&examples().join("merge.sub"), tmp.path(), &overrides[..1]);
    let merged = read(&tmp.path().join("mc/all/samples.csv"));
    assert_eq!(merged.lines().count(), 13);
    assert_eq!(merged, unsharded(tmp.path()), "the merged shards are the unsharded campaign");
}
