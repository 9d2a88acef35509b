//! End-to-end fuzz of `nmp-ilc run --iterations 2` (issue 9, part 4): 300 mutated configs on coarse steps, each
//! run as a process within a time bound. Exit 0 or 3 write only finite numbers; exit 2 names a key and writes
//! nothing; no other exit code (no panic, no crash).

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const CASES: u64 = 300;

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn pick<'a>(&mut self, items: &[&'a str]) -> &'a str {
        items[(self.next() % items.len() as u64) as usize]
    }
}

const JUNK: &[&str] = &["nan", "inf", "-inf", "0", "0.0", "-1", "1e300", "1e-300", "-1e-300", "\"x\"", "[]", "true"];

/// (section, key, plausible values); a case takes a few keys, each plausible or junk.
const KEYS: &[(&str, &str, &[&str])] = &[
    ("plant", "cart_mass_kg", &["1.378", "0.5", "3.0"]),
    ("plant", "pendulum_mass_kg", &["0.051", "0.2"]),
    ("plant", "pendulum_length_m", &["0.352", "0.2", "0.6"]),
    ("plant", "gravity_m_s2", &["9.81", "1.6"]),
    ("plant", "initial_state", &["[0.0, 0.0, 0.0, 0.0]", "[0.13, -0.13, -0.1, 0.2]", "[0.0, 0.0, 0.9, 0.0]"]),
    ("plant", "disturbance_amplitude_n", &["0.5", "0.0", "100.0"]),
    ("plant", "coulomb_friction_n", &["0.5", "0.0"]),
    ("plant", "viscous_friction_n_s_per_m", &["0.05"]),
    ("plant", "coulomb_smoothing_m_s", &["0.01", "0.0"]),
    ("plant", "friction_model", &["\"sampled\"", "\"switched\""]),
    ("model", "cart_mass_kg", &["1.0", "2.0"]),
    ("model", "pendulum_length_m", &["0.3", "0.5"]),
    ("controller", "c0", &["10.0", "3.0", "30.0"]),
    ("controller", "rho", &["10.0", "1.0", "50.0"]),
    ("controller", "learning_gain", &["-8.0", "-30.0", "-1.0", "5.0"]),
    ("controller", "wait_periods", &["0", "1", "2"]),
    ("controller", "law", &["\"paper\"", "\"naive\"", "\"harmonic-inverse\"", "\"none\""]),
    ("reference", "shape", &["\"sine\"", "\"quintic\"", "\"cubic\""]),
    ("reference", "period_s", &["2.0", "1.0", "4.0"]),
    ("reference", "peak_to_peak", &["0.1", "1.0", "-0.1"]),
    // The old names (aliases): a value under either name, a conflict when both are given.
    ("reference", "peak_to_peak_m", &["0.1", "1.0", "-0.1"]),
    ("reference", "transition_s", &["0.5", "0.1", "0.05"]),
    ("simulation", "substeps", &["1", "4"]),
    ("simulation", "max_excursion", &["1.0", "0.05"]),
    ("simulation", "max_angle_rad", &["1.0", "0.05"]),
];

fn case(seed: u64) -> String {
    let mut r = Rng(seed);
    let mut sections: BTreeMap<&str, Vec<String>> = BTreeMap::new();
    sections.entry("simulation").or_default().push("step_s = 0.01".into());
    for _ in 0..1 + r.next() % 3 {
        let (section, key, values) = KEYS[(r.next() % KEYS.len() as u64) as usize];
        if sections.get(section).is_some_and(|l| l.iter().any(|l| l.starts_with(key))) {
            continue;
        }
        let value = if r.next().is_multiple_of(2) { r.pick(values) } else { r.pick(JUNK) };
        sections.entry(section).or_default().push(format!("{key} = {value}"));
    }
    let mut text = String::new();
    for (section, lines) in sections {
        text.push_str(&format!("[{section}]\n{}\n", lines.join("\n")));
    }
    text
}

/// Every number in the CSV and JSON outputs of `dir` is finite.
fn finite_outputs(dir: &Path) -> Result<(), String> {
    for entry in std::fs::read_dir(dir).map_err(|e| e.to_string())? {
        let path = entry.map_err(|e| e.to_string())?.path();
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        if !matches!(ext, "csv" | "json") {
            continue;
        }
        let text = std::fs::read_to_string(&path).map_err(|e| e.to_string())?;
        for bad in ["NaN", "nan", "inf"] {
            if let Some(line) =
                text.lines().find(|l| l.split([',', ' ', ':', '[', ']']).any(|t| t.trim_start_matches('-') == bad))
            {
                return Err(format!("{} holds {bad}: {line}", path.display()));
            }
        }
    }
    Ok(())
}

fn run_case(seed: u64, tmp: &Path) -> Result<(), String> {
    let body = case(seed);
    let cfg = tmp.join(format!("case-{seed}.toml"));
    std::fs::write(&cfg, &body).unwrap();
    let out = tmp.join(format!("out-{seed}"));
    let mut child = Command::new(env!("CARGO_BIN_EXE_nmp-ilc"))
        .args(["run", "--config", cfg.to_str().unwrap(), "--iterations", "2", "--out", out.to_str().unwrap()])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(30) {
            child.kill().unwrap();
            return Err(format!("case {seed} did not finish in 30 s:\n{body}"));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let o = child.wait_with_output().unwrap();
    let msg = String::from_utf8_lossy(&o.stderr).into_owned();
    let fail = |what: String| Err(format!("case {seed}: {what}\n{body}\n{msg}"));
    match o.status.code() {
        Some(0 | 3) => {
            if let Err(e) = finite_outputs(&out) {
                return fail(e);
            }
        }
        Some(2) => {
            if out.exists() {
                return fail("exit 2, but the output folder was created".into());
            }
            if !KEYS.iter().any(|(s, k, _)| msg.contains(&format!("[{s}] {k}")) || msg.contains(k)) {
                return fail("the rejection names no key".into());
            }
        }
        other => return fail(format!("exit {other:?}")),
    }
    let _ = std::fs::remove_dir_all(&out);
    Ok(())
}

#[test]
fn mutated_runs_exit_0_2_or_3_and_write_only_finite_numbers() {
    let tmp = tempfile::tempdir().unwrap();
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get()).clamp(1, 4) as u64;
    let failures: Vec<String> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..workers)
            .map(|w| {
                let tmp = tmp.path();
                s.spawn(move || {
                    (0..CASES).filter(|i| i % workers == w).filter_map(|i| run_case(i, tmp).err()).collect::<Vec<_>>()
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    assert!(failures.is_empty(), "{} of {CASES} failed:\n{}", failures.len(), failures.join("\n---\n"));
}
